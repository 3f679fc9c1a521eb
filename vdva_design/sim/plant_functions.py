r"""The plant in the loop: the ideal Eq. 3 or the rigid body, behind the controller's measurement.

:func:`loop_plant` turns a :class:`~vdva_design.scenarios.plant.PlantSpec` into the CasADi
pieces the closed loop needs (:class:`LoopPlant`):

``dynamics`` (x[n_p], w[4], d[6], q) → ẋ[n_p]
    ``"ideal"``: Eq. 3 with the design's parameters
    (:func:`~vdva_design.sim.loop_functions.plant_function`, n_p = 12).
    ``"rigid-body"``: the controller's wrench w = (u, τ_φ, τ_θ, τ_ψ) becomes rotor force
    commands by Eq. 1 with the *design's* arm and drag ratio
    (:func:`~vdva_design.model.rotors.rotor_forces`), which the rigid body of
    :func:`~vdva_design.sim.rigid_body.rigid_body_function` turns into rotor speeds
    (ω_cmd = √(max(F, 0)/k_f), clipped to the speed limit, first-order lag τ_m) and so
    into thrust and moments: saturation happens at the rotors, as on a vehicle. Eq. 3's
    disturbance d is applied as :func:`~vdva_design.sim.rigid_body.body_disturbance`
    (world force, body moment −τ_d). n_p = 17 (:data:`~vdva_design.sim.rigid_body.STATE_NAMES`).
    The true parameters q (mass, inertia, arm, offset, τ_m, speed limit, drag:
    :data:`~vdva_design.sim.rigid_body.RUNTIME_FIELDS`) are an input, not constants, so
    every spec of one :func:`plant_structure` flies one compiled loop.
``measure`` x[n_p] → y[12]
    The true state in the controller's convention (x, y, z, φ, θ, ψ, ẋ, ẏ, ż, φ̇, θ̇, ψ̇):
    the identity for ``"ideal"``; for ``"rigid-body"`` the ZYX angles of the
    world-to-body rotation and the Euler rates −W⁻¹ω_B of
    :func:`~vdva_design.model.attitude.measurement_expressions`.

What the controller is given at a sample is ``measure(x) + bias + noise`` (bias and noise
on the pose), delayed by ``delay_samples`` controller periods: the loop state carries a
ring buffer of the last ``delay_samples`` measurements, newest first, between the plant
state and the controller state (:func:`delayed_measurement`). The buffer starts full of
the initial state's measurement (plus bias). A delay needs a controller period, so it
exists in modes ``sampled`` and ``c``; mode ``continuous`` rejects it
(:func:`vdva_design.sim.simulate.simulate`).

The default plant (ideal, no delay, no bias; :func:`is_plain_ideal`) is not built here: the
loop is then exactly the one of :mod:`vdva_design.sim.loop_functions`, so every committed
run is unchanged to the last bit.

Examples
--------
>>> from vdva_design.design import paper_design
>>> from vdva_design.scenarios.plant import PlantSpec
>>> p = loop_plant(paper_design(), PlantSpec("rigid-body"))
>>> p.nx, p.delay, p.n_buffer
(17, 0, 0)
>>> x0 = initial_plant_state(p, [0.0, 0.0, 1.0, 0.0, 0.0, 0.3] + [0.0] * 6)
>>> [round(float(v), 12) + 0.0 for v in p.measure(x0).full().ravel()[:6]]
[0.0, 0.0, 1.0, 0.0, 0.0, 0.3]
>>> q = plant_parameters(p)
>>> float(abs(p.dynamics(x0, [0.98 * 9.81, 0, 0, 0], [0.0] * 6, q)).full().max()) < 1e-12
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from vdva_design.design import Design
from vdva_design.model.attitude import measurement_expressions
from vdva_design.model.rotors import rotor_forces
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.disturbance_signals import (
    _Disturbances,
    disturbance_parameter_count,
    disturbance_parameters,
)
from vdva_design.sim.loop_controller import controller_inputs, controller_sizes, controller_step
from vdva_design.sim.loop_functions import (
    MODES,
    _any_flags,
    _controller_parts,
    _loop_parts,
    _period,
    _plant_period,
    loop_deltas,
    noise_input,
    plant_function,
    reference_offsets,
)
from vdva_design.sim.rigid_body import (
    RUNTIME_FIELDS,
    body_disturbance,
    rigid_body_function,
    rigid_body_state,
    runtime_parameters,
    runtime_structure,
)
from vdva_design.sim.rigid_body_parameters import RigidBodyParameters

__all__ = [
    "LoopPlant",
    "delayed_measurement",
    "initial_plant_state",
    "is_plain_ideal",
    "loop_parameters",
    "loop_plant",
    "plant_for_run",
    "plant_parameters",
    "plant_period_function",
    "plant_step_function",
    "plant_structure",
    "rigid_body_parameters",
    "states_ok",
    "tilt_check_c",
    "true_state",
]


@dataclass(frozen=True)
class LoopPlant:
    """The plant of one closed loop (see the module notes).

    Attributes
    ----------
    spec : PlantSpec
    nx : int
        Plant states: 12 (ideal) or 17 (rigid body).
    dynamics : casadi.Function
        (x[nx], w[4], d[6], q) → ẋ[nx]; w = (u, τ_φ, τ_θ, τ_ψ) in N, N·m; d as Eq. 3's;
        q the true parameters (:func:`~vdva_design.sim.rigid_body.runtime_parameters`, 13;
        none for the ideal plant).
    measure : casadi.Function
        x[nx] → y[12], the true state in the controller's convention (m, rad, m/s, rad/s).
    params : RigidBodyParameters or None
        The true vehicle (rigid body only). The functions take its runtime fields as ``q``
        (:func:`plant_parameters`), so one LoopPlant serves every spec of the same
        :func:`plant_structure`; :func:`plant_for_run` gives it another spec's numbers.
    """

    spec: PlantSpec
    nx: int
    dynamics: ca.Function
    measure: ca.Function
    params: RigidBodyParameters | None = None

    @property
    def n_q(self) -> int:
        """Entries of the true parameters ``q`` the dynamics take."""
        return self.dynamics.size1_in(3)

    @property
    def delay(self) -> int:
        """Measurement delay, controller periods."""
        return self.spec.delay_samples

    @property
    def n_buffer(self) -> int:
        """Entries of the delay ring buffer in the loop state (12 per period of delay)."""
        return 12 * self.delay

    @property
    def bias(self) -> np.ndarray:
        """The constant measurement bias on y (12): the spec's on the pose, 0 on the rates."""
        return np.concatenate([np.asarray(self.spec.bias, dtype=float), np.zeros(6)])


