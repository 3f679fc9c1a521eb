"""Simulate a design on a scenario: the public entry point, trajectories as NumPy arrays.

Examples
--------
>>> from vdva_design.scenarios.parse import get_scenario
>>> s = get_scenario("paper-1", duration=2.0)
>>> res = simulate(scenario_design(s), s)
>>> res.t.shape, res.state.shape, res.inputs.shape
((2001,), (2001, 12), (2001, 4))
>>> bool(abs(res.error("z")).max() < 1e-3)          # z* is tracked during the climb
True
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vdva_design.design import AXES, ConfigError, Design
from vdva_design.model.adaptive_absorbers import has_rotor_input
from vdva_design.model.attitude import measurement_from_quaternion
from vdva_design.model.discrete_controller import initial_state
from vdva_design.scenarios.parse import validate_scenario
from vdva_design.scenarios.plant import PlantSpec, validate_plant
from vdva_design.scenarios.scenario import Scenario, noise_samples
from vdva_design.sim.c_in_the_loop import c_loop
from vdva_design.sim.closed_loop import ClosedLoop, closed_loop
from vdva_design.sim.loop_functions import AUX_NAMES, OUTPUT_NAMES
from vdva_design.sim.plant_functions import (
    initial_plant_state,
    loop_parameters,
    plant_for_run,
    true_state,
)
from vdva_design.sim.rigid_body import STATE_NAMES
from vdva_design.sim.speed_sensor import sensed_controller
from vdva_design.tuning.resolve import resolve_scenario
from vdva_design.validation import validate_design

__all__ = [
    "SIMULATION_MODES",
    "TRAJECTORY_COLUMNS",
    "SimulationError",
    "SimulationResult",
    "scenario_design",
    "simulate",
]

#: The modes of :func:`simulate`.
SIMULATION_MODES = ("continuous", "sampled", "c")

#: Columns of ``trajectory.csv``: time, pose, the pose references, the inputs,
#: then the online attitude references θ*, φ* of Eqs. 15–16.
TRAJECTORY_COLUMNS = ("t", *AXES, *(f"{a}_ref" for a in AXES), *OUTPUT_NAMES,
                      "phi_star", "theta_star")

#: The default plant of a result.
_IDEAL = PlantSpec()

_AUX = {name: k for k, name in enumerate(AUX_NAMES)}
_POSE_REF = [_AUX[f"{a}_ref"] for a in AXES]


@dataclass
class SimulationResult:
    """A closed-loop trajectory on a uniform grid (one row per time).

    Attributes
    ----------
    t : ndarray (n,)
        Time, s.
    state : ndarray (n, 12)
        Plant state (x, y, z, φ, θ, ψ, ẋ, ẏ, ż, φ̇, θ̇, ψ̇): m, rad, m/s, rad/s, in the
        controller's convention, of the *true* state (without the measurement's bias,
        noise and delay). For the rigid-body plant: the ZYX angles of the world-to-body
        rotation and the Euler rates (:mod:`vdva_design.model.attitude`).
    controller_state : ndarray (n, n_ξ)
        Absorber states (η_k, η̇_k in :data:`~vdva_design.design.AXES` order), then the
        command filter (φ_c, φ̇_c, θ_c, θ̇_c) when used.
    inputs : ndarray (n, 4)
        (u, τ_φ, τ_θ, τ_ψ) applied from each time on, after the controller's saturation
        (u in [0, max_thrust], |τ_i| ≤ max_torque_i) in every mode: N, N·m.
    reference : ndarray (n, 12)
        The planned references (x*, ẋ*, ẍ*, …, ψ̈*) the controller sees.
    pose_ref : ndarray (n, 6)
        (x*, y*, z*, φ_ref, θ_ref, ψ*): the references of the six loops; φ_ref and
        θ_ref are the command-filter outputs (or φ*, θ* without the filter).
    attitude_star : ndarray (n, 2)
        (θ*, φ*) of Eqs. 15–16, rad.
    virtual_control : ndarray (n, 6)
        v_x … v_ψ of Eq. 14: N or N·m.
    disturbance : ndarray (n, 6)
        (f_x, f_y, f_z, τ_φd, τ_θd, τ_ψd): N, N·m.
    noise : ndarray (n, 6)
        Noise added to the measured pose (Eq. 23), m and rad.
    status : ndarray (n,) of int
        Controller status word (:data:`~vdva_design.model.status_word.STATUS_WORD`);
        in continuous mode the law's limit bits 3–6 and 8
        (:data:`~vdva_design.model.status_word.LIMIT_BITS`) that acted at any RK4 stage of
        the step from that time.
    design : Design
        The design actually simulated (absorbers removed if the scenario says so).
    scenario : Scenario
    mode : str
    backend : str
        ``"c"`` (compiled, cached) or ``"vm"`` (CasADi's virtual machine); ``"c"`` in
        mode ``"c"``.
    cache_hit : bool
        The compiled loop (mode ``"c"``: the compiled generated step) was found in the cache.
    library : Path or None
    plant : PlantSpec
        The plant flown (:mod:`vdva_design.scenarios.plant`).
    plant_state : ndarray (n, n_p) or None
        The plant's own state: for ``"rigid-body"`` the 17 entries of
        :data:`~vdva_design.sim.rigid_body.STATE_NAMES` (m, m/s, quaternion, rad/s, rotor
        speeds rad/s); for ``"ideal"`` the same 12 entries as ``state``.
    """

    t: np.ndarray
    state: np.ndarray
    controller_state: np.ndarray
    inputs: np.ndarray
    reference: np.ndarray
    pose_ref: np.ndarray
    attitude_star: np.ndarray
    virtual_control: np.ndarray
    disturbance: np.ndarray
    noise: np.ndarray
    status: np.ndarray
    design: Design
    scenario: Scenario
    mode: str
    backend: str = "c"
    cache_hit: bool = False
    library: Path | None = None
    plant: PlantSpec = _IDEAL
    plant_state: np.ndarray | None = None

    @property
    def pose(self) -> np.ndarray:
        """(n, 6) pose (x, y, z, φ, θ, ψ): m, rad."""
        return self.state[:, :6]

    def error(self, axis: str) -> np.ndarray:
        """Tracking error e = i − i_ref of ``axis`` (m or rad), as the loop sees it without noise."""
        k = AXES.index(axis)
        return self.state[:, k] - self.pose_ref[:, k]

    def window(self, t0: float, t1: float) -> np.ndarray:
        """Boolean mask of the rows with t0 ≤ t ≤ t1 (s)."""
        eps = 1e-9 * max(1.0, abs(t1))
        return (self.t >= t0 - eps) & (self.t <= t1 + eps)

    def trajectory_table(self) -> np.ndarray:
        """The :data:`TRAJECTORY_COLUMNS` as an (n, 21) array."""
        return np.column_stack([self.t, self.pose, self.pose_ref, self.inputs,
                                self.attitude_star[:, 1], self.attitude_star[:, 0]])

    def to_csv(self) -> str:
        """``trajectory.csv``: a header of :data:`TRAJECTORY_COLUMNS`, one row per time.

        SI units (s, m, rad, N, N·m), 10 significant digits, ``\\n`` line ends.
        """
        buf = io.StringIO()
        np.savetxt(buf, self.trajectory_table(), delimiter=",", fmt="%.10g",
                   header=",".join(TRAJECTORY_COLUMNS), comments="")
        return buf.getvalue()


class SimulationError(RuntimeError):
    """The trajectory left the model's domain (non-finite, or |φ| or |θ| ≥ π/2).

    Attributes
    ----------
    time : float
        When it happened, s.
    reason : str
    result : SimulationResult
        The trajectory up to (not including) that time.
    """

    def __init__(self, time: float, reason: str, result: SimulationResult):
        self.time = time
        self.reason = reason
        self.result = result
        super().__init__(f"simulation stopped at t = {time:.6g} s: {reason}")


def scenario_design(scenario: Scenario, design: Design | None = None) -> Design:
    """The design a scenario runs on: ``design`` if given, else the scenario's preset.

    Scenario 2 names ``"paper-2"`` (absorbers at its own disturbance frequencies);
    a scenario without a design name runs the paper's design. The preset is resolved
    as every command resolves a design (:func:`vdva_design.tuning.resolve.resolve_scenario`,
    method ``paper``).
    """
    if design is not None:
        return design
    return resolve_scenario(scenario).design


def simulate(design: Design, scenario: Scenario, mode: str = "continuous", *,
             backend: str = "auto", plant: PlantSpec | None = None,
             controller=None) -> SimulationResult:
    """Simulate the nonlinear closed loop of ``design`` on ``scenario``.

    Parameters
    ----------
    design : Design
        The controller and vehicle. If ``scenario.absorbers`` is False every
        absorber is removed first (case 2.2).
    scenario : Scenario
    mode : {"continuous", "sampled", "c"}
        ``"continuous"``: plant and the continuous controller by RK4 at
        ``scenario.step``, with the sampled law's limits
        (:mod:`vdva_design.model.continuous_law`). ``"sampled"``: the discrete controller step at
        ``design.controller.rate`` with zero-order hold, the plant sub-stepped by
        RK4 at ≤ ``scenario.step``; one row per controller period. ``"c"``: as
        ``"sampled"``, the step being the generated C (compiled at the design's
        precision, loaded by ctypes; :mod:`vdva_design.sim.c_in_the_loop`); same plant
        integration, disturbances and noise.
    backend : {"auto", "c", "vm"}
        How the CasADi loop runs, see :func:`vdva_design.sim.closed_loop.closed_loop`
        (not used by mode ``"c"``).
    plant : PlantSpec, optional
        The plant flown; default ``scenario.plant``, else the ideal plant (Eq. 3 with the
        design's parameters: the paper's loop, unchanged). ``"rigid-body"``: the 6-DoF
        plant of :mod:`vdva_design.sim.plant_functions`, every mode. A measurement delay
        (``delay_samples`` > 0) counts controller periods and exists only in modes
        ``"sampled"`` and ``"c"``.
    controller : optional
        Another controller step in place of vdva's (mode ``"sampled"`` only; a baseline of
        :func:`vdva_design.model.baseline_law.baseline_controller`, its ``design`` the
        vehicle and limits; :mod:`vdva_design.sim.loop_controller`). ``controller_state``
        is then its state.

    Returns
    -------
    SimulationResult
        On the grid t_k = k·period, k = 0 … round(duration / period), where the
        period is ``scenario.step`` (continuous) or 1/rate (sampled).

    Raises
    ------
    ConfigError
        Invalid scenario or plant, a grid period longer than the scenario, mode ``"c"``
        without a C compiler (field ``mode``), or a measurement delay in continuous
        mode (field ``plant.delay_samples``).
    SimulationError
        A state became non-finite or |φ| or |θ| reached π/2; carries the time and
        the trajectory so far.
    """
    if mode not in SIMULATION_MODES:
        raise ConfigError("mode", f"must be 'continuous', 'sampled' or 'c', got {mode!r}")
    validate_scenario(scenario, "scenario")
    spec = plant if plant is not None else (scenario.plant or PlantSpec())
    if not isinstance(spec, PlantSpec):
        raise ConfigError("plant", f"must be a PlantSpec, got {spec!r}")
    validate_plant(spec, "plant")
    if mode == "continuous" and spec.delay_samples:
        raise ConfigError("plant.delay_samples", "a measurement delay counts controller periods; "
                          "continuous mode has none (use mode sampled or c)")
    if controller is not None and mode != "sampled":
        raise ConfigError("mode", f"another controller step runs in mode 'sampled', not {mode!r}")
    if not scenario.absorbers:
        design = design.without_absorbers()
    if design.adaptive_absorbers() and mode == "continuous":
        raise ConfigError("mode", "a design with moving absorbers (source = 'rotor') runs in "
                          "mode 'sampled' or 'c', not 'continuous': the continuous law of "
                          "Eqs. 13-16 has fixed Ω")
    validate_design(design)
    if controller is None and spec.speed_sensor().active and has_rotor_input(design):
        if mode != "sampled":     # the sensor is a controller step of its own: sampled only
            raise ConfigError("mode", f"a rotor speed sensor (plant.speed_sensor_*) runs in mode "
                              f"'sampled', not {mode!r}")
        controller = sensed_controller(design, spec.speed_sensor())
    if mode == "c":
        loop = c_loop(design, scenario, spec)
        lp = loop.plant_model
    else:   # one loop per structure; this run's numbers are its parameters p
        loop = closed_loop(design, scenario, mode, backend=backend, plant=spec,
                           controller=controller)
        lp = None if loop.plant is None else plant_for_run(loop.plant, design, spec)
    period = loop.period
    if period > scenario.duration:
        field_name = "scenario.step" if mode == "continuous" else "controller.rate"
        raise ConfigError(field_name, f"a period of {period:g} s is longer than the scenario "
                          f"({scenario.duration:g} s)")
    n = round(scenario.duration / period)
    t = np.arange(n + 1) * period
    noise = noise_samples(scenario, n + 1).T if scenario.noise is not None else None
    state0 = _initial_state(scenario, loop, t)
    x0p = state0 if lp is None else initial_plant_state(lp, state0)
    xi0 = np.zeros(loop.nx - x0p.size) if mode == "continuous" else initial_state(design)
    p = None if mode == "c" else loop_parameters(design, scenario, mode, lp)
    if controller is not None:
        xi0, p = controller.initial_state, np.concatenate([p, controller.parameters])
    x0 = np.concatenate([x0p, xi0])
    run = loop.run(x0, t, noise) if mode == "c" else loop.run(x0, t, noise, p)
    m = run.x.shape[0]
    aux = run.aux
    npl = 12 if lp is None else lp.nx
    state = run.x[:, :12] if lp is None else true_state(lp, run.x)
    result = SimulationResult(
        t=t[:m], state=state, controller_state=run.x[:, x0p.size:], inputs=run.out,
        reference=aux[:, :12],
        pose_ref=aux[:, _POSE_REF],
        attitude_star=aux[:, _AUX["theta_star"]:_AUX["phi_star"] + 1],
        virtual_control=aux[:, _AUX["v_x"]:_AUX["v_psi"] + 1],
        disturbance=aux[:, _AUX["f_x"]:_AUX["tau_psi_d"] + 1],
        noise=np.zeros((m, 6)) if noise is None else noise[:m],
        status=run.status.astype(np.int64), design=design, scenario=scenario, mode=mode,
        backend=loop.backend, cache_hit=loop.cache_hit, library=loop.library, plant=spec,
        plant_state=run.x[:, :npl])
    if run.stop is not None:
        raise SimulationError(float(t[run.stop]) if run.stop < t.size else float(n * period),
                              _reason(run.bad_state, npl), result)
    return result


def _initial_state(scenario: Scenario, loop, t: np.ndarray) -> np.ndarray:
    """``scenario.initial_state()``: the pose the references start at, then the initial rates.

    The references at t = 0 are read from the loop's own table (the CasADi expressions its
    step reads, :meth:`~vdva_design.sim.closed_loop.ClosedLoop.reference_table`), so a loop
    from the disk cache needs no SymPy; other loops go through a scenario of only what the
    state depends on (its SymPy references memoised: a study's runs share one evaluation).
    """
    if scenario.initial_pose is None and isinstance(loop, ClosedLoop) and t.size:
        r = loop.reference_table(t)[0]
        return np.array([r[0], r[3], r[6], 0.0, 0.0, r[9], *scenario.initial_rates], dtype=float)
    return Scenario(name="", references=scenario.references, initial_pose=scenario.initial_pose,
                    initial_rates=scenario.initial_rates).initial_state()


def _reason(x: np.ndarray, npl: int = 12) -> str:
    if npl == 17 and np.all(np.isfinite(x)):      # the rigid body: the controller's angles
        angles = measurement_from_quaternion(x[6:10], x[10:13])
        x = np.array([0.0, 0.0, 0.0, *angles[:3]])
    if not np.all(np.isfinite(x)):
        names = ([*AXES, *(f"d{a}" for a in AXES)] if npl == 12 else list(STATE_NAMES))
        bad = [names[k] if k < npl else f"controller[{k - npl}]"
               for k in np.flatnonzero(~np.isfinite(x))]
        return f"non-finite state ({', '.join(bad[:4])})"
    phi, theta = x[3], x[4]
    return (f"tilt past ±π/2 (φ = {phi:.4g} rad, θ = {theta:.4g} rad): the model of Eq. 3 "
            "and the thrust of Eq. 13 are singular there")
