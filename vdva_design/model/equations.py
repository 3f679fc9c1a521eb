"""The one SymPy model of the plant (Eq. 3) and the control law (Eqs. 13–16).

Everything else — proofs, tuning, the CasADi closed loop, the generated C —
is derived from the expressions built here; none of them types Eq. 3 or
Eqs. 13–16 a second time.

Conventions
-----------
* Generalised coordinates q = (x, y, z, φ, θ, ψ) (Eq. 2), inertial frame, m and rad.
* Tracking error e_i = i − i* (Eq. 14), so ë_i = ï − ï*.
* Axis law, Eq. 14 generalised to N ≥ 0 absorbers per axis::

      v   = −β0·e − β1·ė + s·Σ_k k_a,k (η_k − e)
      η̈_k = −(k_a,k / m_a,k)(η_k − e)

  with s = +1 (the paper). ``coupling_sign=-1`` builds the deliberately wrong
  controller used to show that the proofs can fail.

Examples
--------
>>> P = vehicle_symbols()
>>> s = state_symbols()
>>> acc = plant_accelerations(s[:6], s[6:], input_symbols(), disturbance_symbols(), P)
>>> acc[0]                                    # Eq. 3, first row
(f_x - u*sin(\\theta))/m
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import sympy as sp

from vdva_design.design import ANGLE_AXES, AXES, POSITION_AXES
from vdva_design.model.attitude_law import rigid_body_torques
from vdva_design.validation import ATTITUDE_MODELS

__all__ = [
    "AxisSymbols",
    "ControllerModel",
    "VehicleSymbols",
    "attitude_references",
    "axis_law",
    "axis_symbols",
    "build_controller",
    "command_filter",
    "control_inputs",
    "disturbance_symbols",
    "input_symbols",
    "plant_accelerations",
    "reference_symbols",
    "state_symbols",
    "vehicle_symbols",
]


# --------------------------------------------------------------------------- symbols

@dataclass(frozen=True)
class VehicleSymbols:
    """Symbols of the vehicle parameters of Eq. 3 (all positive but Ω_n)."""

    m: sp.Symbol
    g: sp.Symbol
    Jx: sp.Symbol
    Jy: sp.Symbol
    Jz: sp.Symbol
    Jr: sp.Symbol
    Omega_n: sp.Symbol

    def axis_inertia(self, axis: str) -> sp.Symbol:
        """m on x, y, z; J_x, J_y, J_z on φ, θ, ψ."""
        if axis in POSITION_AXES:
            return self.m
        return (self.Jx, self.Jy, self.Jz)[ANGLE_AXES.index(axis)]


def vehicle_symbols() -> VehicleSymbols:
    """The vehicle parameter symbols m, g, J_x, J_y, J_z, J_r (positive) and Ω_n (real)."""
    m, g, jx, jy, jz, jr = sp.symbols("m g J_x J_y J_z J_r", positive=True)
    return VehicleSymbols(m=m, g=g, Jx=jx, Jy=jy, Jz=jz, Jr=jr,
                          Omega_n=sp.Symbol("Omega_n", real=True))


_TEX = {"x": "x", "y": "y", "z": "z", "phi": r"\phi", "theta": r"\theta", "psi": r"\psi"}


def state_symbols() -> list[sp.Symbol]:
    """Plant state (x, y, z, φ, θ, ψ, ẋ, ẏ, ż, φ̇, θ̇, ψ̇) as 12 real symbols."""
    q = [sp.Symbol(_TEX[a], real=True) for a in AXES]
    dq = [sp.Symbol(r"\dot{" + _TEX[a] + "}", real=True) for a in AXES]
    return q + dq


def input_symbols() -> list[sp.Symbol]:
    """Control inputs (u, τ_φ, τ_θ, τ_ψ) of Eq. 3: N and N·m."""
    return list(sp.symbols(r"u \tau_\phi \tau_\theta \tau_\psi", real=True))


def disturbance_symbols() -> list[sp.Symbol]:
    """Disturbances (f_x, f_y, f_z, τ_φd, τ_θd, τ_ψd) of Eq. 3: N and N·m."""
    return list(sp.symbols(r"f_x f_y f_z \tau_{\phi_d} \tau_{\theta_d} \tau_{\psi_d}", real=True))


def reference_symbols(axes: Sequence[str] = ("x", "y", "z", "psi")) -> dict[str, list[sp.Symbol]]:
    """Planned references i*, i̇*, ï* for each axis in ``axes`` (default: the offline ones)."""
    refs = {}
    for a in axes:
        t = _TEX[a]
        refs[a] = [sp.Symbol(f"{t}^*", real=True), sp.Symbol(r"\dot{" + t + "}^*", real=True),
                   sp.Symbol(r"\ddot{" + t + "}^*", real=True)]
    return refs


@dataclass(frozen=True)
class AxisSymbols:
    """Gain and absorber symbols of one axis, for ``n`` absorbers (all positive)."""

    axis: str
    beta0: sp.Symbol
    beta1: sp.Symbol
    ka: tuple[sp.Symbol, ...] = ()
    ma: tuple[sp.Symbol, ...] = ()

    @property
    def omega_sq(self) -> tuple[sp.Expr, ...]:
        """Ω_k² = k_a,k / m_a,k (Eq. 6)."""
        return tuple(k / m for k, m in zip(self.ka, self.ma, strict=True))


def axis_symbols(axis: str, n: int) -> AxisSymbols:
    """Positive symbols β0, β1, k_a,1..n, m_a,1..n for ``axis``."""
    t = _TEX[axis]
    b0, b1 = sp.symbols(rf"\beta_{{0\,{t}}} \beta_{{1\,{t}}}", positive=True)
    if n == 1:
        ka = (sp.Symbol(rf"k_{{a\,{t}}}", positive=True),)
        ma = (sp.Symbol(rf"m_{{a\,{t}}}", positive=True),)
    else:
        ka = tuple(sp.Symbol(rf"k_{{a\,{t}\,{k + 1}}}", positive=True) for k in range(n))
        ma = tuple(sp.Symbol(rf"m_{{a\,{t}\,{k + 1}}}", positive=True) for k in range(n))
    return AxisSymbols(axis=axis, beta0=b0, beta1=b1, ka=ka, ma=ma)


# --------------------------------------------------------------------------- Eq. 3

def plant_accelerations(q, dq, inputs, disturbances, p: VehicleSymbols) -> list[sp.Expr]:
    """q̈ of the quadrotor model, Eq. 3.

    Parameters
    ----------
    q, dq : sequence of 6 expressions
        (x, y, z, φ, θ, ψ) in m, rad and their rates.
    inputs : sequence of 4 expressions
        (u, τ_φ, τ_θ, τ_ψ) in N, N·m.
    disturbances : sequence of 6 expressions
        (f_x, f_y, f_z, τ_φd, τ_θd, τ_ψd) in N, N·m.
    p : VehicleSymbols
        Parameters (symbols or numbers with the same attribute names).

    Returns
    -------
    list of 6 expressions
        (ẍ, ÿ, z̈, φ̈, θ̈, ψ̈) in m/s², rad/s².
    """
    _x, _y, _z, phi, theta, _psi = q
    _dx, _dy, _dz, dphi, dtheta, dpsi = dq
    u, tphi, ttheta, tpsi = inputs
    fx, fy, fz, tdphi, tdtheta, tdpsi = disturbances
    return [
        (-u * sp.sin(theta) + fx) / p.m,
        (u * sp.cos(theta) * sp.sin(phi) + fy) / p.m,
        (u * sp.cos(theta) * sp.cos(phi) - p.m * p.g + fz) / p.m,
        ((p.Jy - p.Jz) * dtheta * dpsi - p.Jr * p.Omega_n * dtheta + tphi + tdphi) / p.Jx,
        ((p.Jz - p.Jx) * dphi * dpsi + p.Jr * p.Omega_n * dphi + ttheta + tdtheta) / p.Jy,
        ((p.Jx - p.Jy) * dphi * dtheta + tpsi + tdpsi) / p.Jz,
    ]


# --------------------------------------------------------------------------- Eqs. 13–16

def axis_law(e, de, eta: Sequence, gains: AxisSymbols | object, *, coupling_sign: int = 1):
    """Virtual control and absorber dynamics of one axis: Eq. 14 with N absorbers.

    Parameters
    ----------
    e, de : expression
        Tracking error e = i − i* and its rate.
    eta : sequence of expressions
        Absorber displacements η_1..η_N (same unit as e).
    gains : AxisSymbols or object with beta0, beta1, ka, ma
        Symbols or numbers.
    coupling_sign : {1, -1}
        +1 is Eq. 14; −1 flips the absorber coupling in v (a wrong controller).

    Returns
    -------
    v : expression
        Virtual control, N (position) or N·m (angle).
    eta_ddot : list of expressions
        η̈_k = −(k_a,k/m_a,k)(η_k − e).
    """
    coupling = sum((k * (h - e) for k, h in zip(gains.ka, eta, strict=True)), sp.Integer(0))
    v = -gains.beta0 * e - gains.beta1 * de + coupling_sign * coupling
    eta_ddot = [-(k / m) * (h - e) for k, m, h in zip(gains.ka, gains.ma, eta, strict=True)]
    return v, eta_ddot


def attitude_references(vx, vy, vz, ddx_ref, ddy_ref, ddz_ref, phi, p: VehicleSymbols):
    """Online attitude references θ*, φ* (rad), Eqs. 15–16.

    tan θ* = −(m ẍ* + v_x) cos φ / (m z̈* + v_z + m g),
    tan φ* = (m ÿ* + v_y) / (m z̈* + v_z + m g).
    """
    den = p.m * ddz_ref + vz + p.m * p.g
    theta_star = sp.atan(-(p.m * ddx_ref + vx) * sp.cos(phi) / den)
    phi_star = sp.atan((p.m * ddy_ref + vy) / den)
    return theta_star, phi_star


def control_inputs(q, dq, v: dict, dd_ref: dict, p: VehicleSymbols, *,
                   attitude_model: str = "paper") -> list[sp.Expr]:
    """The feedback-linearising inputs (u, τ_φ, τ_θ, τ_ψ) of Eq. 13.

    Parameters
    ----------
    q, dq : sequences of 6
        Measured pose and rates.
    v : dict
        Virtual controls v_z, v_φ, v_θ, v_ψ keyed by axis name.
    dd_ref : dict
        Second derivatives z̈*, φ̈*, θ̈*, ψ̈* keyed by axis name.
    attitude_model : {"paper", "rigid-body"}
        ``"paper"``: Eq. 13's torques, exact on Eq. 3. ``"rigid-body"``: the torques
        that give the rigid body the same angle accelerations ë_i = ë_i* + v_i/J_i
        (:func:`vdva_design.model.attitude_law.rigid_body_torques`). u is Eq. 13's in both.
    """
    _x, _y, _z, phi, theta, _psi = q
    _dx, _dy, _dz, dphi, dtheta, dpsi = dq
    u = (p.m * dd_ref["z"] + v["z"] + p.m * p.g) / (sp.cos(phi) * sp.cos(theta))
    if attitude_model == "rigid-body":
        dd_des = [dd_ref[a] + v[a] / p.axis_inertia(a) for a in ANGLE_AXES]
        return [u, *rigid_body_torques(q[3:6], dq[3:6], dd_des, p)]
    if attitude_model != "paper":
        raise ValueError(f"attitude_model must be one of {ATTITUDE_MODELS}, got {attitude_model!r}")
    tphi = (p.Jx * dd_ref["phi"] + v["phi"] - (p.Jy - p.Jz) * dtheta * dpsi
            + p.Jr * dtheta * p.Omega_n)
    ttheta = (p.Jy * dd_ref["theta"] + v["theta"] - (p.Jz - p.Jx) * dphi * dpsi
              - p.Jr * dphi * p.Omega_n)
    tpsi = p.Jz * dd_ref["psi"] + v["psi"] - (p.Jx - p.Jy) * dphi * dtheta
    return [u, tphi, ttheta, tpsi]


def command_filter(star, c, dc, omega_sq, damping):
    """φ̈_c of the second-order command filter φ̈_c = ω_f² (φ* − φ_c) − 2 ζ_f ω_f φ̇_c.

    Parameters
    ----------
    star : expression
        The filter's input φ* (or θ*), rad.
    c, dc : expression
        Its state φ_c (rad) and φ̇_c (rad/s).
    omega_sq, damping : expression
        ω_f² (1/s²) and 2 ζ_f ω_f (1/s).

    Works on SymPy, CasADi or floats alike.

    Examples
    --------
    >>> command_filter(0.1, 0.0, 0.0, 150.0**2, 2 * 150.0)      # rad/s², from rest
    2250.0
    """
    return omega_sq * (star - c) - damping * dc


# --------------------------------------------------------------------------- assembled controller

@dataclass
class ControllerModel:
    """The complete continuous-time controller of Eqs. 13–16 as SymPy expressions.

    Inputs are the measured state ``y`` (12), the planned references ``r``
    (x*, ẋ*, ẍ*, y*, …, ψ*, ψ̇*, ψ̈*: 12) and the controller state ``xi``
    (η_k, η̇_k for every absorber in :data:`AXES` order, then — with the command
    filter — φ_c, φ̇_c, θ_c, θ̇_c). ``params`` lists every parameter symbol.

    Attributes
    ----------
    outputs : list
        (u, τ_φ, τ_θ, τ_ψ).
    xi_dot : list
        Time derivative of ``xi``.
    v : dict
        Virtual control of each axis (Eq. 14).
    attitude_star : tuple
        (θ*, φ*) of Eqs. 15–16 before the command filter.
    """

    y: list
    r: list
    xi: list
    params: list
    outputs: list
    xi_dot: list
    v: dict
    attitude_star: tuple
    vehicle: VehicleSymbols
    axes: dict
    filter_params: tuple = ()
    absorber_slices: dict = field(default_factory=dict)


def build_controller(counts: Sequence[int], *, attitude_reference: str = "filter",
                     coupling_sign: int = 1, attitude_model: str = "paper") -> ControllerModel:
    """Assemble Eqs. 13–16 for ``counts[i]`` absorbers on axis ``AXES[i]``.

    With ``attitude_reference="filter"`` the references of the φ and θ loops are
    the states of a second-order command filter driven by φ*, θ* (Eqs. 15–16)::

        φ̈_c = ω_f² (φ* − φ_c) − 2 ζ_f ω_f φ̇_c

    whose states supply φ_c, φ̇_c and φ̈_c to Eq. 13. With ``"none"`` the loops
    track φ*, θ* directly with φ̇* = φ̈* = θ̇* = θ̈* = 0 in the feed-forward.
    ``attitude_model`` selects the torques of :func:`control_inputs`.
    """
    p = vehicle_symbols()
    y = state_symbols()
    q, dq = y[:6], y[6:]
    refs = reference_symbols()
    r = [s for a in ("x", "y", "z", "psi") for s in refs[a]]
    axes = {a: axis_symbols(a, n) for a, n in zip(AXES, counts, strict=True)}
    xi: list[sp.Symbol] = []
    xi_dot: list[sp.Expr] = []
    slices = {}
    etas = {}
    for a in AXES:
        n = len(axes[a].ka)
        t = _TEX[a]
        names = [rf"\eta_{{{t}\,{k + 1}}}" for k in range(n)]
        eta = [sp.Symbol(nm, real=True) for nm in names]
        deta = [sp.Symbol(r"\dot" + nm, real=True) for nm in names]
        slices[a] = slice(len(xi), len(xi) + 2 * n)
        for h, dh in zip(eta, deta, strict=True):
            xi += [h, dh]
        etas[a] = (eta, deta)

    v = {}
    # position loops first: their v feed Eqs. 15–16
    for i, a in enumerate(POSITION_AXES):
        ref, dref, _ = refs[a]
        e, de = q[i] - ref, dq[i] - dref
        v[a], eta_dd = axis_law(e, de, etas[a][0], axes[a], coupling_sign=coupling_sign)
        for k, dd in enumerate(eta_dd):
            xi_dot.append(etas[a][1][k])
            xi_dot.append(dd)
    theta_star, phi_star = attitude_references(v["x"], v["y"], v["z"], refs["x"][2],
                                               refs["y"][2], refs["z"][2], q[3], p)
    att_ref = {}
    filter_params: tuple = ()
    filter_states: list = []
    filter_dot: list = []
    if attitude_reference == "filter":
        wf, zf = sp.symbols(r"\omega_f \zeta_f", positive=True)
        filter_params = (wf, zf)
        for a, star in (("phi", phi_star), ("theta", theta_star)):
            c, dc = sp.Symbol(f"{_TEX[a]}_c", real=True), sp.Symbol(rf"\dot{{{_TEX[a]}}}_c", real=True)
            ddc = command_filter(star, c, dc, wf**2, 2 * zf * wf)
            att_ref[a] = (c, dc, ddc)
            filter_states += [c, dc]
            filter_dot += [dc, ddc]
    elif attitude_reference == "none":
        att_ref["phi"] = (phi_star, sp.Integer(0), sp.Integer(0))
        att_ref["theta"] = (theta_star, sp.Integer(0), sp.Integer(0))
    else:
        raise ValueError(f"attitude_reference must be 'filter' or 'none', got {attitude_reference!r}")
    att_ref["psi"] = tuple(refs["psi"])
    dd_ref = {"z": refs["z"][2]}
    for i, a in enumerate(ANGLE_AXES, start=3):
        ref, dref, ddref = att_ref[a]
        v[a], eta_dd = axis_law(q[i] - ref, dq[i] - dref, etas[a][0], axes[a],
                                coupling_sign=coupling_sign)
        for k, dd in enumerate(eta_dd):
            xi_dot.append(etas[a][1][k])
            xi_dot.append(dd)
        dd_ref[a] = ddref
    xi += filter_states
    xi_dot += filter_dot
    outputs = control_inputs(q, dq, v, dd_ref, p, attitude_model=attitude_model)
    params = [p.m, p.g, p.Jx, p.Jy, p.Jz, p.Jr, p.Omega_n]
    for a in AXES:
        s = axes[a]
        params += [s.beta0, s.beta1, *s.ka, *s.ma]
    params += list(filter_params)
    return ControllerModel(y=y, r=r, xi=xi, params=params, outputs=outputs, xi_dot=xi_dot,
                           v=v, attitude_star=(theta_star, phi_star), vehicle=p, axes=axes,
                           filter_params=filter_params, absorber_slices=slices)
