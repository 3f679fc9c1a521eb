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
xi     controller state (η_k, η̇_k per absorber in AXES order; then φ_c, φ̇_c,
       θ_c, θ̇_c with the command filter)
p      parameters, see :func:`parameter_names` and :func:`step_parameters`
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
import sympy as sp
from scipy.linalg import expm

from vdva_design.design import ANGLE_AXES, AXES, POSITION_AXES, Design
from vdva_design.model.absorber_zoh import absorber_zoh_map
from vdva_design.model.casadi_bridge import to_casadi
from vdva_design.model.equations import (
    attitude_references,
    axis_law,
    axis_symbols,
    command_filter,
    control_inputs,
    reference_symbols,
    state_symbols,
    vehicle_symbols,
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
    "parameter_names",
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
    k_a, Ω, cos ΩT, sin ΩT; the filter's ZOH map (when used); the limits.
    """
    names = ["m", "g", "Jx", "Jy", "Jz", "Jr", "Omega_n"]
    for a, n in zip(AXES, _counts(design), strict=True):
        names += [f"beta0_{a}", f"beta1_{a}"]
        for k in range(n):
            names += [f"ka_{a}_{k}", f"omega_{a}_{k}", f"cos_{a}_{k}", f"sin_{a}_{k}"]
    if design.controller.attitude_reference == "filter":
        names += ["filter_a11", "filter_a12", "filter_a21", "filter_a22", "filter_b1",
                  "filter_b2", "filter_w2", "filter_2zw"]
    names += ["tilt_limit", "max_thrust", "max_torque_phi", "max_torque_theta", "max_torque_psi"]
    return names


def state_names(design: Design) -> list[str]:
    """Names of the controller state entries (``xi``), in order."""
    names = []
    for a, n in zip(AXES, _counts(design), strict=True):
        for k in range(n):
            names += [f"eta_{a}_{k}", f"deta_{a}_{k}"]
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
    c = design.controller
    if c.attitude_reference == "filter":
        Ad, Bd = filter_zoh(c.filter_omega, c.filter_zeta, period)
        p += [Ad[0, 0], Ad[0, 1], Ad[1, 0], Ad[1, 1], Bd[0], Bd[1], c.filter_omega**2,
              2.0 * c.filter_zeta * c.filter_omega]
    p += _limits(design)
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
    counts = _counts(design)
    use_filter = design.controller.attitude_reference == "filter"
    pnames = parameter_names(design)
    snames = state_names(design)
    Y = ca.SX.sym("y", 12)
    R = ca.SX.sym("r", 12)
    XI = ca.SX.sym("xi", len(snames))
    P = ca.SX.sym("p", len(pnames))
    par = {n: P[i] for i, n in enumerate(pnames)}

    ok_y, ok_r, ok_xi = _all_finite(Y), _all_finite(R), _all_finite(XI)
    # Parameters: finite, and the ones the step divides by (m, g via the 0.1 m g floor of
    # Eqs. 15-16, every Ω of the absorber ZOH map) strictly positive.
    divisors = [P[pnames.index(n)] for n in pnames if n in ("m", "g") or n.startswith("omega_")]
    ok_p = ca.logic_and(_all_finite(P), ca.mmin(ca.vertcat(*divisors)) > 0)
    # Sanitise before any arithmetic, so no NaN or division by zero is ever evaluated.
    zeros12 = ca.SX.zeros(12)
    y_s = ca.if_else(ok_y, Y, zeros12)
    r_s = ca.if_else(ok_r, R, zeros12)
    xi_s = ca.if_else(ok_xi, XI, ca.SX.zeros(XI.shape[0])) if XI.shape[0] else XI
    p_safe = ca.vertcat(*[ca.if_else(ok_p, P[i], v) for i, v in
                          enumerate(step_parameters(design))])
    par = {n: p_safe[i] for i, n in enumerate(pnames)}

    # --- the SymPy law, evaluated on CasADi values through the bridge ---------------
    vs = vehicle_symbols()
    ysym = state_symbols()
    refs = reference_symbols()
    rsym = [s for a in ("x", "y", "z", "psi") for s in refs[a]]
    mapping = {s: y_s[i] for i, s in enumerate(ysym)}
    mapping.update({s: r_s[i] for i, s in enumerate(rsym)})
    mapping.update({vs.m: par["m"], vs.g: par["g"], vs.Jx: par["Jx"], vs.Jy: par["Jy"],
                    vs.Jz: par["Jz"], vs.Jr: par["Jr"], vs.Omega_n: par["Omega_n"]})
    memo: dict = {}

    def cas(expr, extra=None):
        if extra:
            mapping.update(extra)
            memo.clear()
        return to_casadi(sp.sympify(expr), mapping, _memo=memo)

    gains = {a: axis_symbols(a, n) for a, n in zip(AXES, counts, strict=True)}
    for a, n in zip(AXES, counts, strict=True):
        g = gains[a]
        mapping[g.beta0] = par[f"beta0_{a}"]
        mapping[g.beta1] = par[f"beta1_{a}"]
        for k in range(n):
            mapping[g.ka[k]] = par[f"ka_{a}_{k}"]
            # m_a only enters as k_a/m_a = Ω² in η̈, which the ZOH map replaces.
            mapping[g.ma[k]] = par[f"ka_{a}_{k}"] / par[f"omega_{a}_{k}"] ** 2

    offset = 0
    eta = {}
    for a, n in zip(AXES, counts, strict=True):
        eta[a] = [(xi_s[offset + 2 * k], xi_s[offset + 2 * k + 1]) for k in range(n)]
        offset += 2 * n

    e_sym, de_sym = sp.symbols("e_sym de_sym", real=True)
    v = {}
    errors = {}

    def axis_v(a, e_val, de_val):
        n = len(eta[a])
        eta_syms = sp.symbols(f"eta_{a}_0:{n}", real=True) if n else ()
        extra = {e_sym: e_val, de_sym: de_val}
        extra.update({s: eta[a][k][0] for k, s in enumerate(eta_syms)})
        v_expr, _ = axis_law(e_sym, de_sym, eta_syms, gains[a])
        errors[a] = e_val
        return cas(v_expr, extra)

    q, dq = y_s[:6], y_s[6:]
    for i, a in enumerate(POSITION_AXES):
        v[a] = axis_v(a, q[i] - r_s[3 * i], dq[i] - r_s[3 * i + 1])

    # Eqs. 15–16 from the model, then the tilt limit on the commanded attitude.
    vx_s, vy_s, vz_s, phi_s = sp.symbols("vx_s vy_s vz_s phi_s", real=True)
    theta_star_e, phi_star_e = attitude_references(vx_s, vy_s, vz_s, refs["x"][2], refs["y"][2],
                                                   refs["z"][2], phi_s, vs)
    tilt = par["tilt_limit"]
    phi_meas = ca.fmin(ca.fmax(q[3], -tilt), tilt)
    theta_meas = ca.fmin(ca.fmax(q[4], -tilt), tilt)
    # Eq. 15–16 denominator m z̈* + v_z + m g is kept ≥ 0.1 m g (no upside-down thrust command).
    den = par["m"] * r_s[8] + v["z"] + par["m"] * par["g"]
    den_floor = 0.1 * par["m"] * par["g"]
    den_guarded = den < den_floor
    vz_guard = ca.fmax(den, den_floor) - par["m"] * r_s[8] - par["m"] * par["g"]
    extra = {vx_s: v["x"], vy_s: v["y"], vz_s: vz_guard, phi_s: phi_meas}
    theta_star = cas(theta_star_e, extra)
    phi_star = cas(phi_star_e, extra)
    star_limited = ca.logic_or(ca.fabs(theta_star) > tilt, ca.fabs(phi_star) > tilt)
    theta_star = ca.fmin(ca.fmax(theta_star, -tilt), tilt)
    phi_star = ca.fmin(ca.fmax(phi_star, -tilt), tilt)

    xi_next = []
    att = {}
    signal_star = ca.vertcat(theta_star, phi_star)
    if use_filter:
        base = offset
        f_next = []
        for j, (a, star) in enumerate((("phi", phi_star), ("theta", theta_star))):
            c, dc = xi_s[base + 2 * j], xi_s[base + 2 * j + 1]
            ddc = command_filter(star, c, dc, par["filter_w2"], par["filter_2zw"])
            att[a] = (c, dc, ddc)
            f_next += [par["filter_a11"] * c + par["filter_a12"] * dc + par["filter_b1"] * star,
                       par["filter_a21"] * c + par["filter_a22"] * dc + par["filter_b2"] * star]
    else:
        att["phi"] = (phi_star, 0.0, 0.0)
        att["theta"] = (theta_star, 0.0, 0.0)
    att["psi"] = (r_s[9], r_s[10], r_s[11])
    dd_ref = {"z": r_s[8]}
    for i, a in enumerate(ANGLE_AXES, start=3):
        ref, dref, ddref = att[a]
        v[a] = axis_v(a, q[i] - ref, dq[i] - dref)
        dd_ref[a] = ddref

    # Eq. 13 from the model, with the measured tilt limited before cos φ cos θ.
    v_syms = {a: sp.Symbol(f"v_{a}_s", real=True) for a in ("z", "phi", "theta", "psi")}
    dd_syms = {a: sp.Symbol(f"dd_{a}_s", real=True) for a in ("z", "phi", "theta", "psi")}
    qs, dqs = ysym[:6], ysym[6:]
    outs_e = control_inputs(qs, dqs, v_syms, dd_syms, vs,
                            attitude_model=design.controller.attitude_model)
    extra = {s: v[a] for a, s in v_syms.items()}
    extra.update({s: dd_ref[a] for a, s in dd_syms.items()})
    extra.update({qs[3]: phi_meas, qs[4]: theta_meas})
    outs = [cas(o, extra) for o in outs_e]
    tilt_guarded = ca.logic_or(ca.fabs(q[3]) > tilt, ca.fabs(q[4]) > tilt)

    u_raw, taus = outs[0], outs[1:]
    u_sat = ca.fmin(ca.fmax(u_raw, 0.0), par["max_thrust"])
    thrust_sat = ca.logic_or(u_raw < 0.0, u_raw > par["max_thrust"])
    lims = [par["max_torque_phi"], par["max_torque_theta"], par["max_torque_psi"]]
    tau_sat = [ca.fmin(ca.fmax(t, -lim), lim) for t, lim in zip(taus, lims, strict=True)]
    torque_sat = ca.logic_or(ca.logic_or(ca.fabs(taus[0]) > lims[0], ca.fabs(taus[1]) > lims[1]),
                             ca.fabs(taus[2]) > lims[2])

    # Absorbers: the model's exact ZOH map with the error e held over the step.
    for a in AXES:
        for k, (h, dh) in enumerate(eta[a]):
            xi_next += absorber_zoh_map(h, dh, errors[a], par[f"omega_{a}_{k}"],
                                        par[f"cos_{a}_{k}"], par[f"sin_{a}_{k}"])
    if use_filter:
        xi_next += f_next

    good = ca.logic_and(ca.logic_and(ok_y, ok_r), ok_p)
    safe_out = ca.vertcat(par["m"] * par["g"], 0.0, 0.0, 0.0)
    out = ca.if_else(good, ca.vertcat(u_sat, *tau_sat), safe_out)
    xi_next_v = ca.if_else(good, ca.vertcat(*xi_next), xi_s) if xi_next else ca.SX(0, 1)
    status = (ca.logic_not(ok_y) * 1 + ca.logic_not(ok_r) * 2 + ca.logic_not(ok_xi) * 4
              + good * (star_limited * 8 + tilt_guarded * 16 + thrust_sat * 32 + torque_sat * 64)
              + ca.logic_not(ok_p) * 128 + good * den_guarded * 256)
    step = ca.Function(name, [Y, R, XI, P], [out, xi_next_v, status],
                       ["y", "r", "xi", "p"], ["out", "xi_next", "status"])
    signal_v = ca.vertcat(*[v[a] for a in AXES])
    signal_ref = ca.vertcat(att["phi"][0], att["theta"][0])
    signals = ca.Function(f"{name}_signals", [Y, R, XI, P],
                          [out, xi_next_v, status, signal_v, signal_star, signal_ref],
                          ["y", "r", "xi", "p"],
                          ["out", "xi_next", "status", *(n for n, _ in SIGNAL_NAMES)])
    return DiscreteController(design=design, step=step, signals=signals,
                              parameters=step_parameters(design), initial_state=initial_state(design))
