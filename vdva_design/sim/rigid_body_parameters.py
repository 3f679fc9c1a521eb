"""The true vehicle of the rigid-body plant: :class:`RigidBodyParameters`, rotor geometry, allocation.

What the plant of :mod:`vdva_design.sim.rigid_body` is made of, which may differ from the
design the controller inverts (mass, inertia, arm, centre-of-mass offset, rotor
coefficients, motor lag, speed limits, drag). SI units: kg, kg·m², m, s, rad/s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

from vdva_design.design import ConfigError, Design

__all__ = ["DEFAULT_THRUST_COEFFICIENT", "GEOMETRIES", "ROTOR_SPIN", "RigidBodyParameters",
           "allocation_matrix", "rotor_positions"]

#: Rotor geometries: ``"plus"`` (rotors on the body axes, Eq. 1) or ``"x"`` (rotated π/4).
GEOMETRIES = ("plus", "x")

#: Spin direction of rotor k about z_B: rotors 1, 3 spin about −z_B, rotors 2, 4 about +z_B.
ROTOR_SPIN = (-1.0, 1.0, -1.0, 1.0)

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
        >>> from vdva_design.design import paper_design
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
    :func:`~vdva_design.model.rotors.rotor_allocation`; a controller flying another layout
    should allocate with ``np.linalg.solve(allocation_matrix(P), wrench)``.
    """
    r = rotor_positions(params)
    d = params.torque_coefficient / params.thrust_coefficient
    M = np.zeros((4, 4))
    for k in range(4):
        # body moment of thrust F e_z at r: r × F e_z = F (r_y, −r_x, 0); paper τ = −M_B
        M[:, k] = [1.0, -r[k, 1], r[k, 0], ROTOR_SPIN[k] * d]
    return M
