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

Rotor geometry and numbering (Eq. 1, :mod:`vdva_design.model.rotors`). Eq. 1 gives
τ_φ = l(F_2 − F_4), τ_θ = l(F_3 − F_1), τ_ψ = d(−F_1 + F_2 − F_3 + F_4). With
M_B = −τ the rotor positions in B are, for the ``"plus"`` geometry,

    rotor 1 at (−l, 0), rotor 2 at (0, −l), rotor 3 at (+l, 0), rotor 4 at (0, +l),

i.e. rotor k at azimuth π + (k − 1)π/2 about z_B (``"x"``: the same plus π/4).
Rotors 1 and 3 spin about −z_B (clockwise seen from above, z_B up), so their
drag reaction moment on the body is +k_m ω² about z_B; rotors 2 and 4 spin about
+z_B. With these, a plant of the design's parameters turns the forces of
:func:`~vdva_design.model.rotors.rotor_forces` into exactly M_B = −(τ_φ, τ_θ, τ_ψ)
(:func:`allocation_matrix` equals :func:`~vdva_design.model.rotors.rotor_allocation`).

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
>>> from vdva_design.design import paper_design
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

import casadi as ca
import numpy as np

from vdva_design.model.attitude import (
    _quat_parts,
    body_rates_from_euler_rates,
    measurement_from_quaternion,
    quaternion_from_angles,
    rotation_matrix,
)
from vdva_design.sim.rigid_body_parameters import (
    ROTOR_SPIN,
    RigidBodyParameters,
    _exact_cos,
)

__all__ = [
    "RUNTIME_FIELDS",
    "STATE_NAMES",
    "body_disturbance",
    "hover_state",
    "ideal_state",
    "rigid_body_function",
    "rigid_body_state",
    "runtime_parameters",
    "runtime_structure",
]

#: Names of the 17 state entries, in order.
STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz",
               "wx", "wy", "wz", "rotor1", "rotor2", "rotor3", "rotor4")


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

#: The true parameters that :func:`rigid_body_function` takes at run time with
#: ``runtime=True`` (the vector ``p`` of :func:`runtime_parameters`, in this order):
#: m (kg), J_x, J_y, J_z (kg·m²), l (m), the centre-of-mass offset (3, m), τ_m (s), the
#: rotor speed limit (rad/s), the drag coefficients (3, N·s/m). The others (g, k_f, k_m,
#: J_r, k_q, the lower speed limit, the geometry) and whether τ_m > 0 and the upper limit
#: is finite stay built in: they are the structure of the function.
RUNTIME_FIELDS = ("mass", "inertia", "inertia", "inertia", "arm_length", "com_offset",
                  "com_offset", "com_offset", "motor_time_constant", "rotor_speed_max",
                  "linear_drag", "linear_drag", "linear_drag")


def runtime_parameters(params: RigidBodyParameters) -> list[float]:
    """The :data:`RUNTIME_FIELDS` of ``params`` (an infinite speed limit as 0: unused)."""
    hi = params.rotor_speed_max if math.isfinite(params.rotor_speed_max) else 0.0
    return [params.mass, *params.inertia, params.arm_length, *params.com_offset,
            params.motor_time_constant, hi, *params.linear_drag]


def runtime_structure(params: RigidBodyParameters) -> tuple:
    """What a ``runtime=True`` function of ``params`` builds in (equal: the same function)."""
    return (params.g, params.geometry, params.thrust_coefficient, params.torque_coefficient,
            params.rotor_speed_min, params.rotor_inertia, params.quaternion_gain,
            params.motor_time_constant > 0, math.isfinite(params.rotor_speed_max))


def _rotor_arms(arm_length, com_offset, geometry: str):
    """Rotor hub (x, y) in body axes from the centre of mass, m, as :func:`rotor_positions`.

    Numbers or CasADi expressions (the arm length and offset may be runtime symbols).
    """
    shift = 0.0 if geometry == "plus" else math.pi / 4
    arms = []
    for k in range(4):
        a = math.pi + k * math.pi / 2 + shift
        arms.append((arm_length * _exact_cos(a) - com_offset[0],
                     arm_length * _exact_cos(a - math.pi / 2) - com_offset[1]))
    return arms


def rigid_body_function(params: RigidBodyParameters, name: str = "vdva_rigid_body", *,
                        runtime: bool = False) -> ca.Function:
    """The rigid-body plant as a CasADi SX function ``(x[17], F[4], d[6]) -> (xdot[17], rotor_speed[4])``.

    Parameters
    ----------
    params : RigidBodyParameters
        True parameters, baked in as constants (``runtime=False``).
    name : str
        Function name.
    runtime : bool
        True: the :data:`RUNTIME_FIELDS` are a fourth input ``p`` (13,
        :func:`runtime_parameters`) instead of constants; ``params`` gives the rest.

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
    if runtime:
        Q = ca.SX.sym("p", len(RUNTIME_FIELDS))
        mass, inertia, arm, com = Q[0], Q[1:4], Q[4], [Q[5], Q[6], Q[7]]
        tau, hi, drag_c = Q[8], Q[9], Q[10:13]
    else:
        mass, inertia, arm, com = P.mass, ca.DM(list(P.inertia)), P.arm_length, P.com_offset
        tau, hi, drag_c = P.motor_time_constant, P.rotor_speed_max, ca.DM(list(P.linear_drag))
    v, q, w, rotors = X[3:6], X[6:10], X[10:13], X[13:17]
    kf, km = P.thrust_coefficient, P.torque_coefficient
    lo = P.rotor_speed_min
    finite_hi = math.isfinite(P.rotor_speed_max)

    def clip(s):
        s = ca.fmax(s, lo)
        return ca.fmin(s, hi) if finite_hi else s

    cmd = [clip(ca.sqrt(ca.fmax(F[k], 0.0) / kf)) for k in range(4)]
    if P.motor_time_constant > 0:
        speed = [clip(rotors[k]) for k in range(4)]
        rotor_dot = [(cmd[k] - rotors[k]) / tau for k in range(4)]
    else:
        speed, rotor_dot = cmd, [ca.SX(0.0)] * 4
    thrusts = [kf * s * s for s in speed]

    R = rotation_matrix(q)
    ez = ca.DM([0.0, 0.0, 1.0])
    drag = R @ (drag_c * (R.T @ v))
    acc = (R @ ez * (thrusts[0] + thrusts[1] + thrusts[2] + thrusts[3]) + D[0:3] - drag) / mass \
        - P.g * ez

    r = _rotor_arms(arm, com, P.geometry)
    moment = ca.vertcat(*[sum(thrusts[k] * r[k][1] for k in range(4)),
                          -sum(thrusts[k] * r[k][0] for k in range(4)),
                          -sum(ROTOR_SPIN[k] * km * speed[k] * speed[k] for k in range(4))])
    J = inertia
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
    if runtime:
        return ca.Function(name, [X, F, D, Q], [xdot, ca.vertcat(*speed)], ["x", "F", "d", "p"],
                           ["xdot", "rotor_speed"])
    return ca.Function(name, [X, F, D], [xdot, ca.vertcat(*speed)], ["x", "F", "d"],
                       ["xdot", "rotor_speed"])