def is_plain_ideal(spec: PlantSpec | None) -> bool:
    """True for the paper's loop: no spec, or ideal without delay and bias."""
    return spec is None or (spec.model == "ideal" and spec.delay_samples == 0
                            and not any(spec.bias))


def rigid_body_parameters(design: Design, spec: PlantSpec) -> RigidBodyParameters:
    """The true vehicle of ``spec`` over ``design``'s (relative errors, offsets, lag, limits).

    ``motor_time_constant`` None is the vehicle's own (``vehicle.motor_time_constant`` if
    the design has one, else 0: instant motors). ``rotor_speed_max`` ``inf`` keeps the
    design's limit √(F_max/k_f) of ``vehicle.max_rotor_force`` (none if that is ``inf``).
    """
    tau = spec.motor_time_constant
    if tau is None:
        tau = float(getattr(design.vehicle, "motor_time_constant", 0.0))
    extra = {} if math.isinf(spec.rotor_speed_max) else {"rotor_speed_max": spec.rotor_speed_max}
    return RigidBodyParameters.from_design(
        design, mass_error=spec.mass_error, inertia_error=tuple(spec.inertia_error),
        arm_length_error=spec.arm_length_error, motor_time_constant=float(tau),
        com_offset=tuple(spec.com_offset), linear_drag=tuple(spec.linear_drag),
        geometry=spec.geometry, **extra)


