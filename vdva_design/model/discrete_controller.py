"""The discrete-time controller step: what the generated C runs, as a CasADi function.

One step at the controller rate 1/T (Hz), from the SymPy model of
:mod:`vdva_design.model.equations`:

1. position errors and virtual controls v_x, v_y, v_z (Eq. 14);
2. attitude references θ*, φ* (Eqs. 15–16), limited to ±tilt_limit;
3. the command filter (when ``attitude_reference="filter"``) supplies φ_c, φ̇_c,
   φ̈_c (and θ) from its state; it is advanced by its exact zero-order-hold map;
4. attitude virtual controls and the inputs (u, τ_φ, τ_θ, τ_ψ) of Eq. 13 (torques per
   ``controller.attitude_model``), with the measured φ, θ limited *before* the division
   by cos φ cos θ;
5. thrust and torque saturation;
6. every absorber advanced by its exact zero-order-hold map (poles at e^{±jΩT}).

Guards (PX4-style): a non-finite measurement or setpoint gives the safe output
(u = m g, τ = 0) and leaves the controller state as it was; a non-finite
controller state is reset to zero. The status word says what happened.

Inputs and outputs of :func:`discrete_step` (all column vectors, SI units):

====== ========================================================================
y      measured state (x, y, z, φ, θ, ψ, ẋ, ẏ, ż, φ̇, θ̇, ψ̇): m, rad, m/s, rad/s
r      setpoint (x*, ẋ*, ẍ*, y*, ẏ*, ÿ*, z*, ż*, z̈*, ψ*, ψ̇*, ψ̈*)
xi     controller state (η_k, η̇_k per absorber in AXES order, η_k, η̇_k/Ω_k for a moving
       one; then φ_c, φ̇_c,
       θ_c, θ̇_c with the command filter)
p      parameters, see :func:`parameter_names` and :func:`step_parameters`
rotor_speed  only with moving absorbers (``source = "rotor"``): the measured mean rotor
       speed w, rad/s (1), :mod:`vdva_design.model.adaptive_absorbers`; a design without
       them keeps the four inputs above
out    (u, τ_φ, τ_θ, τ_ψ): N, N·m
xi_next  controller state after the step
status   bit field, see :data:`STATUS_BITS`
====== ========================================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.linalg import expm

from vdva_design.design import AXES, Design
from vdva_design.model.adaptive_absorbers import (
    ROTOR_SPEED_INPUT,
    absorber_parameter_names,
    has_rotor_input,
)
from vdva_design.model.controller_law import absorber_state_names, controller_law
from vdva_design.model.equations import (
    command_filter,
)
from vdva_design.model.estimating_absorbers import (
    POSITIVE_PARAMETERS,
    estimator_numbers,
    estimator_parameter_names,
)
from vdva_design.model.numbers import axis_numbers

__all__ = [
    "SIGNAL_NAMES",
    "STATUS_BITS",
    "DiscreteController",
    "discrete_controller",
    "discrete_step",
    "filter_zoh",
    "initial_state",
    "law_step",
    "parameter_names",
    "positive_parameters",
    "state_names",
    "step_parameters",
]

#: Meaning of each bit of the status word (value = 1 << bit).
STATUS_BITS = {
    0: "measurement not finite: safe output, state held",
    1: "setpoint not finite: safe output, state held",
    2: "controller state not finite: reset to zero",
    3: "attitude reference limited to the tilt limit",
    4: "measured tilt beyond the tilt limit (thrust denominator guarded)",
    5: "thrust saturated",
    6: "torque saturated",
    7: "parameters not finite (or m, g, an Ω not > 0): safe output, state held",
    8: "vertical force command of Eqs. 15-16 below 0.1 m g: raised to it",
}


#: Outputs of :attr:`DiscreteController.signals` beyond the step's three, with their sizes:
#: the virtual controls v_x … v_ψ of Eq. 14 (N, N·m), the attitude references (θ*, φ*)
#: of Eqs. 15–16 after the tilt limit (rad), and the references the φ and θ loops track
#: (φ_ref, θ_ref: the command-filter states, or φ*, θ* without the filter; rad).
SIGNAL_NAMES = (("v", 6), ("attitude_star", 2), ("attitude_ref", 2))


def _counts(design: Design) -> tuple[int, ...]:
    return design.absorber_counts()


def parameter_names(design: Design) -> list[str]:
    """Names of the entries of the parameter vector ``p``, in order.

    Vehicle (m, g, J_x, J_y, J_z, J_r, Ω_n); per axis β0, β1 and per absorber
    k_a, Ω, cos ΩT, sin ΩT (a moving absorber: then its harmonic, omega_min, omega_max);
    the filter's ZOH map (when used); the limits; with moving absorbers the period T.
    """
    names = ["m", "g", "Jx", "Jy", "Jz", "Jr", "Omega_n"]
    for a, n in zip(AXES, _counts(design), strict=True):
        names += [f"beta0_{a}", f"beta1_{a}"]
        for k in range(n):
            names += [f"ka_{a}_{k}", f"omega_{a}_{k}", f"cos_{a}_{k}", f"sin_{a}_{k}"]
            ab = design.axes[a].absorbers[k]
            if ab.estimated:
                names += estimator_parameter_names(a, k)
            elif ab.adaptive:
                names += absorber_parameter_names(a, k)
    if design.controller.attitude_reference == "filter":
        names += ["filter_a11", "filter_a12", "filter_a21", "filter_a22", "filter_b1",
                  "filter_b2", "filter_w2", "filter_2zw"]
    names += ["tilt_limit", "max_thrust", "max_torque_phi", "max_torque_theta", "max_torque_psi"]
    if design.adaptive_absorbers():
        names.append("period")
    return names


def positive_parameters(names) -> list[str]:
    """The parameters among ``names`` the step divides by, which must be > 0: m, g (the
    0.1 m g floor of Eqs. 15–16), every Ω of the absorber maps and its range, the period,
    and an estimator's √(1 − k²/4) and amplitude_min (:mod:`~vdva_design.model.estimating_absorbers`)."""
    return [n for n in names if n in ("m", "g", "period") or n.startswith("omega_")
            or n.split("_")[0] in POSITIVE_PARAMETERS]


