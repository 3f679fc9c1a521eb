r"""A 6-DoF rigid-body quadrotor plant, separate from the controller's model (Eq. 3).

The controller inverts Eq. 3; flying it only on Eq. 3 verifies it against its own
model. This module is an independent plant: a rigid body with a unit quaternion,
body rates, four rotors with thrust k_f ω², drag torque k_m ω², a first-order
motor lag, speed limits, linear parasitic drag, ω × Jω, rotor gyroscopic moment
and gravity, with *true* parameters (:class:`RigidBodyParameters`) that may differ
from the design's. It never imports Eq. 3; only the tests compare the two.

The angle convention (what the controller's φ, θ, ψ are)
--------------------------------------------------------
Frames: world W is inertial with z up (Eq. 3 has −m g on z̈); body B is fixed to
the airframe at the centre of mass, z_B along the thrust. The state holds the
unit quaternion q = (w, x, y, z) of the **body-to-world** rotation R = R(q):
v_W = R v_B.

The paper's (φ, θ, ψ) are the **ZYX Euler angles of the world-to-body rotation**::

    Rᵀ = R_z(ψ) R_y(θ) R_x(φ),   i.e.   R = R_x(−φ) R_y(−θ) R_z(−ψ),

with R_x, R_y, R_z the usual right-handed elementary rotations. The thrust
direction R e_z is the third row of R_z(ψ)R_y(θ)R_x(φ), (−sin θ, cos θ sin φ,
cos θ cos φ): exactly Eq. 3's translational rows, for every ψ (not only ψ = 0).

Body rates and Euler rates: ω_B = −W(θ, ψ) (φ̇, θ̇, ψ̇) with::

    W = [[ cos θ cos ψ, −sin ψ, 0],
         [ cos θ sin ψ,  cos ψ, 0],
         [−sin θ,        0,     1]],     det W = cos θ,

so near level flight ω_B ≈ −(φ̇, θ̇, ψ̇): a positive paper angle rate is a negative
body rate. Hence the **applied moments' sign is flipped**: the moment on the body
about its own axes is M_B = −(τ_φ, τ_θ, τ_ψ) (and −(τ_φd, τ_θd, τ_ψd) for Eq. 3's
disturbance torques: :func:`body_disturbance`). Textbook ZYX angles of the
body-to-world rotation with M_B = +τ give the thrust direction (sin θ cos φ,
−sin φ, cos θ cos φ) at ψ = 0, which is not Eq. 3's: that closed loop diverges.

Rotor geometry and numbering (Eq. 1, :mod:`vdva_design.rotors`). Eq. 1 gives
τ_φ = l(F_2 − F_4), τ_θ = l(F_3 − F_1), τ_ψ = d(−F_1 + F_2 − F_3 + F_4). With
M_B = −τ the rotor positions in B are, for the ``"plus"`` geometry,

    rotor 1 at (−l, 0), rotor 2 at (0, −l), rotor 3 at (+l, 0), rotor 4 at (0, +l),

i.e. rotor k at azimuth π + (k − 1)π/2 about z_B (``"x"``: the same plus π/4).
Rotors 1 and 3 spin about −z_B (clockwise seen from above, z_B up), so their
drag reaction moment on the body is +k_m ω² about z_B; rotors 2 and 4 spin about
+z_B. With these, a plant of the design's parameters turns the forces of
:func:`~vdva_design.rotors.rotor_forces` into exactly M_B = −(τ_φ, τ_θ, τ_ψ)
(:func:`allocation_matrix` equals :func:`~vdva_design.rotors.rotor_allocation`).

Where Eq. 3's rotational rows are exact on the rigid body: at θ = ψ = 0 with zero
rates (any φ). At θ = ψ = 0 with rates, the rigid body gives::

    φ̈ = (τ_φ + (J_z − J_y) θ̇ ψ̇)/J_x + θ̇ ψ̇
    θ̈ = (τ_θ + (J_x − J_z) φ̇ ψ̇)/J_y − φ̇ ψ̇
    ψ̈ = (τ_ψ + (J_y − J_x) φ̇ θ̇)/J_z + φ̇ θ̇

against Eq. 3's (J_y − J_z) θ̇ ψ̇ etc.: the ω × Jω terms are quadratic in the rates
and so keep their sign while the rates flip, and the last terms are the
Euler-rate-versus-body-rate kinematics (Ẇ ė) that Eq. 3 omits by treating Euler
rates as body rates. Away from θ = ψ = 0 the moments also mix through W⁻¹. The
rotor gyroscopic moment (J_r > 0) agrees with Eq. 3's −J_r Ω_n θ̇ and +J_r Ω_n φ̇
(at θ = ψ = 0) when Ω_n = −ω_1 + ω_2 − ω_3 + ω_4, the rotor speeds signed by their
spin about z_B.

State, inputs, integration
--------------------------
State x (17): position p_W (m), velocity v_W (m/s), quaternion (w, x, y, z)
body-to-world, body rates ω_B (rad/s), rotor speeds ω_1..ω_4 (rad/s, ≥ 0).
Inputs: the commanded rotor forces F_1..F_4 (N, Eq. 1) and a disturbance
d = (f_W (N, world), M_d (N·m, body)). The quaternion derivative carries a
normalisation-preserving term, q̇ = ½ q ⊗ (0, ω_B) + k_q (1 − |q|²) q, which
leaves the unit sphere invariant and pulls integration drift back to it at rate
2k_q; R(q) is evaluated in the homogeneous form (divided by |q|²), which is a
rotation for any q ≠ 0. No renormalisation per step is needed.

Examples
--------
>>> import numpy as np
>>> from vdva_design.config import paper_design
>>> P = RigidBodyParameters.from_design(paper_design(), motor_time_constant=0.02)
>>> f = rigid_body_function(P)
>>> x = hover_state(P, position=(0.0, 0.0, 1.0))
>>> F = [P.mass * P.g / 4] * 4
>>> float(np.abs(f(x, F, [0.0] * 6)[0].full()).max()) < 1e-15
True
>>> y = measurement_from_quaternion(quaternion_from_angles(0.1, -0.2, 0.3), [0.0, 0.0, 0.0])
>>> [round(v, 12) for v in y[:3]]
[0.1, -0.2, 0.3]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import casadi as ca
import numpy as np

from .config import ConfigError, Design

__all__ = [
    "GEOMETRIES",
    "ROTOR_SPIN",
    "STATE_NAMES",
    "RigidBodyParameters",
    "allocation_matrix",
    "body_disturbance",
    "body_rates_from_euler_rates",
    "euler_rates_from_body_rates",
    "hover_state",
    "ideal_state",
    "measurement_expressions",
    "measurement_from_quaternion",
    "measurement_function",
    "quaternion_from_angles",
    "rigid_body_function",
    "rigid_body_state",
    "rotation_matrix",
    "rotor_positions",
]

#: Rotor geometries: ``"plus"`` (rotors on the body axes, Eq. 1) or ``"x"`` (rotated π/4).
GEOMETRIES = ("plus", "x")

#: Spin direction of rotor k about z_B: rotors 1, 3 spin about −z_B, rotors 2, 4 about +z_B.
ROTOR_SPIN = (-1.0, 1.0, -1.0, 1.0)

#: Names of the 17 state entries, in order.
STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz",
               "wx", "wy", "wz", "rotor1", "rotor2", "rotor3", "rotor4")

#: Default thrust coefficient, N·s²/rad². Only the rotor speeds (and their limits) scale
#: with it: with ω_cmd = √(F/k_f) the thrust response F(t) does not depend on k_f.
DEFAULT_THRUST_COEFFICIENT = 1.5e-5


@dataclass(frozen=True)
class RigidBodyParameters:
    """True parameters of the rigid-body plant (SI units).

    Attributes
    ----------
    mass : float
        m, kg.
    inertia : tuple of 3 float
        Principal inertia (J_x, J_y, J_z) about the centre of mass in body axes, kg·m².
    arm_length : float
        l, distance from the geometric centre to each rotor axis, m.
    g : float
        Gravitational acceleration, m/s².
    geometry : {"plus", "x"}
        Rotor layout (module docstring). ``"x"`` needs an X allocation in the controller
        (:func:`allocation_matrix`); Eq. 1 is the plus layout.
    com_offset : tuple of 3 float
        Centre of mass relative to the geometric centre of the rotors, body axes, m.
        An x/y offset makes the hover thrusts produce a moment.
    thrust_coefficient : float
        k_f in F = k_f ω², N·s²/rad².
    torque_coefficient : float
        k_m in the drag moment k_m ω², N·m·s²/rad² (k_m = d·k_f for Eq. 1's ratio d).
    motor_time_constant : float
        τ_m of ω̇ = (ω_cmd − ω)/τ_m, s; 0 makes the rotors follow ω_cmd instantly.
    rotor_speed_min, rotor_speed_max : float
        Limits on ω_cmd (and on the speed that makes thrust), rad/s; max may be ``inf``.
    linear_drag : tuple of 3 float
        Parasitic drag D in F_drag = −R diag(D) Rᵀ v_W along body axes, N·s/m.
    rotor_inertia : float
        J_r of each rotor about its axis, kg·m²; the gyroscopic moment is
        −ω_B × (J_r Σ s_k ω_k e_z) with s_k = :data:`ROTOR_SPIN` (the reaction of the
        rotor accelerations is neglected).
    quaternion_gain : float
        k_q of the normalisation-preserving term, 1/s.
    """

    mass: float
    inertia: tuple[float, float, float]
    arm_length: float
    g: float = 9.81
    geometry: str = "plus"
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    thrust_coefficient: float = DEFAULT_THRUST_COEFFICIENT
    torque_coefficient: float = 0.016 * DEFAULT_THRUST_COEFFICIENT
    motor_time_constant: float = 0.0
    rotor_speed_min: float = 0.0
    rotor_speed_max: float = math.inf
    linear_drag: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_inertia: float = 0.0
    quaternion_gain: float = 1.0

    def __post_init__(self):
        def positive(name, value, *, allow_zero=False, allow_inf=False):
            number = isinstance(value, int | float) and not isinstance(value, bool)
            ok = number and not math.isnan(value) and (value >= 0 if allow_zero else value > 0) \
                and (allow_inf or math.isfinite(value))
            if not ok:
                raise ConfigError(name, f"must be {'≥' if allow_zero else '>'} 0 and "
                                        f"{'not NaN' if allow_inf else 'finite'}, got {value!r}")
        for name in ("mass", "arm_length", "g", "thrust_coefficient", "torque_coefficient"):
            positive(name, getattr(self, name))
        for name in ("inertia", "com_offset", "linear_drag"):
            if len(getattr(self, name)) != 3:
                raise ConfigError(name, f"needs 3 values, got {getattr(self, name)!r}")
        for j in self.inertia:
            positive("inertia", j)
        for c in self.com_offset:
            if not math.isfinite(c):
                raise ConfigError("com_offset", f"must be finite, got {self.com_offset!r}")
        for dval in self.linear_drag:
            positive("linear_drag", dval, allow_zero=True)
        for name in ("motor_time_constant", "rotor_speed_min", "rotor_inertia", "quaternion_gain"):
            positive(name, getattr(self, name), allow_zero=True)
        positive("rotor_speed_max", self.rotor_speed_max, allow_inf=True)
        if self.rotor_speed_max <= self.rotor_speed_min:
            raise ConfigError("rotor_speed_max", f"must exceed rotor_speed_min = {self.rotor_speed_min}")
        if self.geometry not in GEOMETRIES:
            raise ConfigError("geometry", f"must be one of {GEOMETRIES}, got {self.geometry!r}")

    @classmethod
    def from_design(cls, design: Design, *, mass_error: float = 0.0,
                    inertia_error: float | Sequence[float] = 0.0, arm_length_error: float = 0.0,
                    thrust_coefficient: float = DEFAULT_THRUST_COEFFICIENT,
                    **overrides) -> RigidBodyParameters:
        """The design's vehicle as the true plant, with relative errors and overrides.

        Parameters
        ----------
        design : Design
            Supplies m, J, l, g, J_r and d (k_m = d·k_f); a finite
            ``max_rotor_force`` F_max gives ``rotor_speed_max`` = √(F_max/k_f).
        mass_error, arm_length_error : float
            Relative errors: true m = m_design (1 + mass_error), likewise l.
        inertia_error : float or 3 floats
            Relative error of J_x, J_y, J_z (one for all, or one per axis).
        thrust_coefficient : float
            k_f, N·s²/rad².
        **overrides
            Any other field of :class:`RigidBodyParameters` by name (e.g.
            ``motor_time_constant=0.02``, ``com_offset=(0.01, 0, 0)``).

        Examples
        --------
        >>> from vdva_design.config import paper_design
        >>> P = RigidBodyParameters.from_design(paper_design(), mass_error=0.1)
        >>> round(P.mass, 12), P.inertia == paper_design().vehicle.inertia
        (1.078, True)
        """
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ConfigError(unknown[0], f"is not a rigid-body parameter (known: {sorted(names)})")
        v = design.vehicle
        ie = (inertia_error,) * 3 if isinstance(inertia_error, int | float) else tuple(inertia_error)
        if len(ie) != 3:
            raise ConfigError("inertia_error", f"needs 1 or 3 values, got {inertia_error!r}")
        for name, err in (("mass_error", mass_error), ("arm_length_error", arm_length_error),
                          *(("inertia_error", e) for e in ie)):
            if not (math.isfinite(err) and err > -1.0):
                raise ConfigError(name, f"must be a finite relative error > −1, got {err!r}")
        base = cls(
            mass=v.mass * (1.0 + mass_error),
            inertia=tuple(j * (1.0 + e) for j, e in zip(v.inertia, ie, strict=True)),
            arm_length=v.arm_length * (1.0 + arm_length_error),
            g=v.g,
            thrust_coefficient=thrust_coefficient,
            torque_coefficient=v.drag_coefficient * thrust_coefficient,
            rotor_speed_max=(math.sqrt(v.max_rotor_force / thrust_coefficient)
                             if math.isfinite(v.max_rotor_force) else math.inf),
            rotor_inertia=v.rotor_inertia,
        )
        return replace(base, **overrides)

    @property
    def hover_rotor_speed(self) -> float:
        """ω_i = √(m g / (4 k_f)), rad/s: level hover with equal rotors (com_offset = 0)."""
        return math.sqrt(self.mass * self.g / (4.0 * self.thrust_coefficient))


# --------------------------------------------------------------------------- geometry

def rotor_positions(params: RigidBodyParameters) -> np.ndarray:
    """Rotor hub positions (4×3) in body axes relative to the centre of mass, m.

    Rotor k (1-based) sits at azimuth π + (k − 1)π/2 about z_B (``"x"``: plus π/4),
    at distance l from the geometric centre, which is −com_offset from the centre of mass.
    """
    shift = 0.0 if params.geometry == "plus" else math.pi / 4
    pos = np.zeros((4, 3))
    for k in range(4):
        a = math.pi + k * math.pi / 2 + shift
        pos[k, :2] = params.arm_length * _exact_cos(a), params.arm_length * _exact_cos(a - math.pi / 2)
    return pos - np.asarray(params.com_offset, dtype=float)


def _exact_cos(a: float) -> float:
    """cos a with exact 0 and ±1 at multiples of π/2 (so the plus layout is exact)."""
    k = a / (math.pi / 2)
    if abs(k - round(k)) < 1e-12:
        return (1.0, 0.0, -1.0, 0.0)[round(k) % 4]
    return math.cos(a)


def allocation_matrix(params: RigidBodyParameters) -> np.ndarray:
    """M with (u, τ_φ, τ_θ, τ_ψ) = M (F_1..F_4) for this plant, in the paper's signs (M_B = −τ).

    For ``geometry="plus"`` without centre-of-mass offset this is Eq. 1,
    :func:`~vdva_design.rotors.rotor_allocation`; a controller flying another layout
    should allocate with ``np.linalg.solve(allocation_matrix(P), wrench)``.
    """
    r = rotor_positions(params)
    d = params.torque_coefficient / params.thrust_coefficient
    M = np.zeros((4, 4))
    for k in range(4):
        # body moment of thrust F e_z at r: r × F e_z = F (r_y, −r_x, 0); paper τ = −M_B
        M[:, k] = [1.0, -r[k, 1], r[k, 0], ROTOR_SPIN[k] * d]
    return M


# --------------------------------------------------------------------------- rotations

def _quat_parts(q):
    return q[0], q[1], q[2], q[3]


def rotation_matrix(q):
    """Body-to-world rotation R(q) (3×3) of a quaternion (w, x, y, z), any nonzero norm.

    Homogeneous form: every entry divided by |q|², so R is a rotation even when q drifts
    off the unit sphere. NumPy in, NumPy out; CasADi in, CasADi out.
    """
    w, x, y, z = _quat_parts(q)
    n = w * w + x * x + y * y + z * z
    rows = [[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]]
    if isinstance(q, ca.SX | ca.MX | ca.DM):
        return ca.vertcat(*[ca.horzcat(*r) for r in rows]) / n
    return np.array(rows, dtype=float) / n


def quaternion_from_angles(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-to-world unit quaternion (w, x, y, z) of the paper's angles (rad).

    The conjugate of the ZYX quaternion q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ) of the world-to-body rotation.
    """
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp_ = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    w = cr * cp * cy + sr * sp_ * sy
    x = sr * cp * cy - cr * sp_ * sy
    y = cr * sp_ * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp_ * cy
    return np.array([w, -x, -y, -z])


def _kinematic_matrix(theta, psi, lib):
    ct, st, cs, ss = lib.cos(theta), lib.sin(theta), lib.cos(psi), lib.sin(psi)
    return [[ct * cs, -ss, 0.0], [ct * ss, cs, 0.0], [-st, 0.0, 1.0]]


def body_rates_from_euler_rates(angles: Sequence[float], euler_rates: Sequence[float]) -> np.ndarray:
    """ω_B = −W(θ, ψ)(φ̇, θ̇, ψ̇), rad/s, for the paper's angles (rad) and their rates (rad/s)."""
    _phi, theta, psi = angles
    return -np.array(_kinematic_matrix(theta, psi, math), dtype=float) @ np.asarray(euler_rates, float)


def _euler_rates(theta, psi, body_rates, lib):
    """(φ̇, θ̇, ψ̇) = −W⁻¹ ω_B (singular at cos θ = 0)."""
    p1, p2, p3 = -body_rates[0], -body_rates[1], -body_rates[2]
    cs, ss = lib.cos(psi), lib.sin(psi)
    a = cs * p1 + ss * p2
    return a / lib.cos(theta), -ss * p1 + cs * p2, p3 + lib.tan(theta) * a


def euler_rates_from_body_rates(angles: Sequence[float], body_rates: Sequence[float]) -> np.ndarray:
    """(φ̇, θ̇, ψ̇) = −W(θ, ψ)⁻¹ ω_B, rad/s; singular at θ = ±π/2."""
    return np.array(_euler_rates(angles[1], angles[2], body_rates, math), dtype=float)


def _angles(R, lib):
    # θ through atan2 (not asin) keeps full precision near ±π/2
    atan2 = lib.atan2 if lib is math else ca.atan2
    phi = atan2(R[1, 2], R[2, 2])
    theta = atan2(-R[0, 2], lib.sqrt(R[1, 2] * R[1, 2] + R[2, 2] * R[2, 2]))
    psi = atan2(R[0, 1], R[0, 0])
    return phi, theta, psi


def measurement_from_quaternion(q: Sequence[float], body_rates: Sequence[float]) -> tuple[float, ...]:
    """What the controller measures, (φ, θ, ψ, φ̇, θ̇, ψ̇) in rad and rad/s, from an attitude estimate.

    Parameters
    ----------
    q : 4 floats
        Body-to-world quaternion (w, x, y, z); need not be exactly unit.
    body_rates : 3 floats
        ω_B, rad/s (a gyro).

    Returns
    -------
    tuple of 6 floats
        The ZYX angles of the world-to-body rotation, in (−π, π], [−π/2, π/2], (−π, π],
        and the Euler rates −W⁻¹ ω_B (not the body rates, which the paper's Eq. 3 uses
        in their place).
    """
    R = rotation_matrix(np.asarray(q, dtype=float))
    phi, theta, psi = _angles(R, math)
    return (phi, theta, psi, *_euler_rates(theta, psi, [float(w) for w in body_rates], math))


def measurement_expressions(q, body_rates):
    """:func:`measurement_from_quaternion` on CasADi expressions: a 6×1 expression."""
    R = rotation_matrix(q)
    phi, theta, psi = _angles(R, ca)
    return ca.vertcat(phi, theta, psi, *_euler_rates(theta, psi, body_rates, ca))


def measurement_function() -> ca.Function:
    """CasADi ``(q[4], w[3]) -> y[6]``: :func:`measurement_expressions` as a function."""
    q, w = ca.SX.sym("q", 4), ca.SX.sym("w", 3)
    return ca.Function("vdva_rigid_measurement", [q, w], [measurement_expressions(q, w)],
                       ["q", "w"], ["y"])


# --------------------------------------------------------------------------- states

def rigid_body_state(params: RigidBodyParameters, ideal: Sequence[float],
                     rotor_speeds: Sequence[float] | None = None) -> np.ndarray:
    """The 17-entry rigid-body state of an Eq. 3 state (x, y, z, φ, θ, ψ, ẋ, ẏ, ż, φ̇, θ̇, ψ̇).

    Rotor speeds default to :attr:`RigidBodyParameters.hover_rotor_speed`.
    """
    s = np.asarray(ideal, dtype=float)
    w = np.full(4, params.hover_rotor_speed) if rotor_speeds is None else np.asarray(rotor_speeds, float)
    return np.concatenate([s[0:3], s[6:9], quaternion_from_angles(*s[3:6]),
                           body_rates_from_euler_rates(s[3:6], s[9:12]), w])


def hover_state(params: RigidBodyParameters, position: Sequence[float] = (0.0, 0.0, 0.0),
                psi: float = 0.0) -> np.ndarray:
    """Level, at rest, rotors at the hover speed: the 17-entry state."""
    return rigid_body_state(params, [*position, 0.0, 0.0, psi] + [0.0] * 6)


def ideal_state(x: Sequence[float]) -> np.ndarray:
    """The Eq. 3 state (pose, rates) the controller measures from a rigid-body state (NumPy)."""
    s = np.asarray(x, dtype=float)
    y = measurement_from_quaternion(s[6:10], s[10:13])
    return np.concatenate([s[0:3], y[:3], s[3:6], y[3:]])


def body_disturbance(d):
    """Eq. 3's disturbance (f_x, f_y, f_z, τ_φd, τ_θd, τ_ψd) as this plant's (f_W, M_d): torques negated.

    NumPy or CasADi.
    """
    if isinstance(d, ca.SX | ca.MX | ca.DM):
        return ca.vertcat(d[0:3], -d[3:6])
    a = np.asarray(d, dtype=float)
    return np.concatenate([a[:3], -a[3:]])


# --------------------------------------------------------------------------- dynamics

def rigid_body_function(params: RigidBodyParameters, name: str = "vdva_rigid_body") -> ca.Function:
    """The rigid-body plant as a CasADi SX function ``(x[17], F[4], d[6]) -> (xdot[17], rotor_speed[4])``.

    Parameters
    ----------
    params : RigidBodyParameters
        True parameters, baked in as constants.
    name : str
        Function name.

    Returns
    -------
    casadi.Function
        ``x``: state (:data:`STATE_NAMES`); ``F``: commanded rotor forces, N (negative
        commands give ω_cmd = 0); ``d``: world force, N, and body moment, N·m.
        ``xdot``: its derivative; ``rotor_speed``: the speeds that make thrust, rad/s
        (the clipped state, or with τ_m = 0 the clipped ω_cmd, whose state entries then
        have zero derivative and are unused).

    Notes
    -----
    ω_cmd = clip(√(max(F, 0)/k_f), ω_min, ω_max); ω̇ = (ω_cmd − ω)/τ_m.
    m v̇_W = R e_z k_f Σω_k² + f_W − R diag(D) Rᵀ v_W − m g e_z.
    J ω̇_B = Σ r_k × (k_f ω_k² e_z) − Σ s_k k_m ω_k² e_z + M_d − ω_B × (J ω_B + J_r Σ s_k ω_k e_z).
    q̇ = ½ q ⊗ (0, ω_B) + k_q (1 − |q|²) q.
    """
    X, F, D = ca.SX.sym("x", 17), ca.SX.sym("F", 4), ca.SX.sym("d", 6)
    P = params
    v, q, w, rotors = X[3:6], X[6:10], X[10:13], X[13:17]
    kf, km = P.thrust_coefficient, P.torque_coefficient
    lo, hi = P.rotor_speed_min, P.rotor_speed_max

    def clip(s):
        s = ca.fmax(s, lo)
        return ca.fmin(s, hi) if math.isfinite(hi) else s

    cmd = [clip(ca.sqrt(ca.fmax(F[k], 0.0) / kf)) for k in range(4)]
    if P.motor_time_constant > 0:
        speed = [clip(rotors[k]) for k in range(4)]
        rotor_dot = [(cmd[k] - rotors[k]) / P.motor_time_constant for k in range(4)]
    else:
        speed, rotor_dot = cmd, [ca.SX(0.0)] * 4
    thrusts = [kf * s * s for s in speed]

    R = rotation_matrix(q)
    ez = ca.DM([0.0, 0.0, 1.0])
    drag = R @ (ca.DM(list(P.linear_drag)) * (R.T @ v))
    acc = (R @ ez * (thrusts[0] + thrusts[1] + thrusts[2] + thrusts[3]) + D[0:3] - drag) / P.mass \
        - P.g * ez

    r = rotor_positions(P)
    moment = ca.vertcat(*[sum(thrusts[k] * r[k, 1] for k in range(4)),
                          -sum(thrusts[k] * r[k, 0] for k in range(4)),
                          -sum(ROTOR_SPIN[k] * km * speed[k] * speed[k] for k in range(4))])
    J = ca.DM(list(P.inertia))
    h = J * w
    if P.rotor_inertia > 0:
        h = h + ez * (P.rotor_inertia * sum(ROTOR_SPIN[k] * speed[k] for k in range(4)))
    w_dot = (moment + D[3:6] - ca.cross(w, h)) / J

    qw, qx, qy, qz = _quat_parts(q)
    wx, wy, wz = w[0], w[1], w[2]
    norm_err = P.quaternion_gain * (1.0 - (qw * qw + qx * qx + qy * qy + qz * qz))
    q_dot = 0.5 * ca.vertcat(-qx * wx - qy * wy - qz * wz,
                             qw * wx + qy * wz - qz * wy,
                             qw * wy + qz * wx - qx * wz,
                             qw * wz + qx * wy - qy * wx) + norm_err * q
    xdot = ca.vertcat(v, acc, q_dot, w_dot, *rotor_dot)
    return ca.Function(name, [X, F, D], [xdot, ca.vertcat(*speed)], ["x", "F", "d"],
                       ["xdot", "rotor_speed"])
