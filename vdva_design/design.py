"""The :class:`Design` value and the built-in designs.

A design is everything the controller of Eqs. 13–16 needs to be instantiated:
the vehicle of Eq. 3 (Table 1), the PD-like gains of every axis (Eq. 14, or
ω_n and ζ as Eq. 22 writes them), a list of virtual absorbers per axis, and the
rate and precision of the discrete-time controller.

Units: masses kg, inertias kg·m², lengths m, frequencies rad/s, rates Hz.
On the angle axes an absorber "mass" is an inertia (kg·m²) and its stiffness
k_a = m_a·Ω² is in N·m/rad; on the position axes k_a is in N/m.

Examples
--------
>>> d = paper_design()
>>> d.axes["x"].beta0, d.axes["x"].beta1            # Eq. 22: ω_n = 5, ζ = 0.1
(25.0, 1.0)
>>> [a.omega for a in d.axes["z"].absorbers]          # Section 4.1: ω_a,z = 20 rad/s
[20.0]
>>> round(d.axes["x"].absorbers[0].stiffness, 4)      # k_a = m_a Ω² = (0.98/2)·25
12.25
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

__all__ = [
    "ABSORBER_SOURCES",
    "ANGLE_AXES",
    "AXES",
    "POSITION_AXES",
    "PRESETS",
    "STIFFNESS_LAWS",
    "TUNING_METHODS",
    "Absorber",
    "AxisLoop",
    "ConfigError",
    "ControllerSettings",
    "Design",
    "EstimatorSettings",
    "Vehicle",
    "paper_design",
]

#: Axis names in the order used everywhere (arrays, reports, C structs).
AXES: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi")
POSITION_AXES: tuple[str, ...] = AXES[:3]
ANGLE_AXES: tuple[str, ...] = AXES[3:]

#: Where an absorber's frequency comes from: ``"fixed"`` (Ω, the paper's), ``"rotor"`` (a
#: harmonic of the measured rotor speed) or ``"estimate"`` (a SOGI-FLL on the axis's observed
#: disturbance force), clamped to the declared range (issue 13).
ABSORBER_SOURCES = ("fixed", "rotor", "estimate")
#: How a moving absorber's stiffness follows its frequency: ``"constant-ma"`` (m_a fixed,
#: k_a = m_a Ω_k²: the paper's tuning m_a = M/2 at every frequency, the default) or
#: ``"constant-ka"`` (k_a fixed, m_a = k_a/Ω_k²).
STIFFNESS_LAWS = ("constant-ma", "constant-ka")

#: Tuning methods of :func:`vdva_design.tuning.tune.tune` (the ``[tuning] method`` of a config).
TUNING_METHODS = ("paper", "place", "optimal")


class ConfigError(ValueError):
    """Bad input: names the offending field and what is allowed.

    The CLI turns it into a one-line message and exit code 2.
    """

    def __init__(self, field_name: str, message: str):
        self.field = field_name
        self.message = message
        super().__init__(f"{field_name}: {message}")


@dataclass(frozen=True)
class Vehicle:
    """Quadrotor parameters of Eq. 3 and Table 1.

    Attributes
    ----------
    mass : float
        Total mass m, kg.
    inertia : tuple of float
        Diagonal body inertia (J_x, J_y, J_z), kg·m².
    arm_length : float
        Distance l from the centre of mass to a rotor axis (Eq. 1), m.
    g : float
        Gravitational acceleration, m/s².
    rotor_inertia : float
        J_r of the gyroscopic term of Eq. 3, kg·m² (0 disables it).
    rotor_speed : float
        Ω_n, the residual rotor speed of Eq. 3, rad/s. The paper does not give
        it; the default 0 removes the gyroscopic term.
    drag_coefficient : float
        Ratio d = τ_M,i / F_i of rotor drag torque to thrust (Eq. 1), m. Used
        only to map (u, τ) to rotor forces.
    max_rotor_force : float
        Per-rotor thrust limit, N; ``inf`` disables the per-rotor limit.
    motor_time_constant : float
        τ_m, s: the rotors' first-order lag 1/(τ_m s + 1) from commanded to actual
        thrust. 0 (the default) means "not stated": ideal actuators, the paper's
        model (Eq. 3). When stated, the design check requires every axis loop to
        stay stable with this lag and the controller's sample-and-hold
        (:mod:`vdva_design.analysis.robustness`), and the tuners respect it.
    """

    mass: float = 0.98
    inertia: tuple[float, float, float] = (0.012450, 0.012450, 0.024752)
    arm_length: float = 0.25
    g: float = 9.81
    rotor_inertia: float = 0.0
    rotor_speed: float = 0.0
    drag_coefficient: float = 0.016
    max_rotor_force: float = math.inf
    motor_time_constant: float = 0.0

    def axis_inertia(self, axis: str) -> float:
        """The m or J that multiplies ë on ``axis`` (kg or kg·m²)."""
        if axis in POSITION_AXES:
            return self.mass
        return self.inertia[ANGLE_AXES.index(axis)]


@dataclass(frozen=True)
class EstimatorSettings:
    """The frequency estimator of a ``source = "estimate"`` absorber: a SOGI-FLL
    (:mod:`vdva_design.model.frequency_estimator`) on the disturbance force of the axis (N on
    x, y, z; N·m on φ, θ, ψ) an observer on Eq. 3 sees
    (:mod:`vdva_design.model.estimating_absorbers`), clamped to the absorber's
    [``omega_min``, ``omega_max``], started at its ``omega``.

    Attributes
    ----------
    gain : float or None
        Γ, 1/s: the frequency loop's rate near lock, ω' − Ω ≈ e^{−Γt}(ω'_0 − Ω); a ramp ω̇ is
        followed ω̇/Γ behind. 0 < Γ ≤ k·omega_min/2 (below the SOGI's bandwidth). None:
        10 1/s, or that bound with k = √2 when lower
        (:func:`~vdva_design.model.estimator_defaults.absorber_estimator` resolves the
        defaults).
    k : float or None
        SOGI damping, 0 < k < 2 (bandwidth k ω'). None: the narrowest the rate allows,
        2Γ/omega_min, within [1.6/Γ, √2]: a narrow SOGI keeps the
        FLL off the other tones of its input (on the rigid body, the x/y loops' tilt couples
        5–25 rad/s into φ, θ and ψ).
    amplitude_min : float
        Below this amplitude of the force the disturbance is taken as vanished: ω' is held
        and the hold is flagged. N or N·m.
    lock_threshold : float
        Locked while the filtered |v − v'|/amplitude is below it, (0, 1).
    lock_time : float
        Time constant of that filter and of the amplitude filter, s (≥ the period).
    loss_ratio : float or None
        While locked, a residual above this fraction of the amplitude freezes ω' at once
        (a sudden loss), (0, 1). None: twice that of a 20 %/s ramp, ≥ 0.1.
    hold_periods : float
        How long ω' stays frozen after such a residual, periods 2π/ω' (> 0; at least twice
        the SOGI's ring-down).
    """

    gain: float | None = None
    k: float | None = None
    amplitude_min: float = 1e-3
    lock_threshold: float = 0.05
    lock_time: float = 0.2
    loss_ratio: float | None = None
    hold_periods: float = 2.0


@dataclass(frozen=True)
class Absorber:
    """One virtual dynamic vibration absorber (Eq. 8/14).

    Attributes
    ----------
    omega : float
        Tuning frequency Ω = √(k_a/m_a), rad/s (Eq. 6). For a ``"rotor"`` absorber its
        nominal frequency: the one ``mass`` is stated at, and the fallback when the rotor
        speed input is not finite.
    mass : float
        Virtual mass m_a: kg on x, y, z; kg·m² on φ, θ, ψ (at Ω for a moving absorber).
    source : str
        :data:`ABSORBER_SOURCES`: ``"fixed"`` (the default, the paper's); ``"rotor"``:
        Ω_k = ``harmonic`` × the measured rotor speed, clamped to [``omega_min``,
        ``omega_max``], at every step (:mod:`vdva_design.model.adaptive_absorbers`);
        ``"estimate"``: Ω_k is the estimate of a frequency-locked loop on the axis's
        observed disturbance force, in that range (:mod:`vdva_design.model.estimating_absorbers`).
    harmonic : float or None
        k of a ``"rotor"`` absorber (1: imbalance, 2: blade pass; any positive real, so
        one rotor speed can drive absorbers at unrelated nominal frequencies). None when
        fixed.
    omega_min, omega_max : float or None
        The declared range of a moving absorber's frequency, rad/s: Ω_k is clamped to it
        and the frozen-frequency proofs and checks cover it. None when fixed.
    stiffness_law : str
        :data:`STIFFNESS_LAWS`: how k_a follows Ω_k. ``"constant-ma"`` (the default):
        k_a = m_a Ω_k², the paper's m_a = M/2 at every frequency, so the loop's
        absorber-to-vehicle mass ratio (and with it the rejection's notch width relative
        to Ω) is the one the design was checked at; ``"constant-ka"``: k_a = m_a Ω² fixed,
        m_a = k_a/Ω_k², the absorber's high-frequency gain fixed.
    estimator : EstimatorSettings or None
        The estimator of an ``"estimate"`` absorber (None there: the defaults); None otherwise.
    """

    omega: float
    mass: float
    source: str = "fixed"
    harmonic: float | None = None
    omega_min: float | None = None
    omega_max: float | None = None
    stiffness_law: str = "constant-ma"
    estimator: EstimatorSettings | None = None

    @property
    def adaptive(self) -> bool:
        """True when the absorber's frequency moves (``source`` is not ``"fixed"``)."""
        return self.source != "fixed"

    @property
    def estimated(self) -> bool:
        """True when an online estimator gives the frequency (``source = "estimate"``)."""
        return self.source == "estimate"

    def estimator_settings(self) -> EstimatorSettings:
        """The estimator of an ``"estimate"`` absorber (the defaults when none is given)."""
        return self.estimator if self.estimator is not None else EstimatorSettings()

    @property
    def stiffness(self) -> float:
        """k_a = m_a·Ω² (Eq. 6): N/m on position axes, N·m/rad on angle axes."""
        return self.mass * self.omega**2


@dataclass(frozen=True)
class AxisLoop:
    """Gains of one axis of Eq. 14, generalised to N ≥ 0 absorbers.

    v = −β0·e − β1·ė + Σ_k k_a,k (η_k − e).

    Attributes
    ----------
    beta0 : float
        Proportional gain β0: N/m (position) or N·m/rad (angle).
    beta1 : float
        Derivative gain β1: N·s/m or N·m·s/rad.
    absorbers : tuple of Absorber
        The virtual absorbers of this axis; empty is the PD baseline.
    """

    beta0: float
    beta1: float
    absorbers: tuple[Absorber, ...] = ()

    @classmethod
    def from_natural(cls, omega_n: float, zeta: float, absorbers=()) -> AxisLoop:
        """Gains as Eq. 22 writes them: β0 = ω_n², β1 = 2ζω_n (raw, not scaled by m or J)."""
        return cls(beta0=float(omega_n) ** 2, beta1=2.0 * float(zeta) * float(omega_n),
                   absorbers=tuple(absorbers))

    def without_absorbers(self) -> AxisLoop:
        """The same PD loop with every absorber removed (the paper's case 2.2)."""
        return replace(self, absorbers=())


@dataclass(frozen=True)
class ControllerSettings:
    """How the controller runs.

    Attributes
    ----------
    rate : float
        Rate of the discrete-time controller, Hz.
    precision : str
        ``"double"`` or ``"float"``: the C type ``casadi_real`` of the generated code.
    attitude_reference : str
        How φ̇*, φ̈*, θ̇*, θ̈* of Eq. 13 are obtained (the paper is silent):
        ``"filter"`` passes θ*, φ* of Eqs. 15–16 through a second-order command
        filter whose states give the reference and its two derivatives;
        ``"none"`` uses θ*, φ* directly with zero feed-forward derivatives.
    filter_omega : float
        Natural frequency of the command filter, rad/s.
    filter_zeta : float
        Damping ratio of the command filter.
    tilt_limit : float
        Largest |φ|, |θ| (rad) the controller commands and the thrust guard
        assumes; keeps cos φ cos θ away from zero before the division of Eq. 13.
    max_thrust : float
        Saturation of the total thrust u, N (u is also kept ≥ 0).
    max_torque : tuple of float
        Saturation of |τ_φ|, |τ_θ|, |τ_ψ|, N·m.
    attitude_model : str
        Which rotational dynamics the torques of Eq. 13 invert: ``"paper"`` (Eq. 3's
        rotational rows, Euler rates treated as body rates: the paper's law) or
        ``"rigid-body"`` (the exact inversion of the rigid body in the angle convention
        of :mod:`vdva_design.model.attitude`, with M_B = −τ; each angle then obeys the
        same per-axis error dynamics, Eq. 17: :mod:`vdva_design.model.attitude_law`).
        The thrust u is the same in both (Eq. 3's translational rows are exact).
    """

    rate: float = 1000.0
    precision: str = "double"
    attitude_reference: str = "filter"
    filter_omega: float = 150.0
    filter_zeta: float = 1.0
    tilt_limit: float = 1.2
    max_thrust: float = 40.0
    max_torque: tuple[float, float, float] = (5.0, 5.0, 5.0)
    attitude_model: str = "paper"


@dataclass(frozen=True)
class Design:
    """A complete controller design: vehicle, six axis loops, controller settings."""

    name: str = "paper"
    vehicle: Vehicle = field(default_factory=Vehicle)
    axes: Mapping[str, AxisLoop] = field(default_factory=dict)
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    tuning: str = "paper"

    def loop(self, axis: str) -> AxisLoop:
        """The :class:`AxisLoop` of ``axis``."""
        return self.axes[axis]

    def absorber_counts(self) -> tuple[int, ...]:
        """Number of absorbers per axis, in :data:`AXES` order."""
        return tuple(len(self.axes[a].absorbers) for a in AXES)

    def adaptive_absorbers(self) -> list[tuple[str, int, Absorber]]:
        """(axis, index, absorber) of every absorber whose frequency moves, in :data:`AXES` order."""
        return [(a, k, ab) for a in AXES for k, ab in enumerate(self.axes[a].absorbers)
                if ab.adaptive]

    def rotor_absorbers(self) -> list[tuple[str, int, Absorber]]:
        """(axis, index, absorber) of every ``source = "rotor"`` absorber, in :data:`AXES` order."""
        return [(a, k, ab) for a, k, ab in self.adaptive_absorbers() if ab.source == "rotor"]

    def estimated_absorbers(self) -> list[tuple[str, int, Absorber]]:
        """(axis, index, absorber) of every ``source = "estimate"`` absorber, in :data:`AXES` order."""
        return [(a, k, ab) for a, k, ab in self.adaptive_absorbers() if ab.estimated]

    def without_absorbers(self) -> Design:
        """The PD baseline: every absorber removed, gains kept."""
        return replace(self, name=f"{self.name}-pd",
                       axes={a: self.axes[a].without_absorbers() for a in AXES})

    def with_axes(self, axes: Mapping[str, AxisLoop], **changes) -> Design:
        """A copy with new axis loops (and other fields, e.g. ``tuning=``)."""
        return replace(self, axes={a: axes[a] for a in AXES}, **changes)


# --------------------------------------------------------------------------- presets

#: Eq. 22 natural frequencies (rad/s) and damping ratios, used in both scenarios.
_PAPER_NATURAL = {
    "x": (5.0, 0.1), "y": (5.0, 0.1), "z": (10.0, 0.5),
    "phi": (30.0, 0.1), "theta": (50.0, 0.1), "psi": (40.0, 0.5),
}
#: Absorber frequencies (rad/s): Section 4.1 (scenario 1) and, tuned at the
#: disturbance frequencies of Section 4.2.2, scenario 2.
_PAPER_ABSORBER_OMEGA = {
    1: {"x": 5.0, "y": 5.0, "z": 20.0, "phi": 100.0, "theta": 80.0, "psi": 30.0},
    2: {"x": 5.0, "y": 5.0, "z": 10.0, "phi": 30.0, "theta": 50.0, "psi": 40.0},
}


def paper_design(scenario: int = 1) -> Design:
    """The paper's design: Table 1 vehicle, Eq. 22 gains, m_a = m/2 (J/2 on angles).

    Parameters
    ----------
    scenario : {1, 2}
        Which scenario's absorber frequencies to use (Sections 4.1 and 4.2).
    """
    if scenario not in _PAPER_ABSORBER_OMEGA:
        raise ConfigError("scenario", f"must be 1 or 2, got {scenario!r}")
    vehicle = Vehicle()
    axes = {}
    for axis in AXES:
        omega_n, zeta = _PAPER_NATURAL[axis]
        absorber = Absorber(omega=_PAPER_ABSORBER_OMEGA[scenario][axis],
                            mass=vehicle.axis_inertia(axis) / 2.0)
        axes[axis] = AxisLoop.from_natural(omega_n, zeta, (absorber,))
    name = "paper" if scenario == 1 else "paper-2"
    return Design(name=name, vehicle=vehicle, axes=axes)


#: Built-in designs by name.
PRESETS = {"paper": lambda: paper_design(1), "paper-2": lambda: paper_design(2)}