def plant_structure(design: Design, spec: PlantSpec) -> tuple:
    """What the loop of ``spec`` builds in (equal keys: one compiled loop serves both).

    The model, the delay length and, for the rigid body, the geometry and the fixed
    coefficients (:func:`~vdva_design.sim.rigid_body.runtime_structure`); the relative
    errors, offsets, τ_m, limits, drag and bias are runtime parameters.
    """
    if spec.model == "ideal":
        return ("ideal", spec.delay_samples)
    return (spec.model, spec.delay_samples, runtime_structure(rigid_body_parameters(design, spec)))


def loop_plant(design: Design, spec: PlantSpec) -> LoopPlant:
    """The :class:`LoopPlant` of ``spec`` for ``design``.

    Parameters
    ----------
    design : Design
        The controller's design: the ideal plant's parameters, Eq. 1's arm and drag ratio,
        and the base of the rigid body's true parameters.
    spec : PlantSpec
    """
    if spec.model == "ideal":
        X, W, D, Q = ca.SX.sym("x", 12), ca.SX.sym("w", 4), ca.SX.sym("d", 6), ca.SX.sym("q", 0)
        ideal = plant_function(design)
        dynamics = ca.Function("vdva_plant", [X, W, D, Q], [ideal(X, W, D)],
                               ["x", "u", "d", "q"], ["xdot"])
        return LoopPlant(spec=spec, nx=12, dynamics=dynamics,
                         measure=ca.Function("vdva_measure", [X], [X], ["x"], ["y"]))
    params = rigid_body_parameters(design, spec)
    body = rigid_body_function(params, runtime=True)
    X, W, D = ca.SX.sym("x", 17), ca.SX.sym("w", 4), ca.SX.sym("d", 6)
    Q = ca.SX.sym("q", len(RUNTIME_FIELDS))
    v = design.vehicle
    forces = rotor_forces(W[0], W[1], W[2], W[3], v.arm_length, v.drag_coefficient)   # Eq. 1
    xdot = body(X, ca.vertcat(*forces), body_disturbance(D), Q)[0]
    dynamics = ca.Function("vdva_rigid_plant", [X, W, D, Q], [xdot], ["x", "u", "d", "q"],
                           ["xdot"])
    m = measurement_expressions(X[6:10], X[10:13])
    measure = ca.Function("vdva_measure", [X], [ca.vertcat(X[0:3], m[0:3], X[3:6], m[3:6])],
                          ["x"], ["y"])
    return LoopPlant(spec=spec, nx=17, dynamics=dynamics, measure=measure, params=params)


def plant_for_run(plant: LoopPlant, design: Design, spec: PlantSpec) -> LoopPlant:
    """``plant`` (the same functions) with the numbers of ``spec``, of the same structure."""
    if plant.spec == spec:
        return plant
    params = None if spec.model == "ideal" else rigid_body_parameters(design, spec)
    return replace(plant, spec=spec, params=params)


def plant_parameters(plant: LoopPlant) -> list[float]:
    """The true parameters ``q`` of ``plant``'s dynamics (none for the ideal plant)."""
    return [] if plant.params is None else runtime_parameters(plant.params)


def loop_parameters(design: Design, scenario: Scenario, mode: str,
                    plant: LoopPlant | None) -> np.ndarray:
    """The runtime parameter vector ``p`` of the loop step of ``mode`` for this run.

    The disturbances (:func:`~vdva_design.sim.disturbance_signals.disturbance_parameters`), then
    for a loop with a plant the true parameters ``q`` (:func:`plant_parameters`) and the
    pose bias (6: m, rad). ``mode`` ``"c"`` gives the ``p`` of the plant period there
    (disturbances at the sampled offsets, then ``q``).
    """
    deltas = loop_deltas(design, scenario, "sampled" if mode == "c" else mode)
    p = disturbance_parameters(scenario, deltas)
    if plant is not None:
        p += plant_parameters(plant)
        if mode != "c":
            p += [float(b) for b in plant.spec.bias]
    return np.asarray(p, dtype=float)


