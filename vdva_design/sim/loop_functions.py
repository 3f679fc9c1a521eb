"""The CasADi functions of the closed loop: plant, exogenous signals, one step of each mode.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import sympy as sp

from vdva_design.design import AXES, Design
from vdva_design.model.casadi_bridge import to_casadi
from vdva_design.model.continuous_law import continuous_law
from vdva_design.model.equations import (
    build_controller,
    disturbance_symbols,
    input_symbols,
    plant_accelerations,
)
from vdva_design.model.numbers import design_substitutions
from vdva_design.model.status_word import LIMIT_BITS
from vdva_design.scenarios.references import TIME
from vdva_design.scenarios.scenario import Scenario, reference_expressions
from vdva_design.sim.disturbance_signals import (
    _Disturbances,
    _disturbances,
    disturbance_parameter_count,
)
from vdva_design.sim.loop_controller import controller_inputs, controller_sizes, controller_step

__all__ = [
    "AUX_NAMES",
    "MODES",
    "OUTPUT_NAMES",
    "continuous_rhs",
    "exogenous_function",
    "loop_deltas",
    "noise_input",
    "numpy_rhs",
    "plant_function",
    "plant_period_function",
    "reference_function",
    "reference_offsets",
    "step_function",
]

MODES = ("continuous", "sampled")
#: Control inputs recorded every step (N, N·m).
OUTPUT_NAMES = ("u", "tau_phi", "tau_theta", "tau_psi")
#: Auxiliary signals recorded every step: the references r (12), the
#: disturbances (6), the virtual controls v (6), θ*, φ* of Eqs. 15–16 and the
#: references the attitude loops track (the command-filter states, or θ*, φ*).
AUX_NAMES = (
    "x_ref", "dx_ref", "ddx_ref", "y_ref", "dy_ref", "ddy_ref", "z_ref", "dz_ref", "ddz_ref",
    "psi_ref", "dpsi_ref", "ddpsi_ref",
    "f_x", "f_y", "f_z", "tau_phi_d", "tau_theta_d", "tau_psi_d",
    "v_x", "v_y", "v_z", "v_phi", "v_theta", "v_psi",
    "theta_star", "phi_star", "phi_ref", "theta_ref",
)


# --------------------------------------------------------------------------- CasADi pieces

def _references(scenario: Scenario, t):
    """References r(t) (12) as CasADi expressions of ``t``."""
    memo: dict = {}
    return ca.vertcat(*[to_casadi(e, {TIME: t}, _memo=memo)
                        for e in reference_expressions(scenario)])


def plant_function(design: Design) -> ca.Function:
    """Eq. 3 as a CasADi function (x[12], inputs[4], d[6]) → ẋ[12].

    Examples
    --------
    >>> from vdva_design.design import paper_design
    >>> f = plant_function(paper_design())
    >>> xdot = f([0.0] * 12, [0.98 * 9.81, 0, 0, 0], [0.0] * 6)     # hover thrust
    >>> float(abs(xdot).full().max())
    0.0
    """
    model = build_controller(design.absorber_counts(),
                             attitude_reference=design.controller.attitude_reference)
    consts = design_substitutions(model, design)
    q = sp.symbols("q_0:12", real=True)
    inputs, dist = input_symbols(), disturbance_symbols()
    acc = plant_accelerations(q[:6], q[6:], inputs, dist, model.vehicle)
    X, U, D = ca.SX.sym("x", 12), ca.SX.sym("u", 4), ca.SX.sym("d", 6)
    mapping = dict(consts)
    mapping.update({s: X[i] for i, s in enumerate(q)})
    mapping.update({s: U[i] for i, s in enumerate(inputs)})
    mapping.update({s: D[i] for i, s in enumerate(dist)})
    memo: dict = {}
    xdot = ca.vertcat(X[6:12], *[to_casadi(a, mapping, _memo=memo) for a in acc])
    return ca.Function("vdva_plant", [X, U, D], [xdot], ["x", "u", "d"], ["xdot"])


def _controller_parts(model, design: Design, y, r, xi, *, with_flags: bool = False):
    """(u, τ) applied, ξ̇ and the auxiliaries of the continuous law at CasADi values.

    The law is :func:`~vdva_design.model.continuous_law.continuous_law`: Eqs. 13–16 in the
    discrete step's frame, so the inputs are saturated, and the attitude references and the
    measured tilt limited, as the sampled loop's are. ``model``: the SymPy controller of
    ``design`` (its state layout, ``model.xi``, is the law's). ``with_flags``: also return
    the law's status flags (bits 3–6 and 8 of
    :data:`~vdva_design.model.status_word.LIMIT_BITS`).
    """
    law = continuous_law(design, y, r, xi)
    frame = law.frame
    aux = ca.vertcat(*[frame.v[a] for a in AXES], frame.star, frame.attitude_ref)  # v, θ*, φ*, φ_ref, θ_ref
    if with_flags:
        return frame.out, law.xi_dot, aux, frame.flags
    return frame.out, law.xi_dot, aux


def _loop_parts(design: Design):
    """(the SymPy controller, ``design``, Eq. 3): what :func:`_controller_parts` and the plant take."""
    model = build_controller(design.absorber_counts(),
                             attitude_reference=design.controller.attitude_reference,
                             attitude_model=design.controller.attitude_model)
    return model, design, plant_function(design)


def _xdot(parts, x, r, d, n, *, with_flags: bool = False):
    """ẋ of the continuous closed loop at state ``x``, references ``r``, disturbances ``d``
    (and the law's limit flags there, ``with_flags``)."""
    model, design, plant = parts
    u, xi_dot, _, flags = _controller_parts(model, design, x[:12] + ca.vertcat(n, ca.SX.zeros(6)),
                                            r, x[12:], with_flags=True)
    xdot = ca.vertcat(plant(x[:12], u, d), xi_dot)
    return (xdot, flags) if with_flags else xdot


def _any_flags(flags: list):
    """The bitwise OR of status words ``flags`` (SX, sums of the bits of
    :data:`~vdva_design.model.status_word.LIMIT_BITS`)."""
    bits = sorted(set(LIMIT_BITS.values()), reverse=True)
    held = {b: [] for b in bits}
    for f in flags:      # the bits of a sum of distinct powers of two, highest first
        for b in bits:
            on = f >= (1 << b)
            held[b].append(on)
            f = f - on * (1 << b)
    out = ca.SX(0.0)
    for b in bits:
        out = out + (1 << b) * ca.mmax(ca.vertcat(*held[b]))
    return out


def continuous_rhs(design: Design, scenario: Scenario) -> ca.Function:
    """The continuous closed loop ẋ = f(x, t, n) (plant Eq. 3 + controller Eqs. 13–16 with the
    discrete step's limits: :mod:`vdva_design.model.continuous_law`).

    ``x``: plant state (12) then controller state; ``t``: time, s; ``n``: noise on
    the measured pose (6). What :func:`step_function` integrates in continuous mode.
    """
    parts = _loop_parts(design)
    xs, ts, ns = ca.SX.sym("x", 12 + len(parts[0].xi)), ca.SX.sym("t"), ca.SX.sym("n", 6)
    xdot = _xdot(parts, xs, _references(scenario, ts), _disturbances(scenario, ts), ns)
    return ca.Function("vdva_rhs", [xs, ts, ns], [xdot], ["x", "t", "n"], ["xdot"])


def numpy_rhs(design: Design, scenario: Scenario):
    """The continuous closed loop as a fast NumPy callable ``f(t, x) -> ẋ`` (no noise).

    For SciPy's ``solve_ivp`` and other integrators: the CasADi function of
    :func:`continuous_rhs` evaluated through a preallocated buffer.

    Examples
    --------
    >>> from vdva_design.design import paper_design
    >>> from vdva_design.scenarios.parse import get_scenario
    >>> f = numpy_rhs(paper_design(), get_scenario("paper-1"))
    >>> x = np.zeros(28); x[5] = 0.5
    >>> float(f(0.0, x)[8])          # hover thrust: no vertical acceleration
    0.0
    """
    fun = continuous_rhs(design, scenario)
    buf, trigger = fun.buffer()
    xb, tb, nb = np.zeros(fun.size1_in(0)), np.zeros(1), np.zeros(6)
    out = np.zeros(fun.size1_out(0))
    for k, arr in enumerate((xb, tb, nb)):
        buf.set_arg(k, memoryview(arr))
    buf.set_res(0, memoryview(out))
    owners = (fun, buf, xb, tb, nb, out)    # the buffer holds raw pointers into these

    def rhs(t, x):
        assert owners
        xb[:] = x
        tb[0] = t
        trigger()
        return out.copy()

    return rhs


def _period(design: Design, scenario: Scenario, mode: str) -> tuple[float, int]:
    """(output period in s, RK4 sub-steps per period) of ``mode``."""
    if mode == "continuous":
        return scenario.step, 1
    period = 1.0 / design.controller.rate
    return period, max(1, math.ceil(period / scenario.step - 1e-9))


def _substep_times(h: float, nsub: int) -> list[tuple[float, float, float]]:
    """(start, middle, end) of each RK4 sub-step of one period, s from the period's start."""
    hs = h / nsub
    return [(j * hs, j * hs + 0.5 * hs, j * hs + hs) for j in range(nsub)]


def loop_deltas(design: Design, scenario: Scenario, mode: str) -> tuple[float, ...]:
    """The nonzero offsets δ (s) from a step's start at which its RK4 evaluates the disturbances.

    Continuous mode: h/2 and h; sampled mode: every sub-step's middle and end (and start).
    The loop's parameter vector carries cos(Ω δ), sin(Ω δ) for each (:func:`disturbance_parameters`).
    """
    h, nsub = _period(design, scenario, mode)
    if mode == "continuous":
        return (0.5 * h, h)
    out: list[float] = []
    for times in _substep_times(h, nsub):
        out += [d for d in times if d != 0.0 and d not in out]
    return tuple(out)


def _plant_period(plant, x, u, dist: _Disturbances, h: float, nsub: int):
    """Eq. 3 over one controller period of ``h`` s by ``nsub`` RK4 sub-steps, ``u`` held (ZOH)."""
    hs = h / nsub
    for t0, t_mid, t_end in _substep_times(h, nsub):
        k1 = plant(x, u, dist.at(t0))
        k2 = plant(x + 0.5 * hs * k1, u, dist.at(t_mid))
        k3 = plant(x + 0.5 * hs * k2, u, dist.at(t_mid))
        k4 = plant(x + hs * k3, u, dist.at(t_end))
        x = x + (hs / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def plant_period_function(design: Design, scenario: Scenario) -> ca.Function:
    """The plant of the sampled loop over one period: (x[12], t, u[4], p) → x_next[12].

    Eq. 3 integrated over one controller period 1/rate from ``t`` (s) with the inputs
    ``u`` (N, N·m) held, by the RK4 sub-steps and the disturbances of sampled mode
    (:func:`step_function`); ``p``: the disturbances' parameters
    (:func:`~vdva_design.sim.disturbance_signals.disturbance_parameters` at
    ``loop_deltas(design, scenario, "sampled")``).
    What the C-in-the-loop mode (:mod:`vdva_design.sim.c_in_the_loop`) steps around the
    compiled controller.
    """
    deltas = loop_deltas(design, scenario, "sampled")
    X, T, U = ca.SX.sym("x", 12), ca.SX.sym("t"), ca.SX.sym("u", 4)
    P = ca.SX.sym("p", disturbance_parameter_count(scenario, deltas))
    h, nsub = _period(design, scenario, "sampled")
    x_next = _plant_period(plant_function(design), X, U, _Disturbances(scenario, T, P, deltas),
                           h, nsub)
    return ca.Function("vdva_plant_period", [X, T, U, P], [x_next], ["x", "t", "u", "p"],
                       ["x_next"], {"cse": True})


def reference_offsets(design: Design, scenario: Scenario, mode: str) -> tuple[float, ...]:
    """Offsets δ (s) from a step's start at which the step of ``mode`` reads the references.

    Continuous mode: 0, h/2 and h (the RK4 stages); sampled mode: 0 (the controller samples
    them once per period, the plant does not see them).
    """
    h, _ = _period(design, scenario, mode)
    return (0.0, 0.5 * h, h) if mode == "continuous" else (0.0,)


def reference_function(design: Design, scenario: Scenario, mode: str) -> ca.Function:
    """t → r(t + δ) for every δ of :func:`reference_offsets`, stacked (12 each).

    The references the step of ``mode`` takes as its input ``r``: the same CasADi
    expressions of the scenario's segments the step once built in, so evaluating this once
    over a run's time grid (:meth:`~casadi.Function.map`) gives the step the same numbers,
    bit for bit, without the if_else chains of the segments in every step.
    """
    T = ca.SX.sym("t")
    refs = [_references(scenario, T if delta == 0.0 else T + delta)
            for delta in reference_offsets(design, scenario, mode)]
    return ca.Function("vdva_references", [T], [ca.vertcat(*refs)], ["t"], ["r"], {"cse": True})


def exogenous_function(scenario: Scenario) -> ca.Function:
    """(t, p) → (r[12], d[6]): the references and disturbances the sampled loop sees at ``t`` (s).

    ``p``: :func:`~vdva_design.sim.disturbance_signals.disturbance_parameters` of the scenario
    without offsets.
    """
    T = ca.SX.sym("t")
    P = ca.SX.sym("p", disturbance_parameter_count(scenario))
    return ca.Function("vdva_exogenous", [T, P], [_references(scenario, T),
                                                   _Disturbances(scenario, T, P).at(0.0)],
                       ["t", "p"], ["r", "d"], {"cse": True})


def noise_input(scenario: Scenario, n: ca.SX) -> ca.SX:
    """The noise the step adds to the measured pose: the input ``n``, or zeros without noise.

    Without noise the measured angle *is* the state's, so CasADi's CSE shares cos φ, sin θ, …
    between the plant (Eq. 3) and the controller (Eqs. 13–14), and φ + 0 is φ: the same
    numbers bit for bit, a third fewer libm calls per step. The input ``n`` stays (unused).
    """
    return n if scenario.noise is not None else ca.SX.zeros(n.shape[0])


def step_function(design: Design, scenario: Scenario, mode: str = "continuous", *,
                  controller=None) -> ca.Function:
    """One closed-loop step (x, t, n, p, r) → (x_next, out, aux, status) as a CasADi SX function.

    Parameters
    ----------
    design : Design
    scenario : Scenario
        Its step and disturbance axes are built in; the disturbances' numbers are the
        runtime input ``p``, its references the input ``r``.
    mode : {"continuous", "sampled"}

    Returns
    -------
    casadi.Function
        ``x``: plant state (x, y, z, φ, θ, ψ and rates; m, rad, m/s, rad/s) then
        the controller state; ``t``: time at the start of the step, s; ``n``: noise
        added to the measured pose (6); ``p``: the disturbances' parameters,
        ``disturbance_parameters(scenario, loop_deltas(design, scenario, mode))``; ``r``:
        the references at the step's stage times, ``reference_function(design, scenario,
        mode)(t)``. ``out``: (u, τ_φ, τ_θ, τ_ψ) applied over the step (saturated; in
        continuous mode the law at ``t``, each RK4 stage applying its own saturated
        inputs); ``aux``: :data:`AUX_NAMES` at ``t``; ``status``: the controller's status
        word (in continuous mode the limits that acted at any RK4 stage of the step, bits 3–6
        and 8 of :data:`~vdva_design.model.status_word.LIMIT_BITS`).

    ``controller``: another controller step in sampled mode, see
    :func:`vdva_design.sim.loop_controller.controller_step`.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if controller is not None and mode != "sampled":
        raise ValueError("another controller step runs in sampled mode only")
    parts = _loop_parts(design)
    model, _, plant = parts
    deltas = loop_deltas(design, scenario, mode)
    nxi, nc = controller_sizes(model, controller, design, mode)
    X, T, N = ca.SX.sym("x", 12 + nxi), ca.SX.sym("t"), ca.SX.sym("n", 6)
    nd = disturbance_parameter_count(scenario, deltas)
    P = ca.SX.sym("p", nd + nc)
    h, nsub = _period(design, scenario, mode)
    dist = _Disturbances(scenario, T, P[:nd], deltas)
    R = ca.SX.sym("r", 12 * len(reference_offsets(design, scenario, mode)))
    r0, d0 = R[:12], dist.at(0.0)
    N_used = noise_input(scenario, N)
    y = X[:12] + ca.vertcat(N_used, ca.SX.zeros(6))

    if mode == "continuous":    # classical RK4, references and disturbances at t, t + h/2, t + h
        r_half, r_end = R[12:24], R[24:36]
        d_half, d_end = dist.at(0.5 * h), dist.at(h)
        k1, f1 = _xdot(parts, X, r0, d0, N_used, with_flags=True)
        k2, f2 = _xdot(parts, X + 0.5 * h * k1, r_half, d_half, N_used, with_flags=True)
        k3, f3 = _xdot(parts, X + 0.5 * h * k2, r_half, d_half, N_used, with_flags=True)
        k4, f4 = _xdot(parts, X + h * k3, r_end, d_end, N_used, with_flags=True)
        x_next = X + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        # recorded: the law at the step's start (k1's inputs); the status word, the limits
        # that acted at any of the step's four RK4 stages
        outs, _, aux_c = _controller_parts(model, design, y, r0, X[12:])
        status = _any_flags([f1, f2, f3, f4])
        aux = ca.vertcat(r0, d0, aux_c)
    else:   # the discrete controller's own outputs and signals, then the held-input plant
        ctrl, pc = controller_step(design, controller, P[nd:])
        outs, xi_next, status, v, star, att = ctrl.signals(y, r0, X[12:], pc,
                                                           *controller_inputs(design, controller, dist))
        aux = ca.vertcat(r0, d0, v, star, att)
        x_next = ca.vertcat(_plant_period(plant, X[:12], outs, dist, h, nsub), xi_next)
    return ca.Function("vdva_loop_step", [X, T, N, P, R], [x_next, outs, aux, status],
                       ["x", "t", "n", "p", "r"], ["x_next", "out", "aux", "status"], {"cse": True})
