"""The feedback-linearising frame of one discrete step, around six per-axis laws.

Everything of a step that is not the axis law: the errors e = i − i_ref and ė of the six
axes, Eqs. 15–16 with their denominator kept ≥ 0.1 m g and the tilt limit on θ*, φ*, the
command filter of φ*, θ* (when the design uses it), Eq. 13 with the measured tilt limited
before 1/(cos φ cos θ), the thrust and torque saturation, and the status flags. vdva's law
(:mod:`vdva_design.model.controller_law`: Eq. 14's PD + absorbers) and a baseline's
(:mod:`vdva_design.model.baseline_law`: a discrete state-space law per axis) are this frame
with their own ``axis_v``; neither retypes it.

Each flag is one comparison (in the C the cost is in the comparisons): the larger magnitude
beyond its limit, or a saturated value differing from the raw one (for finite values
``sat(x) != x`` exactly when x is beyond a limit).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import sympy as sp

from vdva_design.design import ANGLE_AXES, POSITION_AXES, Design
from vdva_design.model.equations import (
    attitude_references,
    command_filter,
    control_inputs,
    reference_symbols,
    state_symbols,
    vehicle_symbols,
)
from vdva_design.model.status_word import LIMIT_BITS

__all__ = ["Frame", "linearising_frame", "model_mapping"]


@dataclass(frozen=True)
class Frame:
    """The frame's values as CasADi SX expressions.

    Attributes
    ----------
    out : ca.SX (4,)
        (u, τ_φ, τ_θ, τ_ψ) after saturation: N, N·m.
    flags : ca.SX
        Σ 2^bit of the status bits that hold: attitude reference limited (3), measured tilt
        guarded (4), thrust (5) and torque (6) saturated, thrust floor (8).
    v : dict
        Axis → its virtual control (N or N·m), as ``axis_v`` returned it.
    errors : dict
        Axis → its error e = i − i_ref (m or rad).
    star : ca.SX (2,)
        (θ*, φ*) of Eqs. 15–16 after the tilt limit, rad.
    attitude_ref : ca.SX (2,)
        (φ_ref, θ_ref) the attitude loops track, rad.
    filter_next : list of ca.SX
        The command filter's next state (empty without the filter).
    limited : dict
        Axis → whether its command is limited on this step: x, y the tilt limit on θ*, φ*;
        z the thrust limit or the floor; φ, θ, ψ the torque limit of that axis.
    """

    out: ca.SX
    flags: ca.SX
    v: dict
    errors: dict
    star: ca.SX
    attitude_ref: ca.SX
    filter_next: list
    limited: dict


def model_mapping(y, r, par: dict) -> dict:
    """The model's symbols → values: the measurement (Eq. 3 order) → ``y``, the setpoint
    (x, y, z, ψ with their two derivatives) → ``r``, the vehicle's m, g, J, J_r, Ω_n → ``par``;
    what every law's ``cas`` maps before its own symbols."""
    vs, refs = vehicle_symbols(), reference_symbols()
    mapping = {s: y[i] for i, s in enumerate(state_symbols())}
    mapping.update({s: r[i] for i, s in enumerate(s for a in ("x", "y", "z", "psi") for s in refs[a])})
    mapping.update({vs.m: par["m"], vs.g: par["g"], vs.Jx: par["Jx"], vs.Jy: par["Jy"],
                    vs.Jz: par["Jz"], vs.Jr: par["Jr"], vs.Omega_n: par["Omega_n"]})
    return mapping


