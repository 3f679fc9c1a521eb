"""The angle convention: a unit quaternion and body rates to the controller's measurement.

φ, θ, ψ are the ZYX Euler angles of the world-to-body rotation; the quaternion
(w, x, y, z) is body-to-world. Angles rad, rates rad/s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

__all__ = [
    "body_rates_from_euler_rates",
    "euler_rates_from_body_rates",
    "measurement_expressions",
    "measurement_from_quaternion",
    "measurement_function",
    "quaternion_from_angles",
    "rotation_matrix",
]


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


def measurement_function(name: str = "vdva_rigid_measurement") -> ca.Function:
    """CasADi ``(q[4], w[3]) -> y[6]``: :func:`measurement_expressions` as a function.

    What ``vdva codegen`` generates as ``<prefix>_measurement_from_quaternion``.
    """
    q, w = ca.SX.sym("q", 4), ca.SX.sym("w", 3)
    return ca.Function(name, [q, w], [measurement_expressions(q, w)],
                       ["q", "w"], ["y"])
