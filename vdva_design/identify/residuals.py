"""Disturbance estimates from a log: the force and torque residuals of the vehicle model.

Per axis, what the vehicle did minus what its model says the commanded inputs make it do:

* **Torques** (φ, θ, ψ): τ_d = J ω̇ + ω × Jω − τ, body frame (the rigid body), from the body
  rates of ``vehicle_angular_velocity`` (else ``vehicle_attitude``'s roll/pitch/yaw speed) and
  the torque setpoint of ``vehicle_torque_setpoint`` (else ``actuator_controls_0``). For a vdva
  run on Eq. 3's ideal plant (info ``vdva_plant = "ideal"``) Eq. 3's rows instead:
  τ_d = J_x φ̈ − (J_y − J_z) θ̇ ψ̇ − τ_φ (and its θ, ψ rows; J_r = 0), the Euler rates taken
  from the quaternion and the body rates.
* **Forces** (x, y, z): f_d = m v̇ − u b + m g e_z, world frame, from ``vehicle_local_position``'s
  velocity, the thrust setpoint and the attitude, b the thrust direction (Eq. 3's
  (−sin θ, cos θ sin φ, cos θ cos φ) for an ideal-plant run, else R(q) e_3).

Frames: PX4's NED/FRD values are turned by π about x into vdva's (z up,
:data:`~vdva_design.sim.ulog_run.FLIP`), so each residual is on a vdva axis.

**Scales.** PX4 logs normalised setpoints. The torque and thrust at full setpoint and the
vehicle's m, J come from, in this order: the log's ``VDVA_*`` parameters (a vdva run), the
CONFIG (``controller.max_torque``, ``controller.max_thrust``, ``vehicle``: the CONFIG must then
state the torque and thrust PX4's unit setpoints give), else they are not known. Then the
residual is an acceleration (rad/s², m/s²): the thrust's effectiveness is b = g/T_h from the
median hover thrust T_h (the mass is T_h·F/g for a thrust F at a unit setpoint), its
uncertainty from the interquartile range; each torque axis' effectiveness b and offset c are
fitted by least squares, ω̇ = b·s + c, with b's standard error stated. In closed loop a
disturbance correlates with the setpoint, which biases that fit: a stated limitation.

**Time alignment.** The grid is the rate topic's (torques) or the velocity topic's (forces)
own timestamps when uniform (jitter < 5 %), else a uniform grid at its mean rate; every other
topic is interpolated linearly onto it (an attenuation of sin(πf/f_s)/(πf/f_s)-like order near
its own Nyquist, stated as the topic's rate). Derivatives are forward differences, the other
terms averaged over the same interval (the residual sits at the midpoints): the residual of a
tone at f is then cos(πf/f_s) × (τ_d + ε J ω̇), ε = tan(πf/f_s)/(πf/f_s) − 1 (1.4 % at
f_s/16); :func:`~vdva_design.identify.spectra.find_peaks` divides by the cos factor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vdva_design.design import ANGLE_AXES, POSITION_AXES
from vdva_design.identify.log_data import FlightLog
from vdva_design.model.attitude import measurement_from_quaternion, rotation_matrix
from vdva_design.sim.ulog_run import FLIP

__all__ = ["Residual", "VehicleScales", "residuals", "vehicle_scales"]

_RATES = (("vehicle_angular_velocity", ("xyz[0]", "xyz[1]", "xyz[2]")),
          ("vehicle_attitude", ("rollspeed", "pitchspeed", "yawspeed")))
_TORQUES = (("vehicle_torque_setpoint", ("xyz[0]", "xyz[1]", "xyz[2]")),
            ("actuator_controls_0", ("control[0]", "control[1]", "control[2]")))
_THRUSTS = (("vehicle_thrust_setpoint", ("xyz[2]",), -1.0), ("actuator_controls_0", ("control[3]",), 1.0))
_QUAT = ("q[0]", "q[1]", "q[2]", "q[3]")


@dataclass(frozen=True)
class VehicleScales:
    """The vehicle and setpoint scales the residuals use, and where each came from.

    Attributes
    ----------
    mass : float or None
        kg.
    inertia : tuple of 3 floats or None
        kg·m².
    max_torque : tuple of 3 floats or None
        N·m at a unit torque setpoint, per body axis.
    max_thrust : float or None
        N at a unit thrust setpoint.
    g : float
        m/s².
    source : str
        ``"log"`` (VDVA_* parameters), ``"config"`` or ``"unknown"``.
    """

    mass: float | None
    inertia: tuple | None
    max_torque: tuple | None
    max_thrust: float | None
    g: float = 9.81
    source: str = "unknown"


def vehicle_scales(log: FlightLog, design=None) -> VehicleScales:
    """The scales of :class:`VehicleScales`: the log's VDVA_* parameters, else ``design``'s, else unknown."""
    p = log.parameters
    if all(k in p for k in ("VDVA_MASS", "VDVA_JX", "VDVA_MAX_THR", "VDVA_MAX_TQ_R")):
        return VehicleScales(p["VDVA_MASS"], (p["VDVA_JX"], p["VDVA_JY"], p["VDVA_JZ"]),
                             (p["VDVA_MAX_TQ_R"], p["VDVA_MAX_TQ_P"], p["VDVA_MAX_TQ_Y"]),
                             p["VDVA_MAX_THR"], p.get("VDVA_G", 9.81), "log")
    if design is not None:
        v, c = design.vehicle, design.controller
        return VehicleScales(v.mass, tuple(v.inertia), tuple(c.max_torque), c.max_thrust, v.g, "config")
    return VehicleScales(None, None, None, None)


@dataclass
class Residual:
    """One axis' disturbance estimate on a uniform grid.

    Attributes
    ----------
    axis : str
        A vdva axis (x, y, z, phi, theta, psi).
    t : ndarray
        Midpoint times, s.
    value : ndarray
        The residual: N or N·m when the scales are known, else m/s² or rad/s².
    unit : str
    rate : float
        The grid's rate, Hz (its Nyquist frequency is half).
    topics : list of str
        The topics it is computed from (the grid's first).
    model : str
        The model's equation, in words.
    effectiveness : tuple or None
        (b, standard error, c) of the least-squares fit when the scales are unknown.
    notes : list of str
    """

    axis: str
    t: np.ndarray
    value: np.ndarray
    unit: str
    rate: float
    topics: list
    model: str
    effectiveness: tuple | None = None
    notes: list = field(default_factory=list)


def _first(log: FlightLog, options):
    for opt in options:
        if log.has(opt[0], *opt[1]):
            return opt
    return None


def _grid(t: np.ndarray) -> np.ndarray:
    dt = np.diff(t)
    if dt.size and np.std(dt) <= 0.05 * np.median(dt):
        return t
    return np.linspace(t[0], t[-1], t.size)


def _on(grid: np.ndarray, t: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(grid, t, values[:, k]) for k in range(values.shape[1])])


def _mid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (x[1:] + x[:-1])


def _fit(acc: np.ndarray, sp: np.ndarray) -> tuple[float, float, float]:
    """a = b s + c by least squares: (b, standard error of b, c)."""
    A = np.column_stack([sp, np.ones_like(sp)])
    coef, *_ = np.linalg.lstsq(A, acc, rcond=None)
    res = acc - A @ coef
    dof = max(1, acc.size - 2)
    cov = np.linalg.pinv(A.T @ A) * float(res @ res) / dof
    return float(coef[0]), float(np.sqrt(max(cov[0, 0], 0.0))), float(coef[1])


def _euler(q: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """(n, 6) vdva angles and Euler rates from PX4 quaternions and FRD body rates."""
    qv = q * np.array([1.0, 1.0, -1.0, -1.0])
    return np.array([measurement_from_quaternion(a, b) for a, b in zip(qv, rates * FLIP, strict=True)])


def _torque_residuals(log: FlightLog, sc: VehicleScales, ideal: bool) -> list[Residual]:
    rsrc, tsrc = _first(log, _RATES), _first(log, _TORQUES)
    if rsrc is None or tsrc is None:
        return []
    t, w = log.series(rsrc[0], *rsrc[1])
    grid = _grid(t)
    w = _on(grid, t, w)
    ts, tau = log.series(tsrc[0], *tsrc[1])
    tau = _on(grid, ts, tau)
    dt = np.diff(grid)
    known = sc.inertia is not None and sc.max_torque is not None
    topics = [rsrc[0], tsrc[0]]
    out = []
    if ideal and known and log.has("vehicle_attitude", *_QUAT):
        tq, q = log.series("vehicle_attitude", *_QUAT)
        ang = _euler(_on(grid, tq, q), w)
        Jx, Jy, Jz = sc.inertia
        tq_v = tau * np.array(sc.max_torque) * FLIP
        d = ang[:, 3:6]
        dm = _mid(d)
        acc = np.diff(d, axis=0) / dt[:, None]
        gyro = np.column_stack([(Jy - Jz) * dm[:, 1] * dm[:, 2], (Jz - Jx) * dm[:, 0] * dm[:, 2],
                                (Jx - Jy) * dm[:, 0] * dm[:, 1]])
        val = acc * np.array(sc.inertia) - gyro - _mid(tq_v)
        model = "Eq. 3: J q̈ − (gyroscopic term) − τ, Euler rates"
        topics.append("vehicle_attitude")
        for k, axis in enumerate(ANGLE_AXES):
            out.append(Residual(axis, _mid(grid), val[:, k], "N·m", 1.0 / np.median(dt), topics, model))
        return out
    wm = _mid(w)
    acc = np.diff(w, axis=0) / dt[:, None]
    sp = _mid(tau)
    if known:
        J = np.array(sc.inertia)
        val = acc * J + np.cross(wm, wm * J) - sp * np.array(sc.max_torque)
        for k, axis in enumerate(ANGLE_AXES):
            out.append(Residual(axis, _mid(grid), FLIP[k] * val[:, k], "N·m", 1.0 / np.median(dt), topics,
                                "rigid body: J ω̇ + ω × Jω − τ (FRD)"))
        return out
    for k, axis in enumerate(ANGLE_AXES):
        b, sb, c = _fit(acc[:, k], sp[:, k])
        out.append(Residual(axis, _mid(grid), FLIP[k] * (acc[:, k] - b * sp[:, k] - c), "rad/s²",
                            1.0 / np.median(dt), topics, "ω̇ − (b·s + c), b and c fitted",
                            effectiveness=(b, sb, c),
                            notes=[f"torque scale and inertia unknown: b = {b:.4g} ± {sb:.2g} rad/s² "
                                   "per unit setpoint, fitted (biased by a disturbance the loop fights)"]))
    return out


def _force_residuals(log: FlightLog, sc: VehicleScales, ideal: bool, notes: list) -> list[Residual]:
    vel_f = ("vx", "vy", "vz")
    thr = next((o for o in _THRUSTS if log.has(o[0], *o[1])), None)
    if thr is None or not (log.has("vehicle_local_position", *vel_f) and log.has("vehicle_attitude", *_QUAT)):
        return []
    t, v = log.series("vehicle_local_position", *vel_f)
    grid = _grid(t)
    if grid.size < 8:
        return []
    v = _on(grid, t, v) * FLIP
    tt, s = log.series(thr[0], *thr[1])
    s = thr[2] * _on(grid, tt, s)[:, 0]
    tq, q = log.series("vehicle_attitude", *_QUAT)
    qv = _on(grid, tq, q) * np.array([1.0, 1.0, -1.0, -1.0])
    dt = np.diff(grid)
    acc = np.diff(v, axis=0) / dt[:, None]
    qm = _mid(qv)
    if ideal:
        ang = np.array([measurement_from_quaternion(a, (0.0, 0.0, 0.0))[:3] for a in qm])
        phi, theta = ang[:, 0], ang[:, 1]
        b = np.column_stack([-np.sin(theta), np.cos(theta) * np.sin(phi), np.cos(theta) * np.cos(phi)])
    else:
        b = rotation_matrix(qm.T)[:, 2, :].T
    sm = _mid(s)
    topics = ["vehicle_local_position", thr[0], "vehicle_attitude"]
    rate = 1.0 / np.median(dt)
    out = []
    if sc.mass is not None and sc.max_thrust is not None:
        val = sc.mass * acc - (sm * sc.max_thrust)[:, None] * b + np.array([0.0, 0.0, sc.mass * sc.g])
        model = "Eq. 3: m ẍ − u b + m g e_z" if ideal else "rigid body: m v̇ − u R e_3 + m g e_z"
        for k, axis in enumerate(POSITION_AXES):
            out.append(Residual(axis, _mid(grid), val[:, k], "N", rate, topics, model))
        return out
    hover = sm * b[:, 2]
    q25, th, q75 = np.percentile(hover, [25, 50, 75])
    if not th > 0:
        notes.append(f"x, y, z: no force residual: the median thrust setpoint of {thr[0]} is {th:.3g} "
                     "(on the ground for most of the log?), so the hover thrust is unknown")
        return out
    eff = sc.g / th                                     # hover: eff · T_h = g
    spread = eff * (q75 - q25) / (2 * th)
    mass = f"; with F N of thrust at a unit setpoint the mass is {th:.3g}·F/g"
    note = (f"thrust scale and mass unknown: hover thrust T_h = {th:.3g} of full setpoint (IQR {q25:.3g}–"
            f"{q75:.3g}), so b = g/T_h = {eff:.4g} ± {spread:.2g} m/s² per unit setpoint{mass}")
    val = acc - eff * sm[:, None] * b + np.array([0.0, 0.0, sc.g])
    for k, axis in enumerate(POSITION_AXES):
        out.append(Residual(axis, _mid(grid), val[:, k], "m/s²", rate, topics,
                            "v̇ − b·s·b_dir + g e_z, b = g/T_h from the hover thrust",
                            effectiveness=(eff, spread, 0.0), notes=[note] if k == 0 else []))
    return out


def residuals(log: FlightLog, scales: VehicleScales, notes: list | None = None) -> list[Residual]:
    """Every axis' :class:`Residual` the log's topics allow (torques first, then forces); why an
    axis has none is appended to ``notes``."""
    ideal = str(log.info.get("vdva_plant", "")) == "ideal"
    notes = [] if notes is None else notes
    return _torque_residuals(log, scales, ideal) + _force_residuals(log, scales, ideal, notes)