def delayed_measurement(plant: LoopPlant, y_now, buffer):
    """(what the controller is given, the next buffer) for a fresh sample ``y_now`` (12).

    ``buffer`` holds the last ``delay`` samples, newest first (12 each); the controller is
    given the oldest, and ``y_now`` enters at the front. Without delay: ``y_now`` itself.
    CasADi expressions.
    """
    if plant.delay == 0:
        return y_now, ca.SX(0, 1)
    n = plant.n_buffer
    return buffer[n - 12:n], ca.vertcat(y_now, buffer[:n - 12])


def initial_plant_state(plant: LoopPlant, state12: Sequence[float]) -> np.ndarray:
    """Plant state then the full delay buffer for an Eq. 3 state (x, y, z, φ, θ, ψ and rates).

    The rigid body starts with its rotors at the hover speed of the true vehicle.
    """
    s = np.asarray(state12, dtype=float)
    x = s.copy() if plant.params is None else rigid_body_state(plant.params, s)
    if plant.delay == 0:
        return x
    y0 = np.asarray(plant.measure(x), dtype=float).ravel() + plant.bias
    return np.concatenate([x, np.tile(y0, plant.delay)])


def true_state(plant: LoopPlant, rows: np.ndarray) -> np.ndarray:
    """The (n, 12) controller-convention state of (n, nx) plant states (no bias, no noise)."""
    rows = np.asarray(rows, dtype=float)
    if plant.params is None or rows.shape[0] == 0:
        return rows[:, :12].copy()
    return np.asarray(plant.measure.map(rows.shape[0])(rows[:, :plant.nx].T)).T


def states_ok(plant: LoopPlant | None, rows: np.ndarray) -> np.ndarray:
    """Per row: finite, and the controller's |φ|, |θ| < π/2 (the model's domain).

    For the rigid body |φ|, |θ| < π/2 ⇔ cos φ cos θ = R₃₃ > 0 ⇔ q_w² + q_z² > q_x² + q_y²
    (the thrust points up), which needs no angles.
    """
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    finite = np.isfinite(rows).all(axis=1)
    with np.errstate(invalid="ignore"):
        if plant is None or plant.params is None:
            level = (np.abs(rows[:, 3]) < math.pi / 2) & (np.abs(rows[:, 4]) < math.pi / 2)
        else:
            q = rows[:, 6:10]
            level = q[:, 0] ** 2 + q[:, 3] ** 2 > q[:, 1] ** 2 + q[:, 2] ** 2
    return finite & level


def tilt_check_c(plant: LoopPlant | None) -> str | None:
    """The C condition on the new state ``xn`` that :func:`states_ok` checks; None: the ideal's."""
    if plant is None or plant.params is None:
        return None
    return "!(xn[6] * xn[6] + xn[9] * xn[9] > xn[7] * xn[7] + xn[8] * xn[8])"


# --------------------------------------------------------------------------- the loop steps