def state_names(design: Design) -> list[str]:
    """Names of the controller state entries (``xi``), in order."""
    names = absorber_state_names(design)     # the law's layout (controller_law)
    if design.controller.attitude_reference == "filter":
        names += ["phi_c", "dphi_c", "theta_c", "dtheta_c"]
    return names


def filter_zoh(omega: float, zeta: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH map (A_d, B_d) of the command filter ẍ = ω²(u − x) − 2ζω ẋ over ``period`` s.

    A and B are read off the model's filter (:func:`vdva_design.model.equations.command_filter`,
    linear in its input and state).
    """
    w2, damping = omega**2, 2.0 * zeta * omega
    A = np.array([[0.0, 1.0], [command_filter(0.0, 1.0, 0.0, w2, damping),
                               command_filter(0.0, 0.0, 1.0, w2, damping)]])
    B = np.array([[0.0], [command_filter(1.0, 0.0, 0.0, w2, damping)]])
    M = np.zeros((3, 3))
    M[:2, :2] = A * period
    M[:2, 2:] = B * period
    E = expm(M)
    return E[:2, :2], E[:2, 2]


def _limits(design: Design) -> list[float]:
    c = design.controller
    return [c.tilt_limit, c.max_thrust, *c.max_torque]


def step_parameters(design: Design) -> np.ndarray:
    """The parameter vector ``p`` of ``design`` (see :func:`parameter_names`).

    Examples
    --------
    >>> from vdva_design.design import paper_design
    >>> d = paper_design()
    >>> p = step_parameters(d)
    >>> float(dict(zip(parameter_names(d), p))["ka_x_0"])   # m_a Ω² = 0.49·25
    12.25
    """
    v = design.vehicle
    period = 1.0 / design.controller.rate
    p = [v.mass, v.g, *v.inertia, v.rotor_inertia, v.rotor_speed]
    for a in AXES:
        loop = design.axes[a]
        _M, beta0, beta1, *rest = axis_numbers(design, a)
        p += [beta0, beta1]
        for ab, ka in zip(loop.absorbers, rest[:len(loop.absorbers)], strict=True):
            p += [ka, ab.omega, math.cos(ab.omega * period), math.sin(ab.omega * period)]
            if ab.estimated:
                p += estimator_numbers(ab, period)
            elif ab.adaptive:
                p += [ab.harmonic, ab.omega_min, ab.omega_max]
    c = design.controller
    if c.attitude_reference == "filter":
        Ad, Bd = filter_zoh(c.filter_omega, c.filter_zeta, period)
        p += [Ad[0, 0], Ad[0, 1], Ad[1, 0], Ad[1, 1], Bd[0], Bd[1], c.filter_omega**2,
              2.0 * c.filter_zeta * c.filter_omega]
    p += _limits(design)
    if design.adaptive_absorbers():
        p.append(period)
    return np.array(p, dtype=float)


def initial_state(design: Design) -> np.ndarray:
    """Zero controller state (absorbers at rest, command filter at level attitude)."""
    return np.zeros(len(state_names(design)))


def _all_finite(x):
    """1 where every entry of ``x`` is finite.

    One sum instead of a test per entry: a NaN or ±Inf entry makes the sum NaN or
    ±Inf, which fails |Σ| < ∞. (Finite entries whose sum overflows, |Σ| > 1.8e308,
    are also refused — conservative, and far outside any flight envelope.)
    """
    if x.shape[0] == 0:
        return 1
    return ca.fabs(ca.sum1(x)) < ca.inf


@dataclass(frozen=True)
class DiscreteController:
    """The one discrete controller of a design: what the C runs and what the simulator records.

    Both functions are built from the same CasADi expressions, so the signals are the
    step's own values, never a recomputation.

    Attributes
    ----------
    design : Design
    step : casadi.Function
        (y, r, xi, p) → (out, xi_next, status): the step the generated C runs
        (:func:`vdva_design.model.rotors.embedded_step`, the C reference cases).
    signals : casadi.Function
        (y, r, xi, p) → (out, xi_next, status, v, attitude_star, attitude_ref): the same
        step with the internal signals of :data:`SIGNAL_NAMES` as extra outputs; the
        sampled simulation runs this one. Never generated to C.
        With moving absorbers both take a fifth input, ``rotor_speed`` (rad/s).
    parameters : ndarray
        ``p`` of ``design`` (:func:`step_parameters`).
    initial_state : ndarray
        ``xi`` at rest (:func:`initial_state`).
    """

    design: Design
    step: ca.Function
    signals: ca.Function
    parameters: np.ndarray
    initial_state: np.ndarray


def law_step(design: Design, *, name: str = "vdva_law") -> ca.Function:
    """The unguarded law (y, r, xi, p) → (out, xi_next, flags) of ``design``: what the guarded
    step computes on a good step (finite y, r, xi and valid p), its status bits 3–6 and 8 in
    ``flags`` (:func:`vdva_design.model.controller_law.controller_law`). The generated C
    evaluates this one behind guards of its own."""
    pnames = parameter_names(design)
    Y, R = ca.SX.sym("y", 12), ca.SX.sym("r", 12)
    XI, P = ca.SX.sym("xi", len(state_names(design))), ca.SX.sym("p", len(pnames))
    W, extra, extra_names = _rotor_input(design)
    law = controller_law(design, Y, R, XI, {n: P[i] for i, n in enumerate(pnames)}, W)
    xi_next = ca.vertcat(*law.xi_next) if law.xi_next else ca.SX(0, 1)
    return ca.Function(name, [Y, R, XI, P, *extra], [law.out, xi_next, law.flags],
                       ["y", "r", "xi", "p", *extra_names], ["out", "xi_next", "flags"],
                       {"cse": True})


def _rotor_input(design: Design):
    """(the rotor speed symbol or None, the extra inputs, their names) of the step of ``design``."""
    if not has_rotor_input(design):
        return None, [], []
    W = ca.SX.sym(ROTOR_SPEED_INPUT)
    return W, [W], [ROTOR_SPEED_INPUT]


def discrete_step(design: Design, *, name: str = "vdva_step") -> ca.Function:
    """The controller step of ``design`` as a CasADi SX function (y, r, xi, p) → (out, xi_next, status).

    The gains and limits are inputs (``p``), so one compiled step serves any
    design with the same absorber counts and filter choice. The
    :attr:`DiscreteController.step` of :func:`discrete_controller`.
    """
    return discrete_controller(design, name=name).step


def discrete_controller(design: Design, *, name: str = "vdva_step") -> DiscreteController:
    """The :class:`DiscreteController` of ``design``; its step function is called ``name``.

    Examples
    --------
    >>> from vdva_design.design import paper_design
    >>> ctrl = discrete_controller(paper_design())
    >>> ctrl.signals.name_out()
    ['out', 'xi_next', 'status', 'v', 'attitude_star', 'attitude_ref']
    >>> y = np.zeros(12); y[0] = 0.01              # 1 cm off in x
    >>> out, _, status, v, star, _ = ctrl.signals(y, np.zeros(12), ctrl.initial_state,
    ...                                           ctrl.parameters)
    >>> loop = paper_design().axes["x"]          # v_x = −(β0 + k_a) e_x at η = 0 (N)
    >>> bool(abs(float(v[0]) + (loop.beta0 + loop.absorbers[0].stiffness) * 0.01) < 1e-12)
    True
    >>> bool(star[0] > 0), float(star[1])          # θ* > 0 steers back to x* = 0, φ* = 0
    (True, 0.0)
    """
    pnames = parameter_names(design)
    snames = state_names(design)
    Y = ca.SX.sym("y", 12)
    R = ca.SX.sym("r", 12)
    XI = ca.SX.sym("xi", len(snames))
    P = ca.SX.sym("p", len(pnames))
    par = {n: P[i] for i, n in enumerate(pnames)}

    ok_y, ok_r, ok_xi = _all_finite(Y), _all_finite(R), _all_finite(XI)
    # Parameters: finite, and the ones the step divides by strictly positive.
    divisors = [P[pnames.index(n)] for n in positive_parameters(pnames)]
    ok_p = ca.logic_and(_all_finite(P), ca.mmin(ca.vertcat(*divisors)) > 0)
    # Sanitise before any arithmetic, so no NaN or division by zero is ever evaluated.
    zeros12 = ca.SX.zeros(12)
    y_s = ca.if_else(ok_y, Y, zeros12)
    r_s = ca.if_else(ok_r, R, zeros12)
    xi_s = ca.if_else(ok_xi, XI, ca.SX.zeros(XI.shape[0])) if XI.shape[0] else XI
    p_safe = ca.vertcat(*[ca.if_else(ok_p, P[i], v) for i, v in
                          enumerate(step_parameters(design))])
    par = {n: p_safe[i] for i, n in enumerate(pnames)}

    W, extra, extra_names = _rotor_input(design)
    law = controller_law(design, y_s, r_s, xi_s, par, W)

    good = ca.logic_and(ca.logic_and(ok_y, ok_r), ok_p)
    safe_out = ca.vertcat(par["m"] * par["g"], 0.0, 0.0, 0.0)
    out = ca.if_else(good, law.out, safe_out)
    xi_next_v = ca.if_else(good, ca.vertcat(*law.xi_next), xi_s) if law.xi_next else ca.SX(0, 1)
    status = (ca.logic_not(ok_y) * 1 + ca.logic_not(ok_r) * 2 + ca.logic_not(ok_xi) * 4
              + ca.logic_not(ok_p) * 128 + good * law.flags)
    inputs, in_names = [Y, R, XI, P, *extra], ["y", "r", "xi", "p", *extra_names]
    step = ca.Function(name, inputs, [out, xi_next_v, status], in_names,
                       ["out", "xi_next", "status"])
    signals = ca.Function(f"{name}_signals", inputs,
                          [out, xi_next_v, status, law.v, law.star, law.attitude_ref],
                          in_names,
                          ["out", "xi_next", "status", *(n for n, _ in SIGNAL_NAMES)])
    return DiscreteController(design=design, step=step, signals=signals,
                              parameters=step_parameters(design), initial_state=initial_state(design))