def linearising_frame(design: Design, y, r, xi_filter, par: dict,
                      cas: Callable, axis_v: Callable) -> Frame:
    """The frame of ``design`` on measurement ``y`` (12), setpoint ``r`` (12), the command
    filter's state ``xi_filter`` (4 entries when the design uses it) and parameters ``par``.

    ``cas(expr, extra)`` turns a SymPy expression of the model's symbols into SX (the
    measurement, the setpoint and the vehicle parameters mapped by the caller, ``extra``
    mapping more); ``axis_v(a, e, de)`` is the axis law: v of axis ``a`` at error ``e`` and
    rate ``de``, called for x, y, z and then φ, θ, ψ.
    """
    use_filter = design.controller.attitude_reference == "filter"
    vs, ysym, refs = vehicle_symbols(), state_symbols(), reference_symbols()
    q, dq = y[:6], y[6:]
    v, errors = {}, {}
    for i, a in enumerate(POSITION_AXES):
        errors[a] = q[i] - r[3 * i]
        v[a] = axis_v(a, errors[a], dq[i] - r[3 * i + 1])

    # Eqs. 15–16 from the model, in terms of their denominator D = m z̈* + v_z + m g (SymPy
    # cancels v_z = D − m z̈* − m g exactly), D kept ≥ 0.1 m g: no upside-down thrust command.
    vx_s, vy_s, vz_s, phi_s, den_s = sp.symbols("vx_s vy vz_s phi_s den_s", real=True)
    vz_of_den = den_s - vs.m * refs["z"][2] - vs.m * vs.g
    theta_e, phi_e = (e.subs(vz_s, vz_of_den) for e in attitude_references(
        vx_s, vy_s, vz_s, refs["x"][2], refs["y"][2], refs["z"][2], phi_s, vs))
    tilt, mg = par["tilt_limit"], par["m"] * par["g"]
    phi_meas = ca.fmin(ca.fmax(q[3], -tilt), tilt)
    theta_meas = ca.fmin(ca.fmax(q[4], -tilt), tilt)
    den = par["m"] * r[8] + v["z"] + mg
    den_floor = 0.1 * par["m"] * par["g"]
    den_guarded = den < den_floor
    extra = {vx_s: v["x"], vy_s: v["y"], den_s: ca.fmax(den, den_floor), phi_s: phi_meas}
    theta_raw, phi_raw = cas(theta_e, extra), cas(phi_e, extra)
    star_limited = ca.fmax(ca.fabs(theta_raw), ca.fabs(phi_raw)) > tilt
    theta_star = ca.fmin(ca.fmax(theta_raw, -tilt), tilt)
    phi_star = ca.fmin(ca.fmax(phi_raw, -tilt), tilt)

    att, f_next = {}, []
    if use_filter:
        for j, (a, star) in enumerate((("phi", phi_star), ("theta", theta_star))):
            c, dc = xi_filter[2 * j], xi_filter[2 * j + 1]
            att[a] = (c, dc, command_filter(star, c, dc, par["filter_w2"], par["filter_2zw"]))
            f_next += [par["filter_a11"] * c + par["filter_a12"] * dc + par["filter_b1"] * star,
                       par["filter_a21"] * c + par["filter_a22"] * dc + par["filter_b2"] * star]
    else:
        att = {"phi": (phi_star, 0.0, 0.0), "theta": (theta_star, 0.0, 0.0)}
    att["psi"] = (r[9], r[10], r[11])
    for i, a in enumerate(ANGLE_AXES, start=3):
        ref, dref, _ = att[a]
        errors[a] = q[i] - ref
        v[a] = axis_v(a, errors[a], dq[i] - dref)

    # Eq. 13 from the model, with the measured tilt limited before cos φ cos θ.
    axes4 = ("z", "phi", "theta", "psi")
    v_syms = {a: sp.Symbol(f"v_{a}_s", real=True) for a in axes4}
    dd_syms = {a: sp.Symbol(f"dd_{a}_s", real=True) for a in axes4}
    outs_e = control_inputs(ysym[:6], ysym[6:], v_syms, dd_syms, vs,
                            attitude_model=design.controller.attitude_model)
    extra = {s: v[a] for a, s in v_syms.items()}
    extra.update({dd_syms["z"]: r[8], **{dd_syms[a]: att[a][2] for a in ANGLE_AXES}})
    extra.update({ysym[3]: phi_meas, ysym[4]: theta_meas})
    u_raw, *taus = (cas(o, extra) for o in outs_e)
    tilt_guarded = ca.fmax(ca.fabs(q[3]), ca.fabs(q[4])) > tilt

    u_sat = ca.fmin(ca.fmax(u_raw, 0.0), par["max_thrust"])
    thrust_sat = u_sat != u_raw                 # u_raw < 0 or u_raw > max_thrust
    lims = [par["max_torque_phi"], par["max_torque_theta"], par["max_torque_psi"]]
    tau_sat = [ca.fmin(ca.fmax(t, -lim), lim) for t, lim in zip(taus, lims, strict=True)]
    # |τ_i| > lim_i for some i: τ_i − sat(τ_i) is exactly zero iff τ_i is within its limit
    excess = [ca.fabs(t - s) for t, s in zip(taus, tau_sat, strict=True)]
    torque_sat = ca.fmax(ca.fmax(excess[0], excess[1]), excess[2]) > 0.0
    limited = {"x": ca.fabs(theta_raw) > tilt, "y": ca.fabs(phi_raw) > tilt,
               "z": ca.logic_or(thrust_sat, den_guarded),
               **{a: x > 0.0 for a, x in zip(ANGLE_AXES, excess, strict=True)}}
    bit = {name: 1 << b for name, b in LIMIT_BITS.items()}        # the status word's limit bits
    flags = (star_limited * bit["attitude_reference_tilt"] + tilt_guarded * bit["measured_tilt"]
             + thrust_sat * bit["thrust"] + torque_sat * bit["torque"]
             + den_guarded * bit["vertical_force_floor"])
    return Frame(out=ca.vertcat(u_sat, *tau_sat), flags=flags, v=v, errors=errors,
                 star=ca.vertcat(theta_star, phi_star),
                 attitude_ref=ca.vertcat(att["phi"][0], att["theta"][0]),
                 filter_next=f_next, limited=limited)