def plant_step_function(design: Design, scenario: Scenario, mode: str,
                        plant: LoopPlant, *, controller=None) -> ca.Function:
    """One closed-loop step on ``plant``: (x, t, n, p, r) → (x_next, out, aux, status).

    As :func:`vdva_design.sim.loop_functions.step_function` (same controller, references,
    disturbances, RK4 and outputs), with the loop state (plant ``nx``, delay buffer
    ``n_buffer``, controller) and the measurement ``measure(x) + bias + n`` (delayed in
    sampled mode, :func:`delayed_measurement`). ``controller``: another controller step in
    sampled mode (:func:`vdva_design.sim.loop_controller.controller_step`).
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if controller is not None and mode != "sampled":
        raise ValueError("another controller step runs in sampled mode only")
    model, consts, _ = _loop_parts(design)
    npl, nb = plant.nx, plant.n_buffer
    nxi, nc = controller_sizes(model, controller, design, mode)
    X, T, N = ca.SX.sym("x", npl + nb + nxi), ca.SX.sym("t"), ca.SX.sym("n", 6)
    deltas = loop_deltas(design, scenario, mode)
    nd, nq = disturbance_parameter_count(scenario, deltas), plant.n_q
    P = ca.SX.sym("p", nd + nq + 6 + nc)
    h, nsub = _period(design, scenario, mode)
    dist = _Disturbances(scenario, T, P[:nd], deltas)
    q = P[nd:nd + nq]
    R = ca.SX.sym("r", 12 * len(reference_offsets(design, scenario, mode)))
    r0, d0 = R[:12], dist.at(0.0)
    offset = ca.vertcat(P[nd + nq:nd + nq + 6] + noise_input(scenario, N), ca.SX.zeros(6))

    def dynamics(x, w, d):
        return plant.dynamics(x, w, d, q)

    def sample(x):
        return plant.measure(x[:npl]) + offset

    if mode == "continuous":
        if nb:
            raise ValueError("a measurement delay needs a controller period (mode sampled or c)")

        def xdot(x, r, d):      # the law's limit flags too: the status word says which acted
            u, xi_dot, _, flags = _controller_parts(model, consts, sample(x), r, x[npl:], with_flags=True)
            return ca.vertcat(dynamics(x[:npl], u, d), xi_dot), flags

        r_half, r_end = R[12:24], R[24:36]
        d_half, d_end = dist.at(0.5 * h), dist.at(h)
        k1, f1 = xdot(X, r0, d0)
        k2, f2 = xdot(X + 0.5 * h * k1, r_half, d_half)
        k3, f3 = xdot(X + 0.5 * h * k2, r_half, d_half)
        k4, f4 = xdot(X + h * k3, r_end, d_end)
        x_next = X + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        outs, _, aux_c = _controller_parts(model, consts, sample(X), r0, X[npl:])
        status, aux = _any_flags([f1, f2, f3, f4]), ca.vertcat(r0, d0, aux_c)
    else:
        ctrl, pc = controller_step(design, controller, P[nd + nq + 6:])
        y, buffer = delayed_measurement(plant, sample(X), X[npl:npl + nb])
        outs, xi_next, status, v, star, att = ctrl.signals(
            y, r0, X[npl + nb:], pc, *controller_inputs(design, controller, dist))
        aux = ca.vertcat(r0, d0, v, star, att)
        x_next = ca.vertcat(_plant_period(dynamics, X[:npl], outs, dist, h, nsub), buffer, xi_next)
    return ca.Function("vdva_loop_step", [X, T, N, P, R], [x_next, outs, aux, status],
                       ["x", "t", "n", "p", "r"], ["x_next", "out", "aux", "status"], {"cse": True})


def plant_period_function(design: Design, scenario: Scenario, plant: LoopPlant) -> ca.Function:
    """``plant`` over one controller period: (x[nx], t, u[4], p) → x_next[nx].

    The RK4 sub-steps and disturbances of sampled mode, the wrench ``u`` held; ``p`` as
    ``loop_parameters(design, scenario, "c", plant)``. What mode ``c`` steps around the
    compiled controller (cf. :func:`vdva_design.sim.loop_functions.plant_period_function`,
    the ideal's).
    """
    deltas = loop_deltas(design, scenario, "sampled")
    nd, nq = disturbance_parameter_count(scenario, deltas), plant.n_q
    X, T, U, P = ca.SX.sym("x", plant.nx), ca.SX.sym("t"), ca.SX.sym("u", 4), ca.SX.sym("p", nd + nq)
    h, nsub = _period(design, scenario, "sampled")
    q = P[nd:]
    x_next = _plant_period(lambda x, w, d: plant.dynamics(x, w, d, q), X, U,
                           _Disturbances(scenario, T, P[:nd], deltas), h, nsub)
    return ca.Function("vdva_plant_period", [X, T, U, P], [x_next], ["x", "t", "u", "p"],
                       ["x_next"], {"cse": True})
