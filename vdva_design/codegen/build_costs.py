"""What one step costs in each build of a design: runtime parameters, specialised, wrench only.

The default build (``vdva codegen``) loads and checks its parameter struct every step and
outputs the rotor forces of Eq. 1. ``--specialise`` compiles the design's numbers in;
``--no-rotor-forces`` stops at the wrench (u, τ), the output set of a hand-written step of
the law. Each build is generated in double (host figures) and in float (host and
Cortex-M4F figures) and measured by :func:`vdva_design.codegen.code_metrics.measure`.

Examples
--------
>>> [b.name for b in BUILDS]
['runtime parameters, rotor forces', 'specialised, rotor forces', 'specialised, wrench only']
"""

from __future__ import annotations

import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from vdva_design.codegen.code_metrics import measure
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import Design

__all__ = ["BUILDS", "Build", "BuildCost", "build_costs"]


@dataclass(frozen=True)
class Build:
    """One way to generate the step: the options of :func:`~vdva_design.codegen.generate.generate`."""

    name: str
    specialise: bool
    rotors: bool

    @property
    def options(self) -> str:
        """The ``vdva codegen`` options of this build."""
        return " ".join(o for o, on in (("--specialise", self.specialise),
                                         ("--no-rotor-forces", not self.rotors)) if on) or "(default)"


#: The builds the report and the benchmark measure, the default first.
BUILDS = (Build("runtime parameters, rotor forces", False, True),
          Build("specialised, rotor forces", True, True),
          Build("specialised, wrench only", True, False))


@dataclass(frozen=True)
class BuildCost:
    """Measured cost of one step of one :class:`Build`.

    Attributes
    ----------
    build : Build
    operations : int
        CasADi operations the step runs (double build).
    host_double, host_float : float or None
        Host instructions per step (callgrind, gcc -O2), libm included.
    arm_text_step : int or None
        Cortex-M4F ``.text`` of the step (float, -Os), bytes.
    arm_stack_step : int or None
        Its stack frame, bytes.
    missing : tuple of str
        Tools that were not found (their figures are None).
    """

    build: Build
    operations: int
    host_double: float | None
    host_float: float | None
    arm_text_step: int | None
    arm_stack_step: int | None
    missing: tuple[str, ...] = ()


def build_costs(design: Design, builds=BUILDS, *, prefix: str = "vdva", steps: int = 1000) -> list[BuildCost]:
    """Generate ``design`` in each of ``builds`` and measure one step of each.

    The design's checks are not run again (the caller generated the default build).
    """
    with tempfile.TemporaryDirectory(prefix="vdva-builds-") as tmp_name:
        tmp = Path(tmp_name)
        jobs, operations = [], []
        for k, b in enumerate(builds):
            folders = {}
            for precision in ("double", "float"):
                code = generate(design, prefix=prefix, precision=precision, rotors=b.rotors,
                                specialise=b.specialise, check=False)
                folders[precision] = tmp / f"{k}-{precision}"
                write_code(code, folders[precision])
                if precision == "double":
                    operations.append(code.step_operations)
            jobs += [(folders["double"], folders["float"], True), (folders["float"], folders["float"], False)]
        # the compilers and valgrind are processes: measure the builds two at a time
        with ThreadPoolExecutor(max_workers=2) as pool:
            ms = list(pool.map(lambda j: measure(j[0], prefix, arm_folder=j[1], steps=steps, arm=j[2]), jobs))
    return [BuildCost(build=b, operations=ops, host_double=m.host_instructions,
                      host_float=mf.host_instructions, arm_text_step=m.arm_text_step,
                      arm_stack_step=m.arm_stack_step, missing=m.missing)
            for b, ops, m, mf in zip(builds, operations, ms[::2], ms[1::2], strict=True)]
