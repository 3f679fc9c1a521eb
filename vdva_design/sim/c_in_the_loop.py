"""The generated C controller in the closed loop: ``simulate(design, scenario, "c")``.

The C step that ``vdva codegen`` writes for the design (:func:`vdva_design.codegen.generate.generate`,
without rotor forces, at the design's ``controller.precision``) is compiled by the system
C compiler (``$CC``, ``cc``, ``gcc`` or ``clang``, the flags of the generated Makefile's
``shared`` target) into a shared library cached under
:func:`vdva_design.sim.compiler.cache_dir` by the SHA-256 of its C text, and loaded with
ctypes (:class:`vdva_design.codegen.ctypes_step.CompiledStep`, the design's parameters from
``<prefix>_init``). Every controller period T = 1/rate it is called on the measured
state (plus the scenario's noise), the references and its own state; its wrench is held
while the plant is integrated by the RK4 sub-steps and disturbances of sampled mode
(:func:`vdva_design.sim.loop_functions.plant_period_function`). The two modes differ only in who
evaluates the controller step: CasADi (``"sampled"``) or the compiled C (``"c"``).

With another plant (:mod:`vdva_design.sim.plant_functions`) the plant period is
:func:`vdva_design.sim.plant_functions.plant_period_function`, and the measurement is
``measure(x) + (bias + noise)`` through the same delay buffer as sampled mode.

The C outputs the wrench, its state and the status word; the recorded v, θ*, φ* and
attitude references are the discrete controller's
(:attr:`vdva_design.model.discrete_controller.DiscreteController.signals`) at the same inputs.

A design with moving absorbers: the compiled step takes the rotor speed that sampled mode
prescribes (:func:`vdva_design.sim.loop_controller.rotor_speed_function`), at each period's
start.

Without a C compiler :func:`c_loop` raises :class:`~vdva_design.design.ConfigError`
(field ``mode``; the CLI exits 2).
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from vdva_design.codegen.ctypes_step import STRICT_CFLAGS, CompiledStep, compile_shared
from vdva_design.codegen.generate import generate
from vdva_design.design import ConfigError, Design
from vdva_design.model.discrete_controller import discrete_controller
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.closed_loop import LoopRun
from vdva_design.sim.compiler import cache_dir, find_compiler
from vdva_design.sim.disturbance_signals import disturbance_parameters
from vdva_design.sim.loop_controller import rotor_speed_function
from vdva_design.sim.loop_functions import (
    AUX_NAMES,
    exogenous_function,
    plant_period_function,
)
from vdva_design.sim.plant_functions import (
    LoopPlant,
    is_plain_ideal,
    loop_parameters,
    loop_plant,
    states_ok,
)
from vdva_design.sim.plant_functions import plant_period_function as loop_plant_period

__all__ = ["CFLAGS", "CLoop", "c_loop", "compiled_step"]

#: Flags the generated step is compiled with (those of the generated Makefile).
CFLAGS = f"{STRICT_CFLAGS} -O2"

_HALF_PI = math.pi / 2


def compiled_step(design: Design, compiler: str | None = None) -> tuple[CompiledStep, bool]:
    """The generated C step of ``design`` compiled and loaded; (step, reused from the cache).

    Raises
    ------
    ConfigError
        ``mode``: no C compiler found.
    RuntimeError
        The compiler failed.
    """
    compiler = compiler or find_compiler()
    if compiler is None:
        raise ConfigError("mode", "'c' compiles the generated C step and needs a C compiler "
                          "($CC, cc, gcc or clang on PATH); none was found (--mode sampled runs "
                          "the same step in CasADi)")
    code = generate(design, check=False, rotors=False)
    prefix = code.interface.prefix
    source, header = code.files[f"{prefix}.c"], code.files[f"{prefix}.h"]
    key = hashlib.sha256("\0".join([source, header, Path(compiler).name, CFLAGS, ca.__version__])
                         .encode()).hexdigest()[:20]
    folder = cache_dir()
    lib = folder / f"cstep-{key}.so"
    hit = lib.is_file()
    if not hit:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
            Path(tmp, f"{prefix}.c").write_text(source)
            Path(tmp, f"{prefix}.h").write_text(header)
            out = compile_shared(tmp, Path(tmp, lib.name), compiler, prefix=prefix, cflags=CFLAGS)
            os.replace(out, lib)     # atomic: a concurrent run never loads a half-written file
    return CompiledStep(lib, code.interface), hit


@dataclass
class CLoop:
    """The compiled C step in the loop; :meth:`run` has the interface of
    :meth:`vdva_design.sim.closed_loop.ClosedLoop.run`.

    Attributes
    ----------
    period : float
        Controller period 1/rate, s (one recorded row per period).
    library : Path
        The compiled generated step.
    cache_hit : bool
        The library was reused from the cache.
    """

    step: CompiledStep
    plant: ca.Function
    exogenous: ca.Function
    signals: ca.Function
    parameters: np.ndarray
    period: float
    library: Path
    cache_hit: bool = False
    mode: str = "c"
    backend: str = "c"
    note: str = ""
    nxi: int = field(default=0)
    plant_model: LoopPlant | None = None
    plant_parameters: np.ndarray = field(default_factory=lambda: np.zeros(0))
    exogenous_parameters: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rotor_speed: ca.Function | None = None

    @property
    def _sizes(self) -> tuple[int, int]:
        lp = self.plant_model
        return (12, 0) if lp is None else (lp.nx, lp.n_buffer)

    @property
    def nx(self) -> int:
        """Number of states (plant, delay buffer, controller)."""
        return sum(self._sizes) + self.nxi

    def run(self, x0, t, noise=None) -> LoopRun:
        """One controller period per entry of ``t`` (s) from ``x0``; see ``ClosedLoop.run``."""
        t = np.ascontiguousarray(t, dtype=float)
        m = t.size
        x = np.empty((m + 1, self.nx))
        x[0] = x0
        out, status, aux = np.empty((m, 4)), np.empty(m), np.empty((m, len(AUX_NAMES)))
        lp = self.plant_model
        if not states_ok(lp, x0)[0]:
            return LoopRun(x[:0], out[:0], aux[:0], status[:0], stop=0,
                           bad_state=np.asarray(x0, dtype=float))
        npl, nb = self._sizes
        nc = npl + nb
        exo, plant, sig = (_Buffered(f) for f in (self.exogenous, self.plant, self.signals))
        mfun = None if lp is None else _Buffered(lp.measure)
        offset = np.zeros(12) if lp is None else lp.bias
        r, d = exo.res
        sig.args[3][:] = self.parameters
        exo.args[1][:] = self.exogenous_parameters
        plant.args[3][:] = self.plant_parameters
        meas = sig.args[0]
        rotor = None if self.rotor_speed is None else _Buffered(self.rotor_speed)
        if rotor is not None:
            rotor.args[1][:] = self.exogenous_parameters
        stop = None
        for k in range(m):
            exo.args[0][0] = t[k]
            exo()
            w = []
            if rotor is not None:    # the prescribed rotor speed, the step's fifth input
                rotor.args[0][0] = t[k]
                rotor()
                w = [float(rotor.res[0][0])]
                sig.args[4][0] = w[0]
            if mfun is None:
                meas[:] = x[k, :12]
                if noise is not None:
                    meas[:6] += noise[k]
            else:       # as plant_step_function: measure(x) + (bias + noise), then the delay
                mfun.args[0][:] = x[k, :npl]
                mfun()
                off = offset.copy()
                if noise is not None:
                    off[:6] += noise[k]
                fresh = mfun.res[0] + off
                if nb:
                    meas[:] = x[k, nc - 12:nc]
                    x[k + 1, npl + 12:nc] = x[k, npl:nc - 12]
                    x[k + 1, npl:npl + 12] = fresh
                else:
                    meas[:] = fresh
            out[k], x[k + 1, nc:], status[k], _ = self.step(meas, r, x[k, nc:], None, *w)
            # the signals the C does not output: the discrete controller's at the same inputs
            sig.args[1][:], sig.args[2][:] = r, x[k, nc:]
            sig()
            aux[k] = np.concatenate([r, d, *sig.res[3:]])
            plant.args[0][:], plant.args[1][0], plant.args[2][:] = x[k, :npl], t[k], out[k]
            plant()
            x[k + 1, :npl] = plant.res[0]
            new = x[k + 1]
            if lp is None:
                ok = np.isfinite(new).all() and abs(new[3]) < _HALF_PI and abs(new[4]) < _HALF_PI
            else:
                ok = states_ok(lp, new)[0]
            if not ok:
                stop = k + 1
                break
        if stop is not None and stop < m:
            return LoopRun(x[:stop], out[:stop], aux[:stop], status[:stop], stop=stop,
                           bad_state=x[stop].copy())
        return LoopRun(x[:m], out, aux, status)


class _Buffered:
    """A CasADi function evaluated in place on NumPy buffers (``args``, ``res``), no copies."""

    def __init__(self, fun: ca.Function):
        self._buf, self._trigger = fun.buffer()
        self.args = [np.zeros(fun.nnz_in(k)) for k in range(fun.n_in())]
        self.res = [np.zeros(fun.nnz_out(k)) for k in range(fun.n_out())]
        for k, arr in enumerate(self.args):
            self._buf.set_arg(k, memoryview(arr))
        for k, arr in enumerate(self.res):
            self._buf.set_res(k, memoryview(arr))

    def __call__(self):
        self._trigger()


def c_loop(design: Design, scenario: Scenario, plant: PlantSpec | None = None) -> CLoop:
    """The closed loop of ``design`` on ``scenario`` with the compiled generated C step.

    ``plant``: the plant flown (None or the plain ideal one: Eq. 3, as sampled mode).

    Raises
    ------
    ConfigError
        ``mode``: no C compiler.
    """
    step, hit = compiled_step(design)
    ctrl = discrete_controller(design)
    period = 1.0 / design.controller.rate
    lp = None if is_plain_ideal(plant) else loop_plant(design, plant)
    period_fn = (plant_period_function(design, scenario) if lp is None
                 else loop_plant_period(design, scenario, lp))
    return CLoop(step=step, plant=period_fn, plant_model=lp,
                 plant_parameters=loop_parameters(design, scenario, "c", lp),
                 exogenous=exogenous_function(scenario), signals=ctrl.signals,
                 exogenous_parameters=np.asarray(disturbance_parameters(scenario), dtype=float),
                 parameters=ctrl.parameters, period=period, library=step.library,
                 cache_hit=hit, nxi=ctrl.initial_state.size,
                 rotor_speed=rotor_speed_function(design, scenario))
