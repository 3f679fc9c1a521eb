"""The nonlinear closed loop (Eq. 3 + Eqs. 13–16) as CasADi functions, compiled once to C.

Everything is built from the one SymPy model (:mod:`vdva_design.model.equations`) and the
scenario's SymPy references (:mod:`vdva_design.scenarios.presets`) through
:func:`vdva_design.model.casadi_bridge.to_casadi`; nothing here retypes Eq. 3 or the
control law.

Two modes:

``"continuous"``
    The controller of :func:`vdva_design.model.equations.build_controller` and the plant
    integrated together by classical RK4 at the scenario's step (1 ms, as the
    paper's Section 4). State: plant (12) then controller (absorbers, filter). The
    controller is in the discrete step's frame
    (:mod:`vdva_design.model.continuous_law`): its inputs are saturated (thrust in
    [0, max_thrust], |τ_i| ≤ max_torque_i) and its attitude references, measured tilt and
    vertical force limited as the sampled law's, at every RK4 stage; the status word of a
    step holds the limits that acted at any of its stages.
``"sampled"``
    :func:`vdva_design.model.discrete_controller.discrete_controller` — the step the generated C
    runs — evaluated every controller period T = 1/rate, its outputs held
    (zero-order hold) while the plant is integrated by RK4 with ⌈T/step⌉ sub-steps.
    The recorded v, θ*, φ* and attitude references are the step's own signals.

One step of either mode is a CasADi function (x, t, n, p, r) → (x_next, out, aux,
status): plant-and-controller state, time (s), measurement noise on the pose (6),
the run's parameters ``p`` (the disturbances' A, Ω, phase, start, the plant's true
parameters and bias: :func:`~vdva_design.sim.plant_functions.loop_parameters`) and the
references at the step's stage times ``r``. The references are the same in every run
of a study, and their piecewise segments (if_else chains) would cost about a third of a
continuous step: they are evaluated once per time grid, by
:func:`~vdva_design.sim.loop_functions.reference_function` (the same CasADi expressions,
so the same numbers to the last bit) mapped over the grid, and kept with the loop. The
step is compiled once to C with a small loop driver and cached by content hash
(:mod:`vdva_design.sim.compiler`); without a compiler the same step runs in CasADi's
virtual machine, in chunks of a ``mapaccum``. Since the numbers that differ between the
runs of a study are in ``p``, the loop is memoised (and compiled) by its *structure*
only (:func:`loop_key`): the design, the scenario's references, step and disturbance
axes, the mode and the plant's :func:`~vdva_design.sim.plant_functions.plant_structure`.

Examples
--------
>>> from vdva_design.design import paper_design
>>> from vdva_design.scenarios.parse import get_scenario
>>> loop = closed_loop(paper_design(), get_scenario("paper-1", duration=0.01), backend="vm")
>>> loop.nx, loop.backend                 # 12 plant + 12 absorber + 4 filter states
(28, 'vm')
>>> from dataclasses import replace
>>> other = replace(get_scenario("paper-1-disturbed", duration=0.01), name="other")
>>> loop_key(paper_design(), other, "continuous") == loop_key(
...     paper_design(), replace(other, disturbances=other.disturbances[:1] * 6))
False
>>> bigger = tuple(replace(d, amplitude=2 * d.amplitude) for d in other.disturbances)
>>> loop_key(paper_design(), other, "continuous") == loop_key(
...     paper_design(), replace(other, disturbances=bigger, duration=5.0))
True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from vdva_design.design import ConfigError, Design
from vdva_design.model.adaptive_absorbers import has_rotor_input
from vdva_design.scenarios.moving import frequency_structure
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Disturbance, Noise, Scenario
from vdva_design.sim.compiler import (
    c_source,
    compile_cached,
    find_compiler,
    load_driver,
    load_reference_table,
)
from vdva_design.sim.loop_cache import cached_functions
from vdva_design.sim.loop_functions import (
    AUX_NAMES,
    _period,
    reference_function,
    step_function,
)
from vdva_design.sim.plant_functions import (
    LoopPlant,
    is_plain_ideal,
    loop_plant,
    plant_step_function,
    plant_structure,
    states_ok,
    tilt_check_c,
)
from vdva_design.sim.speed_sensor import SensedController

__all__ = [
    "ClosedLoop",
    "LoopRun",
    "closed_loop",
    "loop_key",
]
_VM_CHUNK = 500
_TABLES: dict = {}      # (id of the references function, grid bytes) → (function, table)
_TABLES_SIZE = 4        # reference tables kept (a 40 s continuous grid: 11.5 MB)


# --------------------------------------------------------------------------- the loop object

@dataclass
class LoopRun:
    """Raw arrays of one run (grid of n + 1 points).

    ``stop`` is the grid index of the first non-finite or over-tilted state
    (``bad_state``), or None; the arrays then hold the rows before it.
    """

    x: np.ndarray          # (n + 1, nx)
    out: np.ndarray        # (n + 1, 4)
    aux: np.ndarray        # (n + 1, len(AUX_NAMES))
    status: np.ndarray     # (n + 1,)
    stop: int | None = None
    bad_state: np.ndarray | None = None


@dataclass
class ClosedLoop:
    """A closed loop ready to run: the step function and how it is executed.

    Attributes
    ----------
    step : casadi.Function
        One step, see :func:`step_function`.
    references : casadi.Function
        t → the step's input ``r`` (:func:`reference_function`).
    period : float
        Time between recorded points (the RK4 step, or the controller period), s.
    substeps : int
        RK4 sub-steps per period (1 in continuous mode).
    backend : {"c", "vm"}
        Compiled C (through the driver) or CasADi's virtual machine.
    library : Path or None
        The cached shared library (C backend).
    cache_hit : bool
        True when the library was reused from the cache, not compiled now.
    note : str
        Why the VM is used, when it is.
    plant : LoopPlant or None
        The plant of the loop (:mod:`vdva_design.sim.plant_functions`); None: the paper's
        (Eq. 3, no delay, no bias), state = 12 plant then controller.
    """

    step: ca.Function
    references: ca.Function
    period: float
    substeps: int
    mode: str
    backend: str
    library: Path | None = None
    cache_hit: bool = False
    note: str = ""
    plant: LoopPlant | None = None
    _run_c: object = field(default=None, repr=False)
    _table_c: object = field(default=None, repr=False)
    _vm: dict = field(default_factory=dict, repr=False)

    @property
    def nx(self) -> int:
        """Number of states (plant, delay buffer, controller)."""
        return self.step.size1_in(0)

    @property
    def n_params(self) -> int:
        """Entries of the runtime parameter vector ``p``."""
        return self.step.size1_in(3)

    def reference_table(self, t: np.ndarray) -> np.ndarray:
        """(t.size, n_r) C-contiguous: the step's input ``r`` at every time of ``t`` (s).

        Computed once per grid and loop (a study's runs share it), the last few kept; read-only.
        """
        key = (id(self.references), t.tobytes())
        hit = _TABLES.pop(key, None)      # (function, table): the function keeps its id unique
        if hit is None:
            fun = self.references
            if not t.size:
                table = np.zeros((0, fun.size1_out(0)))
            elif self._table_c is not None:     # the same expressions, compiled with the step
                table = self._table_c(t)
            else:
                table = np.ascontiguousarray(np.asarray(fun.map(t.size)(t[None, :])).T)
            table.flags.writeable = False
            hit = (fun, table)
            if len(_TABLES) >= _TABLES_SIZE:
                _TABLES.pop(next(iter(_TABLES)))
        _TABLES[key] = hit                # most recently used last
        return hit[1]

    def run(self, x0, t, noise=None, p=None) -> LoopRun:
        """Run one step per entry of ``t`` (s), from state ``x0``.

        Parameters
        ----------
        x0 : array (nx,)
        t : array (n + 1,)
            Times of the grid points; step k goes from t[k] to t[k] + period.
        noise : array (n + 1, 6) or None
            Noise on the measured pose at every grid point.
        p : array (n_params,)
            The run's parameters (:func:`~vdva_design.sim.plant_functions.loop_parameters`
            of its scenario and plant); may be omitted only when there are none.

        Returns
        -------
        LoopRun
            States at t, and the inputs and auxiliaries applied at t.
        """
        t = np.ascontiguousarray(t, dtype=float)
        m = t.size
        nx, na = self.nx, len(AUX_NAMES)
        x = np.empty((m + 1, nx))
        x[0] = x0
        out = np.empty((m, 4))          # every row is written by the loop
        aux = np.empty((m, na))
        status = np.empty(m)
        if noise is not None:
            noise = np.ascontiguousarray(noise, dtype=float)
        p = np.ascontiguousarray(np.zeros(0) if p is None else p, dtype=float)
        if p.shape != (self.n_params,):
            raise ValueError(f"p must have {self.n_params} entries, got shape {p.shape}")
        if not states_ok(self.plant, x0)[0]:
            return LoopRun(x[:0], out[:0], aux[:0], status[:0], stop=0,
                           bad_state=np.asarray(x0, dtype=float))
        r = self.reference_table(t)
        if self.backend == "c":
            stop = self._run_c(m, t, noise, p, r, x, out, aux, status)
        else:
            stop = self._run_vm(m, t, noise, p, r, x, out, aux, status)
        if stop is not None and stop < m:
            # rows 0..stop-1 are complete; state ``stop`` is the first bad one
            return LoopRun(x[:stop], out[:stop], aux[:stop], status[:stop], stop=stop,
                           bad_state=x[stop].copy())
        return LoopRun(x[:m], out, aux, status)

    def _run_vm(self, m, t, noise, p, r, x, out, aux, status):
        k = 0
        while k < m:
            size = min(_VM_CHUNK, m - k)
            if size not in self._vm:
                self._vm[size] = self.step.mapaccum("vm_chunk", size)
            nz = np.zeros((6, size)) if noise is None else noise[k:k + size].T
            xn, o, a, s = self._vm[size](x[k], t[k:k + size][None, :], nz, p, r[k:k + size].T)
            x[k + 1:k + size + 1] = np.asarray(xn).T
            out[k:k + size] = np.asarray(o).T
            aux[k:k + size] = np.asarray(a).T
            status[k:k + size] = np.asarray(s).ravel()
            block = x[k + 1:k + size + 1]
            bad = ~states_ok(self.plant, block)
            if bad.any():
                return k + 1 + int(np.argmax(bad))
            k += size
        return None


_MEMO: dict = {}
_MEMO_SIZE = 32


def _scenario_structure(scenario: Scenario) -> Scenario:
    """The parts of ``scenario`` its loop builds in: references, step, disturbance axes (and a
    moving frequency's segment count), whether there is noise
    (:func:`~vdva_design.sim.loop_functions.noise_input`)."""
    return Scenario(name="", step=scenario.step, references=scenario.references,
                    disturbances=tuple(Disturbance(d.axis, 0.0, 0.0,
                                                   frequency=frequency_structure(d.frequency))
                                       for d in scenario.disturbances),
                    noise=None if scenario.noise is None else Noise())


def loop_key(design: Design, scenario: Scenario, mode: str = "continuous",
             plant: PlantSpec | None = None, backend: str = "auto", controller=None) -> tuple:
    """The memo key of :func:`closed_loop`: what its step builds in (the structure).

    The design, the mode, the backend, the scenario's references, step and disturbance axes
    (not their amplitudes, frequencies, phases or starts, nor the duration, the noise's
    numbers or window; whether there is noise) and the plant's
    :func:`~vdva_design.sim.plant_functions.plant_structure`, and another controller's
    ``structure`` (its numbers are runtime parameters).
    """
    plain = is_plain_ideal(plant)
    return (repr(design), repr(_scenario_structure(scenario)), mode, backend,
            None if plain else plant_structure(design, plant),
            None if controller is None else controller.structure)


def closed_loop(design: Design, scenario: Scenario, mode: str = "continuous", *,
                backend: str = "auto", plant: PlantSpec | None = None,
                controller=None) -> ClosedLoop:
    """Build (or fetch) the closed loop of ``design`` on ``scenario``.

    Parameters
    ----------
    design : Design
    scenario : Scenario
    mode : {"continuous", "sampled"}
    backend : {"auto", "c", "vm"}
        ``"auto"``: compiled C when a compiler is found (``$CC``, ``cc``, ``gcc``,
        ``clang``), else the VM; ``"c"`` fails without a compiler.
    plant : PlantSpec, optional
        The plant flown (:mod:`vdva_design.scenarios.plant`); None or the plain ideal one:
        the paper's loop of :func:`~vdva_design.sim.loop_functions.step_function`.
    controller : optional
        Another controller step (mode ``"sampled"``; e.g.
        :func:`vdva_design.model.baseline_law.baseline_controller`): its ``parameters`` are
        the last entries of the loop's ``p``, its state follows the plant's
        (:mod:`vdva_design.sim.loop_controller`).

    Returns
    -------
    ClosedLoop
        Memoised in the process by its structure (:func:`loop_key`); the compiled library
        is cached on disk by the hash of its C text, which holds no run's numbers. Its
        ``plant`` carries the numbers of the spec it was built with: run another spec of
        the same structure through
        :func:`~vdva_design.sim.plant_functions.plant_for_run`.
    """
    if backend not in ("auto", "c", "vm"):
        raise ValueError(f"backend must be 'auto', 'c' or 'vm', got {backend!r}")
    if (plant is not None and plant.speed_sensor().active and has_rotor_input(design)
            and not isinstance(controller, SensedController)):
        # never flown silently with the true speed: the sensor is a controller of its own
        raise ConfigError("plant.speed_sensor_rate", "a rotor speed sensor is flown in mode "
                          "'sampled' by its step, sim.speed_sensor.sensed_controller "
                          "(simulate(..., controller=sensed_controller(design, plant.speed_sensor())))")
    plain = is_plain_ideal(plant)
    key = loop_key(design, scenario, mode, plant, backend, controller)
    if key in _MEMO:       # frozen dataclasses: exact reprs
        return _MEMO[key]
    structure = _scenario_structure(scenario)
    lp = None if plain else loop_plant(design, plant)

    def build():    # SymPy → CasADi: what the disk cache of functions saves a fresh process
        step = step_function(design, structure, mode, controller=controller) if plain else \
            plant_step_function(design, structure, mode, lp, controller=controller)
        return step, reference_function(design, structure, mode)

    step, references = cached_functions(key, build)
    period, nsub = _period(design, scenario, mode)
    loop = ClosedLoop(step=step, references=references,
                      period=period, substeps=nsub, mode=mode, backend="vm", plant=lp)
    if backend != "vm":
        compiler = find_compiler()
        if compiler is None:
            if backend == "c":
                raise RuntimeError("no C compiler found ($CC, cc, gcc, clang)")
            loop.note = "no C compiler found ($CC, cc, gcc, clang): CasADi virtual machine"
        else:
            try:
                lib, hit = compile_cached(c_source(step, tilt_check_c(lp), references), compiler)
                run_c = load_driver(lib)
                table_c = load_reference_table(lib, references.size1_out(0))
            except (OSError, RuntimeError) as exc:   # unwritable cache, broken toolchain
                if backend == "c":
                    raise
                loop.note = f"C backend unavailable ({exc}): CasADi virtual machine"
            else:
                loop.backend, loop.library, loop.cache_hit = "c", lib, hit
                loop._run_c, loop._table_c = run_c, table_c
    if len(_MEMO) >= _MEMO_SIZE:
        _MEMO.pop(next(iter(_MEMO)))
    _MEMO[key] = loop
    return loop
