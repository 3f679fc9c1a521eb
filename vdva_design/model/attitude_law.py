r"""The exact attitude inversion of the rigid body (``controller.attitude_model = "rigid-body"``).

Eq. 13's torques invert Eq. 3's rotational rows, which treat the Euler rates
(φ̇, θ̇, ψ̇) as body rates. In the angle convention of :mod:`vdva_design.model.attitude`
(φ, θ, ψ the ZYX angles of the world-to-body rotation, applied body moment
M_B = −(τ_φ, τ_θ, τ_ψ)) the rigid body is instead::

    ω_B = −W(θ, ψ) ė,           ė = (φ̇, θ̇, ψ̇),
    J ω̇_B = M_B + M_d − ω_B × (J ω_B + J_r Ω_n e_z),

with W of :func:`kinematic_matrix`. Eq. 3's translational rows are exact in this
convention for every ψ (the thrust direction R e_z does not depend on ψ), so only
the torques need correcting; the thrust u of Eq. 13 is kept.

The law
-------
Eq. 13 on Eq. 3 makes each angle accelerate as ë_i = ë_i* + v_i / J_i (Eq. 17's
M ë = v + f, per axis). :func:`rigid_body_torques` asks the rigid body for the same
accelerations ë_des: with ω̇_des = −(W ë_des + Ẇ ė)::

    M_B = J ω̇_des + ω_B × (J ω_B + J_r Ω_n e_z),       τ = −M_B.

Substituting into the rigid body (M_d = 0) gives J ω̇_B = J ω̇_des, hence
W ë = W ë_des and, for cos θ ≠ 0 (det W = cos θ), ë = ë_des exactly: every angle
obeys J_i ë_i = v_i, its own Eq. 17 error dynamics, whatever the other angles and
rates. A body disturbance M_d = −τ_d enters as J_i ë_i = v_i + d_i with
d = J W⁻¹ J⁻¹ τ_d (d = τ_d at θ = ψ = 0). The law itself uses W, not W⁻¹, so it has
no singularity; only the measurement's Euler rates do, at θ = ±π/2.

Why the proofs do not change
----------------------------
:mod:`vdva_design.proofs` proves, per axis, properties of Eq. 17, J_i ë_i = v_i + f_i
with v_i of Eq. 14 (Hurwitz, Lyapunov, rejection, internal model), after showing that
Eq. 13 in Eq. 3 produces it (feedback linearisation). The option changes neither
Eq. 14 nor the per-axis error dynamics it produces: the rigid-body law on the rigid
body gives the same J_i ë_i = v_i + d_i as the paper's law on Eq. 3 (checked in
``tests/test_attitude_model.py`` against the independent plant of
:mod:`vdva_design.sim.rigid_body`). So every per-axis proof holds as stated, with f_i
the equivalent disturbance d_i; only the plant the linearisation is exact on changes.

What they do not cover: d mixes the axes. A body-x harmonic τ_φd (a rotor imbalance) gives
d_ψ = (J_z/J_x) tan θ cos ψ τ_φd and d_θ = −(J_y/J_x) sin ψ τ_φd, at a frequency ψ and θ have
no absorber for; a soft ψ loop answers d_ψ with yaw torque, which the rotors give only up to
c·u (drag ratio × thrust). The build flies the rigid body for that
(:mod:`vdva_design.pipeline.plant_comparison`).
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

__all__ = ["kinematic_matrix", "rigid_body_torques"]


def kinematic_matrix(theta, psi) -> sp.Matrix:
    """W(θ, ψ) of ω_B = −W ė (SymPy), det W = cos θ.

    Examples
    --------
    >>> t, s = sp.symbols("theta psi", real=True)
    >>> sp.simplify(kinematic_matrix(t, s).det())
    cos(theta)
    """
    ct, st, cs, ss = sp.cos(theta), sp.sin(theta), sp.cos(psi), sp.sin(psi)
    return sp.Matrix([[ct * cs, -ss, 0], [ct * ss, cs, 0], [-st, 0, 1]])


def _kinematic_matrix_rate(theta, psi, dtheta, dpsi) -> sp.Matrix:
    """Ẇ = ∂W/∂θ θ̇ + ∂W/∂ψ ψ̇ (for numbers as well as symbols)."""
    ct, st, cs, ss = sp.cos(theta), sp.sin(theta), sp.cos(psi), sp.sin(psi)
    return sp.Matrix([[-st * cs * dtheta - ct * ss * dpsi, -cs * dpsi, 0],
                      [-st * ss * dtheta + ct * cs * dpsi, -ss * dpsi, 0],
                      [-ct * dtheta, 0, 0]])


def rigid_body_torques(angles: Sequence, rates: Sequence, dd_des: Sequence, p) -> list[sp.Expr]:
    """(τ_φ, τ_θ, τ_ψ), N·m, that give the rigid body the Euler accelerations ``dd_des``.

    Parameters
    ----------
    angles : 3 expressions
        (φ, θ, ψ), rad (φ does not enter).
    rates : 3 expressions
        (φ̇, θ̇, ψ̇), rad/s: Euler rates, as the controller measures them.
    dd_des : 3 expressions
        Wanted (φ̈, θ̈, ψ̈), rad/s².
    p : VehicleSymbols
        J_x, J_y, J_z (kg·m²), J_r (kg·m²), Ω_n (rad/s): symbols or numbers.

    Returns
    -------
    list of 3 expressions
        τ = −M_B with M_B = J ω̇_des + ω_B × (J ω_B + J_r Ω_n e_z), ω_B = −W ė,
        ω̇_des = −(W ë_des + Ẇ ė).

    Examples
    --------
    At θ = ψ = 0 and rest the law is Eq. 13's: τ = J ë_des.

    >>> from vdva_design.model.equations import vehicle_symbols
    >>> p = vehicle_symbols()
    >>> a = sp.symbols("a0:3")
    >>> rigid_body_torques((0, 0, 0), (0, 0, 0), a, p)
    [J_x*a0, J_y*a1, J_z*a2]
    """
    _phi, theta, psi = angles
    de = sp.Matrix(list(rates))
    W = kinematic_matrix(theta, psi)
    W_dot = _kinematic_matrix_rate(theta, psi, rates[1], rates[2])
    J = sp.diag(p.Jx, p.Jy, p.Jz)
    w = -W * de
    w_dot = -(W * sp.Matrix(list(dd_des)) + W_dot * de)
    h = J * w + sp.Matrix([0, 0, p.Jr * p.Omega_n])
    moment = J * w_dot + w.cross(h)
    return [-m for m in moment]
