"""What one step costs in each build of a design: runtime parameters, specialised, wrench only.

The default build (``vdva codegen``) loads and checks its parameter struct every step and
outputs the rotor forces of Eq. 1. ``--specialise`` compiles the design's numbers in;
``--no-rotor-forces`` stops at the wrench (u, τ), the output set of a hand-written step of
the law. Each build is generated in double (host figures) and in float (host and
Cortex-M4F figures) and measured by :func:`vdva_design.codegen.code_metrics.measure`; the
float build also runs on QEMU's Cortex-M4F (:func:`vdva_design.codegen.firmware.run_pil`,
``-icount``: instructions per step) fed the host driver's near-hover inputs
(:func:`near_hover_vectors`). Time per step at a clock f: :func:`microseconds`, with the
cycle model stated there.

Examples
--------
>>> [b.name for b in BUILDS]
['runtime parameters, rotor forces', 'specialised, rotor forces', 'specialised, wrench only']
"""

from __future__ import annotations

import shutil
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vdva_design.codegen.code_metrics import measure
from vdva_design.codegen.firmware import PilError, PilVectors, run_pil, write_firmware
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import Design

__all__ = ["BUILDS", "CLOCK_HZ", "Build", "BuildCost", "build_costs", "microseconds",
           "near_hover_vectors"]

#: The clock the report states a step's time at: an STM32F4's Cortex-M4F at its 168 MHz, Hz.
CLOCK_HZ = 168e6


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
    emulated : float or None
        Instructions per step of the float step (-O2) on QEMU's Cortex-M4F (``-icount``),
        newlib's libm included; None without qemu-system-arm.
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
    emulated: float | None = None


def microseconds(instructions: float | None, clock_hz: float = CLOCK_HZ) -> float | None:
    """µs of a step of ``instructions`` at ``clock_hz``, one cycle per instruction.

    The cycle model: every instruction one cycle, as QEMU's ``-icount`` counts them. That is a
    lower bound on a Cortex-M4F: single-cycle ALU and FPU operations, but a load 2 cycles
    (1 when pipelined), a taken branch 2–4 (pipeline refill), VDIV/VSQRT 14, and flash wait
    states at 168 MHz unless the code runs from the cache or RAM.

    >>> round(microseconds(840), 3)
    5.0
    """
    return None if instructions is None else instructions / clock_hz * 1e6


def near_hover_vectors(n: int = 1000, rotor_speed: float | None = None) -> PilVectors:
    """The inputs of the host count (:mod:`~vdva_design.codegen.code_metrics`' driver) as
    ``n`` PIL records: zero setpoint, x = 1e-4 (k mod 7) m, φ = 1e-5 (k mod 5) rad,
    ż = −1e-4 (k mod 3) m/s; ``rotor_speed`` (rad/s) in every record when given."""
    k = np.arange(n)
    y = np.zeros((n, 12))
    y[:, 0], y[:, 3], y[:, 8] = 1e-4 * (k % 7), 1e-5 * (k % 5), -1e-4 * (k % 3)
    w = None if rotor_speed is None else np.full(n, rotor_speed)
    return PilVectors(measurement=y, setpoint=np.zeros((n, 12)), source="near hover",
                      rotor_speed=w)


def _emulated(folder: Path, code, design: Design) -> float | None:
    """Instructions per step of ``code`` (float, in ``folder``) under QEMU; None without it."""
    if shutil.which("qemu-system-arm") is None or shutil.which("arm-none-eabi-gcc") is None:
        return None
    speed = None
    if code.interface.rotor_speed:
        _axis, _k, ab = design.rotor_absorbers()[0]
        speed = ab.omega / ab.harmonic
    write_firmware(folder, code, near_hover_vectors(rotor_speed=speed))
    try:
        return run_pil(folder).instructions_per_step
    except PilError:
        return None


def build_costs(design: Design, builds=BUILDS, *, prefix: str = "vdva", steps: int = 1000,
                emulate: bool = True) -> list[BuildCost]:
    """Generate ``design`` in each of ``builds`` and measure one step of each (``emulate``:
    also under QEMU, :attr:`BuildCost.emulated`).

    The design's checks are not run again (the caller generated the default build).
    """
    with tempfile.TemporaryDirectory(prefix="vdva-builds-") as tmp_name:
        tmp = Path(tmp_name)
        jobs, operations, floats = [], [], []
        for k, b in enumerate(builds):
            folders = {}
            for precision in ("double", "float"):
                code = generate(design, prefix=prefix, precision=precision, rotors=b.rotors,
                                specialise=b.specialise, check=False)
                folders[precision] = tmp / f"{k}-{precision}"
                write_code(code, folders[precision])
                if precision == "double":
                    operations.append(code.step_operations)
                else:
                    floats.append((folders[precision], code))
            jobs += [(folders["double"], folders["float"], True), (folders["float"], folders["float"], False)]
        # the compilers and valgrind are processes: measure the builds two at a time
        with ThreadPoolExecutor(max_workers=2) as pool:
            ms = list(pool.map(lambda j: measure(j[0], prefix, arm_folder=j[1], steps=steps, arm=j[2]), jobs))
        emulated = [_emulated(f, code, design) if emulate else None for f, code in floats]
    return [BuildCost(build=b, operations=ops, host_double=m.host_instructions,
                      host_float=mf.host_instructions, arm_text_step=m.arm_text_step,
                      arm_stack_step=m.arm_stack_step, missing=m.missing, emulated=e)
            for b, ops, m, mf, e in zip(builds, operations, ms[::2], ms[1::2], emulated, strict=True)]
