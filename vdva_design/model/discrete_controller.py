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
status   bit field, see :data:`~vdva_design.model.status_word.STATUS_WORD`
====== ========================================================================
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from vdva_design.design import Design
from vdva_design.model.adaptive_absorbers import ROTOR_SPEED_INPUT, has_rotor_input
from vdva_design.model.controller_law import controller_law
from vdva_design.model.layout import state_layout, step_layout
from vdva_design.model.status_word import (
    MEASUREMENT_STATUS_BIT,
    PARAMETER_STATUS_BIT,
    SETPOINT_STATUS_BIT,
    STATE_STATUS_BIT,
)

__all__ = [
    "SIGNAL_NAMES",
    "DiscreteController",
    "discrete_controller",
    "discrete_step",
    "guard_status",
    "initial_state",
    "law_step",
    "parameter_names",
    "state_names",
    "step_parameters",
]

#: Outputs of :attr:`DiscreteController.signals` beyond the step's three, with their sizes:
#: the virtual controls v_x … v_ψ of Eq. 14 (N, N·m), the attitude references (θ*, φ*)
#: of Eqs. 15–16 after the tilt limit (rad), and the references the φ and θ loops track
#: (φ_ref, θ_ref: the command-filter states, or φ*, θ* without the filter; rad).
SIGNAL_NAMES = (("v", 6), ("attitude_star", 2), ("attitude_ref", 2))


def parameter_names(design: Design) -> list[str]:
    """Names of the entries of the parameter vector ``p``, in order
    (:func:`~vdva_design.model.layout.step_layout`).

    Vehicle (m, g, J_x, J_y, J_z, J_r, Ω_n); per axis β0, β1 and per absorber
    k_a, Ω, cos ΩT, sin ΩT (a moving absorber: then its harmonic, omega_min, omega_max);
    the filter's ZOH map (when used); the limits; with moving absorbers the period T.
    """
    return list(step_layout(design).names)


def state_names(design: Design) -> list[str]:
    """Names of the controller state entries (``xi``), in order
    (:func:`~vdva_design.model.layout.state_layout`)."""
    return list(state_layout(design).names)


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
    return step_layout(design).values(design)


def initial_state(design: Design) -> np.ndarray:
    """Zero controller state (absorbers at rest, command filter at level attitude)."""
    return state_layout(design).zeros()


def guard_status(ok_y, ok_r, ok_xi, ok_p):
    """The guards' bits of the status word (:mod:`~vdva_design.model.status_word`, part
    ``"guard"``) from the 0/1 tests of the measurement, the setpoint, the state and the
    parameters (CasADi)."""
    return (ca.logic_not(ok_y) * (1 << MEASUREMENT_STATUS_BIT)
            + ca.logic_not(ok_r) * (1 << SETPOINT_STATUS_BIT)
            + ca.logic_not(ok_xi) * (1 << STATE_STATUS_BIT)
            + ca.logic_not(ok_p) * (1 << PARAMETER_STATUS_BIT))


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
    layout = step_layout(design)
    Y, R = ca.SX.sym("y", 12), ca.SX.sym("r", 12)
    XI, P = ca.SX.sym("xi", len(state_layout(design))), ca.SX.sym("p", len(layout))
    W, extra, extra_names = _rotor_input(design)
    law = controller_law(design, Y, R, XI, layout.entries(P), W)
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
    layout = step_layout(design)
    Y = ca.SX.sym("y", 12)
    R = ca.SX.sym("r", 12)
    XI = ca.SX.sym("xi", len(state_layout(design)))
    P = ca.SX.sym("p", len(layout))

    ok_y, ok_r, ok_xi = _all_finite(Y), _all_finite(R), _all_finite(XI)
    # Parameters: finite, and the ones the step divides by strictly positive.
    divisors = [P[layout.index(n)] for n in layout.positive_names()]
    ok_p = ca.logic_and(_all_finite(P), ca.mmin(ca.vertcat(*divisors)) > 0)
    # Sanitise before any arithmetic, so no NaN or division by zero is ever evaluated.
    zeros12 = ca.SX.zeros(12)
    y_s = ca.if_else(ok_y, Y, zeros12)
    r_s = ca.if_else(ok_r, R, zeros12)
    xi_s = ca.if_else(ok_xi, XI, ca.SX.zeros(XI.shape[0])) if XI.shape[0] else XI
    p_safe = ca.vertcat(*[ca.if_else(ok_p, P[i], v) for i, v in
                          enumerate(layout.values(design))])
    par = layout.entries(p_safe)

    W, extra, extra_names = _rotor_input(design)
    law = controller_law(design, y_s, r_s, xi_s, par, W)

    good = ca.logic_and(ca.logic_and(ok_y, ok_r), ok_p)
    safe_out = ca.vertcat(par["m"] * par["g"], 0.0, 0.0, 0.0)
    out = ca.if_else(good, law.out, safe_out)
    xi_next_v = ca.if_else(good, ca.vertcat(*law.xi_next), xi_s) if law.xi_next else ca.SX(0, 1)
    status = guard_status(ok_y, ok_r, ok_xi, ok_p) + good * law.flags
    inputs, in_names = [Y, R, XI, P, *extra], ["y", "r", "xi", "p", *extra_names]
    step = ca.Function(name, inputs, [out, xi_next_v, status], in_names,
                       ["out", "xi_next", "status"])
    signals = ca.Function(f"{name}_signals", inputs,
                          [out, xi_next_v, status, law.v, law.star, law.attitude_ref],
                          in_names,
                          ["out", "xi_next", "status", *(n for n, _ in SIGNAL_NAMES)])
    return DiscreteController(design=design, step=step, signals=signals,
                              parameters=step_parameters(design), initial_state=initial_state(design))
