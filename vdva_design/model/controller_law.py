"""The controller law of one discrete step, on inputs already known to be finite and valid.

The steps 1–6 of :mod:`vdva_design.model.discrete_controller` (Eqs. 13–16, the command
filter, the tilt limit before 1/(cos φ cos θ), saturation, the absorbers' exact ZOH map),
from the SymPy model through :func:`vdva_design.model.casadi_bridge.to_casadi`, without the
guards against non-finite inputs. The guarded step of the simulator and the reference of
the C wraps it in those guards (:func:`~vdva_design.model.discrete_controller.discrete_controller`);
the generated C evaluates this law and does the guards in plain C, where a test is a branch
and not a select of every input (:mod:`vdva_design.codegen.c_step`). One law, two wrappers.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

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

__all__ = ["FLAG_BITS", "Law", "controller_law"]

#: The status bits the law itself sets (on a good step): attitude reference limited (3),
#: measured tilt guarded (4), thrust (5) and torque (6) saturated, thrust floor (8).
FLAG_BITS = (3, 4, 5, 6, 8)


@dataclass(frozen=True)
class Law:
    """The law's values as CasADi SX expressions.

    Attributes
    ----------
    out : ca.SX (4,)
        (u, τ_φ, τ_θ, τ_ψ) after saturation: N, N·m.
    xi_next : list of ca.SX
        The controller state after the step (absorbers, then the command filter).
    flags : ca.SX
        Σ 2^bit over the :data:`FLAG_BITS` that hold.
    v : ca.SX (6,)
        Virtual controls v_x … v_ψ of Eq. 14 (N, N·m).
    star : ca.SX (2,)
        (θ*, φ*) of Eqs. 15–16 after the tilt limit, rad.
    attitude_ref : ca.SX (2,)
        (φ_ref, θ_ref) the attitude loops track, rad.
    """

    out: ca.SX
    xi_next: list
    flags: ca.SX
    v: ca.SX
    star: ca.SX
    attitude_ref: ca.SX


def controller_law(design: Design, y, r, xi, par: dict) -> Law:
    """The law of ``design`` on measurement ``y`` (12), setpoint ``r`` (12), controller state
    ``xi`` and parameters ``par`` (name → SX, the names of
    :func:`~vdva_design.model.discrete_controller.parameter_names`); see :class:`Law`."""
    counts = design.absorber_counts()
    use_filter = design.controller.attitude_reference == "filter"
    # --- the SymPy law, evaluated on CasADi values through the bridge ---------------
    vs = vehicle_symbols()
    ysym = state_symbols()
    refs = reference_symbols()
    rsym = [s for a in ("x", "y", "z", "psi") for s in refs[a]]
    mapping = {s: y[i] for i, s in enumerate(ysym)}
    mapping.update({s: r[i] for i, s in enumerate(rsym)})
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
        eta[a] = [(xi[offset + 2 * k], xi[offset + 2 * k + 1]) for k in range(n)]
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

    q, dq = y[:6], y[6:]
    for i, a in enumerate(POSITION_AXES):
        v[a] = axis_v(a, q[i] - r[3 * i], dq[i] - r[3 * i + 1])

    # Eqs. 15–16 from the model, then the tilt limit on the commanded attitude.
    vx_s, vy, vz_s, phi_s = sp.symbols("vx_s vy vz_s phi_s", real=True)
    theta_star_e, phi_star_e = attitude_references(vx_s, vy, vz_s, refs["x"][2], refs["y"][2],
                                                   refs["z"][2], phi_s, vs)
    tilt = par["tilt_limit"]
    phi_meas = ca.fmin(ca.fmax(q[3], -tilt), tilt)
    theta_meas = ca.fmin(ca.fmax(q[4], -tilt), tilt)
    # Eq. 15–16 denominator m z̈* + v_z + m g is kept ≥ 0.1 m g (no upside-down thrust command).
    den = par["m"] * r[8] + v["z"] + par["m"] * par["g"]
    den_floor = 0.1 * par["m"] * par["g"]
    den_guarded = den < den_floor
    # Eqs. 15–16 in terms of their denominator D = m z̈* + v_z + m g (SymPy cancels the
    # terms exactly), so the guarded D enters as it is, not as v_z = D − m z̈* − m g.
    den_s = sp.Symbol("den_s", real=True)
    vz_of_den = den_s - vs.m * refs["z"][2] - vs.m * vs.g
    extra = {vx_s: v["x"], vy: v["y"], den_s: ca.fmax(den, den_floor), phi_s: phi_meas}
    theta_star = cas(theta_star_e.subs(vz_s, vz_of_den), extra)
    phi_star = cas(phi_star_e.subs(vz_s, vz_of_den), extra)
    # Each flag is one comparison (the C's cost is in the comparisons): the larger
    # magnitude beyond the limit, or the saturated value differing from the raw one.
    star_limited = ca.fmax(ca.fabs(theta_star), ca.fabs(phi_star)) > tilt
    theta_star = ca.fmin(ca.fmax(theta_star, -tilt), tilt)
    phi_star = ca.fmin(ca.fmax(phi_star, -tilt), tilt)

    xi_next = []
    att = {}
    signal_star = ca.vertcat(theta_star, phi_star)
    if use_filter:
        base = offset
        f_next = []
        for j, (a, star) in enumerate((("phi", phi_star), ("theta", theta_star))):
            c, dc = xi[base + 2 * j], xi[base + 2 * j + 1]
            ddc = command_filter(star, c, dc, par["filter_w2"], par["filter_2zw"])
            att[a] = (c, dc, ddc)
            f_next += [par["filter_a11"] * c + par["filter_a12"] * dc + par["filter_b1"] * star,
                       par["filter_a21"] * c + par["filter_a22"] * dc + par["filter_b2"] * star]
    else:
        att["phi"] = (phi_star, 0.0, 0.0)
        att["theta"] = (theta_star, 0.0, 0.0)
    att["psi"] = (r[9], r[10], r[11])
    dd_ref = {"z": r[8]}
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
    tilt_guarded = ca.fmax(ca.fabs(q[3]), ca.fabs(q[4])) > tilt

    u_raw, taus = outs[0], outs[1:]
    u_sat = ca.fmin(ca.fmax(u_raw, 0.0), par["max_thrust"])
    thrust_sat = u_sat != u_raw                 # u_raw < 0 or u_raw > max_thrust
    lims = [par["max_torque_phi"], par["max_torque_theta"], par["max_torque_psi"]]
    tau_sat = [ca.fmin(ca.fmax(t, -lim), lim) for t, lim in zip(taus, lims, strict=True)]
    # |τ_i| > lim_i for some i: τ_i − sat(τ_i) is exactly zero iff τ_i is within its limit
    torque_sat = ca.fmax(ca.fmax(ca.fabs(taus[0] - tau_sat[0]), ca.fabs(taus[1] - tau_sat[1])),
                         ca.fabs(taus[2] - tau_sat[2])) > 0.0

    # Absorbers: the model's exact ZOH map with the error e held over the step.
    for a in AXES:
        for k, (h, dh) in enumerate(eta[a]):
            xi_next += absorber_zoh_map(h, dh, errors[a], par[f"omega_{a}_{k}"],
                                        par[f"cos_{a}_{k}"], par[f"sin_{a}_{k}"])
    if use_filter:
        xi_next += f_next

    flags = (star_limited * 8 + tilt_guarded * 16 + thrust_sat * 32 + torque_sat * 64
             + den_guarded * 256)
    return Law(out=ca.vertcat(u_sat, *tau_sat), xi_next=xi_next, flags=flags,
               v=ca.vertcat(*[v[a] for a in AXES]), star=signal_star,
               attitude_ref=ca.vertcat(att["phi"][0], att["theta"][0]))
