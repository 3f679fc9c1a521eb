"""The :class:`Design` value, its TOML form and its validation.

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
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import tomli_w

__all__ = [
    "ANGLE_AXES",
    "AXES",
    "FREQUENCY_MAX",
    "FREQUENCY_MIN",
    "POSITION_AXES",
    "PRESETS",
    "TUNING_METHODS",
    "Absorber",
    "AxisLoop",
    "ConfigError",
    "ControllerSettings",
    "Design",
    "Vehicle",
    "design_from_dict",
    "design_to_dict",
    "design_to_toml",
    "frequency_limits",
    "load_config",
    "load_design",
    "paper_design",
    "reject_unknown_keys",
    "resolve_design",
    "validate_design",
]

#: Axis names in the order used everywhere (arrays, reports, C structs).
AXES: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi")
POSITION_AXES: tuple[str, ...] = AXES[:3]
ANGLE_AXES: tuple[str, ...] = AXES[3:]

#: Tuning methods of :func:`vdva_design.tuning.tune` (the ``[tuning] method`` of a config).
TUNING_METHODS = ("paper", "place", "optimal")

#: Top-level TOML tables that belong to other stages and are passed through.
_PASS_THROUGH = ("scenarios", "build", "tuning")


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
    """

    mass: float = 0.98
    inertia: tuple[float, float, float] = (0.012450, 0.012450, 0.024752)
    arm_length: float = 0.25
    g: float = 9.81
    rotor_inertia: float = 0.0
    rotor_speed: float = 0.0
    drag_coefficient: float = 0.016
    max_rotor_force: float = math.inf

    def axis_inertia(self, axis: str) -> float:
        """The m or J that multiplies ë on ``axis`` (kg or kg·m²)."""
        if axis in POSITION_AXES:
            return self.mass
        return self.inertia[ANGLE_AXES.index(axis)]


@dataclass(frozen=True)
class Absorber:
    """One virtual dynamic vibration absorber (Eq. 8/14).

    Attributes
    ----------
    omega : float
        Tuning frequency Ω = √(k_a/m_a), rad/s (Eq. 6).
    mass : float
        Virtual mass m_a: kg on x, y, z; kg·m² on φ, θ, ψ.
    """

    omega: float
    mass: float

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
    """

    rate: float = 1000.0
    precision: str = "double"
    attitude_reference: str = "filter"
    filter_omega: float = 150.0
    filter_zeta: float = 1.0
    tilt_limit: float = 1.2
    max_thrust: float = 40.0
    max_torque: tuple[float, float, float] = (5.0, 5.0, 5.0)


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


# --------------------------------------------------------------------------- validation

#: Ranges of :func:`validate_design` (SI units; see its docstring for the reasons).
MASS_RANGE = (1e-3, 1e4)                 # kg
INERTIA_RANGE = (1e-9, 1e3)              # kg·m²
ARM_RANGE = (1e-3, 100.0)                # m
G_RANGE = (1e-2, 100.0)                  # m/s²
ROTOR_SPEED_MAX = 1e5                    # rad/s
DRAG_RANGE = (1e-6, 10.0)                # m
FORCE_MAX = 1e7                          # N
TORQUE_RANGE = (1e-9, 1e6)               # N·m
RATE_RANGE = (1.0, 1e6)                  # Hz
FREQUENCY_MIN = 1e-3                     # rad/s: slowest meaningful loop or absorber frequency
FREQUENCY_MAX = 1e5                      # rad/s (16 kHz): fastest loop, absorber or filter frequency
LOOP_FREQUENCY_FACTOR = 10.0             # loop frequencies ≤ this × the sampling frequency 2π·rate
FILTER_ZETA_RANGE = (1e-2, 100.0)
TILT_RANGE = (1e-2, 1.5)                 # rad
ABSORBER_MASS_RATIO = (1e-12, 1e6)       # m_a / M (the tuner may make an absorber vanish)
ABSORBER_SEPARATION = 1e-3               # smallest relative gap between two Ω of one axis
MAX_ABSORBERS = 4                        # per axis (the symbolic loop of N = 6 takes minutes)


def frequency_limits(rate: float) -> tuple[float, float]:
    """(largest loop frequency, bound on absorber and filter frequencies), rad/s, at ``rate`` Hz.

    Loop frequencies (√(β0/M), β1/M, √(k_a/M)) may reach ten times the sampling
    frequency 2π·rate (the checks then flag the sampled loop); absorber and filter
    frequencies must stay below Nyquist, π·rate. Both are capped at
    :data:`FREQUENCY_MAX`.

    >>> [round(w, 1) for w in frequency_limits(1000.0)]
    [62831.9, 3141.6]
    """
    return (min(LOOP_FREQUENCY_FACTOR * 2.0 * math.pi * rate, FREQUENCY_MAX),
            min(math.pi * rate, FREQUENCY_MAX))


def _check_number(name: str, value: Any, *, low: float | None = 0.0, strict: bool = True,
                  high: float | None = None, unit: str = "", allow_inf: bool = False,
                  high_strict: bool = True) -> float:
    """Check ``value`` is a finite real in the stated range; return it as float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(name, f"must be a number{unit and ' in ' + unit}, got {value!r}")
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not (allow_inf and value > 0)):
        raise ConfigError(name, f"must be finite, got {value!r}")
    if allow_inf and math.isinf(value):
        return value
    u = unit and " " + unit
    if low is not None and (value <= low if strict else value < low):
        op = ">" if strict else "≥"
        raise ConfigError(name, f"must be {op} {low:g}{u}, got {value:g}")
    if high is not None and (value >= high if high_strict else value > high):
        op = "<" if high_strict else "≤"
        raise ConfigError(name, f"must be {op} {high:g}{u}, got {value:g}")
    return value


def _check_range(name: str, value: Any, bounds: tuple[float, float], unit: str = "") -> float:
    """Check ``bounds[0] ≤ value ≤ bounds[1]``; the message states the range and unit."""
    value = _check_number(name, value, low=None, unit=unit)
    low, high = bounds
    if not low <= value <= high:
        raise ConfigError(name, f"must be in {low:g}..{high:g}{unit and ' ' + unit}, got {value:g}")
    return value


def _check_frequency(name: str, what: str, omega: float, high: float, why: str) -> None:
    """Check a loop's characteristic frequency ``omega`` (rad/s) is in FREQUENCY_MIN..high."""
    if not FREQUENCY_MIN <= omega <= high:
        raise ConfigError(name, f"gives {what} = {omega:g} rad/s; it must be in "
                          f"{FREQUENCY_MIN:g}..{high:g} rad/s ({why})")


def validate_design(design: Design) -> Design:
    """Check every field of ``design``; raise :class:`ConfigError` naming the first bad one.

    Every number must be finite and in a range a control engineer finds
    meaningful, so that no later stage overflows, divides by zero or runs for
    ever. M is the axis' m (kg) or J (kg·m²); ω_s = 2π·rate is the sampling
    frequency (rad/s).

    ================================  ===============================  ==========================
    field                             allowed                          why
    ================================  ===============================  ==========================
    vehicle.mass                      1e-3 .. 1e4 kg                   1 g micro drone .. 10 t
    vehicle.inertia (each)            1e-9 .. 1e3 kg·m²                pico drone .. heavy lift
    vehicle.arm_length                1e-3 .. 100 m
    vehicle.g                         1e-2 .. 100 m/s²                 comets .. beyond Jupiter
    vehicle.rotor_inertia             0 .. J_z kg·m²                   the rotors are part of J_z
    vehicle.rotor_speed               |Ω_n| ≤ 1e5 rad/s                ~1e6 rpm
    vehicle.drag_coefficient          1e-6 .. 10 m
    vehicle.max_rotor_force           4·F > m·g .. 1e7 N, or inf       four rotors lift the weight
    controller.rate                   1 .. 1e6 Hz
    controller.precision              "float" or "double"
    controller.attitude_reference     "filter" or "none"
    controller.filter_omega           1e-3 rad/s .. < min(π·rate, 1e5)  below Nyquist
    controller.filter_zeta            1e-2 .. 100
    controller.tilt_limit             1e-2 .. 1.5 rad                  keeps cos φ cos θ ≥ 0.005
    controller.max_thrust             > m·g .. 1e7 N                   hover must be possible
    controller.max_torque (each)      1e-9 .. 1e6 N·m
    axes.A.beta0                      √(β0/M) in 1e-3 .. ω_max rad/s   ω_max = min(10·ω_s, 1e5):
    axes.A.beta1                      β1/M in 1e-3 .. ω_max rad/s      a decade above sampling
    axes.A.absorbers                  at most 4 per axis               symbolic proofs stay fast
    axes.A.absorbers[k].omega         1e-3 .. < min(π·rate, 1e5) rad/s below Nyquist; distinct
                                                                       by ≥ 0.1 % on one axis
    axes.A.absorbers[k].mass          1e-12·M .. 1e6·M, and            (LaSalle needs distinct Ω)
                                      √(k_a/M) ≤ ω_max, k_a = m_a·Ω²
    ================================  ===============================  ==========================

    With every frequency ≤ 1e5 rad/s every product the later stages form (M·ω²,
    β0·Ω², the coefficients of Eq. 17 with four absorbers) stays far from
    overflow, and the time grids of the effort estimate (steps ∝ fastest/slowest
    frequency) stay affordable.

    Returns
    -------
    Design
        The same design, for chaining.

    Examples
    --------
    >>> from dataclasses import replace
    >>> d = paper_design()
    >>> validate_design(replace(d, vehicle=replace(d.vehicle, mass=1e308)))
    Traceback (most recent call last):
    ...
    vdva_design.config.ConfigError: vehicle.mass: must be in 0.001..10000 kg, got 1e+308
    """
    v = design.vehicle
    mass = _check_range("vehicle.mass", v.mass, MASS_RANGE, "kg")
    if not isinstance(v.inertia, tuple | list) or len(v.inertia) != 3:
        raise ConfigError("vehicle.inertia", "must be three numbers [Jx, Jy, Jz] in kg·m²")
    for name, j in zip(("Jx", "Jy", "Jz"), v.inertia, strict=True):
        _check_range(f"vehicle.inertia.{name}", j, INERTIA_RANGE, "kg·m²")
    _check_range("vehicle.arm_length", v.arm_length, ARM_RANGE, "m")
    g = _check_range("vehicle.g", v.g, G_RANGE, "m/s²")
    weight = mass * g
    jr = _check_number("vehicle.rotor_inertia", v.rotor_inertia, strict=False, unit="kg·m²")
    if jr > v.inertia[2]:
        raise ConfigError("vehicle.rotor_inertia", f"must be ≤ J_z = {v.inertia[2]:g} kg·m² "
                          f"(the rotors are part of the vehicle), got {jr:g}")
    _check_range("vehicle.rotor_speed", v.rotor_speed, (-ROTOR_SPEED_MAX, ROTOR_SPEED_MAX), "rad/s")
    _check_range("vehicle.drag_coefficient", v.drag_coefficient, DRAG_RANGE, "m")
    f_max = _check_number("vehicle.max_rotor_force", v.max_rotor_force, high=FORCE_MAX,
                          high_strict=False, unit="N", allow_inf=True)
    if 4.0 * f_max <= weight:
        raise ConfigError("vehicle.max_rotor_force", f"four rotors must lift the weight "
                          f"m·g = {weight:g} N: needs > {weight / 4.0:g} N, got {f_max:g}")

    c = design.controller
    rate = _check_range("controller.rate", c.rate, RATE_RANGE, "Hz")
    if c.precision not in ("float", "double"):
        raise ConfigError("controller.precision", f"must be 'float' or 'double', got {c.precision!r}")
    if c.attitude_reference not in ("filter", "none"):
        raise ConfigError("controller.attitude_reference",
                          f"must be 'filter' or 'none', got {c.attitude_reference!r}")
    omega_max, nyquist = frequency_limits(rate)
    _check_number("controller.filter_omega", c.filter_omega, low=FREQUENCY_MIN, strict=False,
                  high=nyquist, unit="rad/s")
    _check_range("controller.filter_zeta", c.filter_zeta, FILTER_ZETA_RANGE)
    _check_range("controller.tilt_limit", c.tilt_limit, TILT_RANGE, "rad")
    thrust = _check_number("controller.max_thrust", c.max_thrust, high=FORCE_MAX,
                           high_strict=False, unit="N")
    if thrust <= weight:
        raise ConfigError("controller.max_thrust", f"must exceed the weight m·g = {weight:g} N "
                          f"(the vehicle cannot hover otherwise), got {thrust:g}")
    if not isinstance(c.max_torque, tuple | list) or len(c.max_torque) != 3:
        raise ConfigError("controller.max_torque", "must be three numbers [phi, theta, psi] in N·m")
    for name, lim in zip(ANGLE_AXES, c.max_torque, strict=True):
        _check_range(f"controller.max_torque.{name}", lim, TORQUE_RANGE, "N·m")

    if not isinstance(design.axes, Mapping):
        raise ConfigError("axes", "must be a table of axes")
    missing = [a for a in AXES if a not in design.axes]
    if missing:
        raise ConfigError(f"axes.{missing[0]}", "is missing: every axis x, y, z, phi, theta, psi needs gains")
    extra = sorted(map(str, set(design.axes) - set(AXES)))
    if extra:
        raise ConfigError(f"axes.{extra[0]}", f"unknown axis; allowed: {', '.join(AXES)}")
    band = (f"up to {LOOP_FREQUENCY_FACTOR:g}× the sampling frequency 2π·{rate:g} Hz and "
            f"{FREQUENCY_MAX:g} rad/s")
    for axis in AXES:
        _validate_axis(axis, design.axes[axis], design.vehicle.axis_inertia(axis),
                       nyquist, omega_max, band)
    return design


def _validate_axis(axis: str, loop: AxisLoop, M: float, nyquist: float, omega_max: float,
                   band: str) -> None:
    """The ranges of :func:`validate_design` for one axis' gains and absorbers."""
    position = axis in POSITION_AXES
    unit0 = "N/m" if position else "N·m/rad"
    sym = "M" if position else "J"
    beta0 = _check_number(f"axes.{axis}.beta0", loop.beta0, unit=unit0)
    beta1 = _check_number(f"axes.{axis}.beta1", loop.beta1, unit=unit0.replace("/", "·s/"))
    _check_frequency(f"axes.{axis}.beta0", f"√(β0/{sym})", math.sqrt(beta0 / M), omega_max, band)
    _check_frequency(f"axes.{axis}.beta1", f"β1/{sym}", beta1 / M, omega_max, band)
    if not isinstance(loop.absorbers, tuple | list):
        raise ConfigError(f"axes.{axis}.absorbers", "must be a list of {omega, mass} tables")
    if len(loop.absorbers) > MAX_ABSORBERS:
        raise ConfigError(f"axes.{axis}.absorbers", f"at most {MAX_ABSORBERS} absorbers per axis, "
                          f"got {len(loop.absorbers)}")
    seen: list[float] = []
    lo, hi = (r * M for r in ABSORBER_MASS_RATIO)
    for k, ab in enumerate(loop.absorbers):
        where = f"axes.{axis}.absorbers[{k}]"
        if not isinstance(ab, Absorber):
            raise ConfigError(where, "must be a table {omega, mass}")
        omega = _check_number(f"{where}.omega", ab.omega, high=nyquist, unit="rad/s")
        if omega < FREQUENCY_MIN:
            raise ConfigError(f"{where}.omega", f"must be ≥ {FREQUENCY_MIN:g} rad/s, got {omega:g}")
        mass = _check_number(f"{where}.mass", ab.mass, unit="kg" if position else "kg·m²")
        if not lo <= mass <= hi:
            raise ConfigError(f"{where}.mass", f"must be in {lo:.4g}..{hi:.4g} "
                              f"{'kg' if position else 'kg·m²'} (1e-12..1e6 × {sym} = {M:g}), "
                              f"got {mass:g}")
        ka_frequency = omega * math.sqrt(mass / M)
        if ka_frequency > omega_max:
            raise ConfigError(f"{where}.mass", f"gives √(k_a/{sym}) = Ω·√(m_a/{sym}) = "
                              f"{ka_frequency:g} rad/s; it must be ≤ {omega_max:g} rad/s ({band})")
        close = [o for o in seen if abs(omega - o) < ABSORBER_SEPARATION * max(omega, o)]
        if close:
            raise ConfigError(f"{where}.omega",
                              f"duplicates another absorber at {close[0]:g} rad/s on axis {axis}: "
                              "absorber frequencies on one axis must be distinct (by ≥ "
                              f"{100 * ABSORBER_SEPARATION:g} %)")
        seen.append(omega)


# --------------------------------------------------------------------------- TOML

_VEHICLE_KEYS = set(Vehicle.__dataclass_fields__)
_CONTROLLER_KEYS = set(ControllerSettings.__dataclass_fields__)


def _table(data: Any, name: str) -> dict:
    if not isinstance(data, dict):
        raise ConfigError(name, f"must be a table, got {type(data).__name__}")
    return data


def reject_unknown_keys(table: Mapping, allowed, where: str = "") -> None:
    """Raise :class:`ConfigError` ``WHERE.KEY: unknown key; allowed: …`` for a key not in ``allowed``.

    Examples
    --------
    >>> reject_unknown_keys({"mass": 1.0, "masss": 2.0}, {"mass"}, "vehicle")
    Traceback (most recent call last):
    ...
    vdva_design.config.ConfigError: vehicle.masss: unknown key; allowed: mass
    """
    for key in table:
        if key not in allowed:
            raise ConfigError(f"{where}.{key}" if where else str(key),
                              f"unknown key; allowed: {', '.join(sorted(allowed))}")


def _merge_table(base_obj, data: Mapping, name: str, allowed, triples: Mapping[str, str]):
    """``base_obj`` with the fields of table ``data[name]``; ``triples`` are 3-number lists."""
    kwargs = dict(_table(data.get(name, {}), name))
    reject_unknown_keys(kwargs, allowed, name)
    for key, what in triples.items():
        if key in kwargs:
            value = kwargs[key]
            if not isinstance(value, list) or len(value) != 3:
                raise ConfigError(f"{name}.{key}", f"must be three numbers {what}")
            kwargs[key] = tuple(value)
    return replace(base_obj, **kwargs)


def _axis_from_dict(axis: str, data: dict, *, placeholder: AxisLoop, M: float, method: str,
                    placeholders: set[str]) -> AxisLoop:
    """The :class:`AxisLoop` of table ``[axes.AXIS]``.

    With ``method`` ``"place"`` or ``"optimal"`` the tuner chooses β0, β1 and every
    m_a, so they may be omitted: the gains of ``placeholder`` and m_a = M/2 stand in
    (their field names are added to ``placeholders``). With ``"paper"`` they are
    required.
    """
    where = f"axes.{axis}"
    reject_unknown_keys(data, {"beta0", "beta1", "omega_n", "zeta", "absorbers"}, where)
    chosen = method in ("place", "optimal")
    why = (f"required with [tuning] method = {method!r}; 'place' and 'optimal' choose it")
    has_beta = "beta0" in data or "beta1" in data
    has_natural = "omega_n" in data or "zeta" in data
    if has_beta and has_natural:
        raise ConfigError(where, "give either beta0 and beta1, or omega_n and zeta, not both")
    absorbers_raw = data.get("absorbers", [])
    if not isinstance(absorbers_raw, list):
        raise ConfigError(f"{where}.absorbers", "must be a list of {omega, mass} tables")
    if len(absorbers_raw) > MAX_ABSORBERS:
        raise ConfigError(f"{where}.absorbers", f"at most {MAX_ABSORBERS} absorbers per axis, "
                          f"got {len(absorbers_raw)}")
    absorbers = []
    for k, ab in enumerate(absorbers_raw):
        at = f"{where}.absorbers[{k}]"
        ab = _table(ab, at)
        reject_unknown_keys(ab, {"omega", "mass"}, at)
        if "omega" not in ab:
            raise ConfigError(f"{at}.omega", "is required")
        if "mass" not in ab and not chosen:
            raise ConfigError(f"{at}.mass", f"is {why}")
        omega = _check_number(f"{at}.omega", ab["omega"], low=None, unit="rad/s")
        if "mass" in ab:
            mass = _check_number(f"{at}.mass", ab["mass"], low=None)
        else:
            mass = M / 2.0
            placeholders.add(f"{at}.mass")
        absorbers.append(Absorber(omega=omega, mass=mass))
    if has_natural:
        for key in ("omega_n", "zeta"):
            if key not in data:
                raise ConfigError(f"{where}.{key}", "is required with " +
                                  ("zeta" if key == "omega_n" else "omega_n"))
        # Eq. 22 is raw (β0 = ω_n², not M·ω_n²): the ranges only keep the squares finite;
        # validate_design bounds the loop frequencies √(β0/M), β1/M.
        omega_n = _check_number(f"{where}.omega_n", data["omega_n"], high=1e8, high_strict=False,
                                unit="rad/s")
        zeta = _check_number(f"{where}.zeta", data["zeta"], high=1e3, high_strict=False)
        return AxisLoop.from_natural(omega_n, zeta, absorbers)
    if not has_beta and chosen:
        placeholders.update({f"{where}.beta0", f"{where}.beta1"})
        return AxisLoop(beta0=placeholder.beta0, beta1=placeholder.beta1,
                        absorbers=tuple(absorbers))
    for key, other in (("beta0", "beta1"), ("beta1", "beta0")):
        if key not in data:
            if other in data:
                raise ConfigError(f"{where}.{key}", f"is required with {other}")
            raise ConfigError(f"{where}.{key}", f"is {why} (or give omega_n and zeta)")
    return AxisLoop(beta0=_check_number(f"{where}.beta0", data["beta0"], low=None),
                    beta1=_check_number(f"{where}.beta1", data["beta1"], low=None),
                    absorbers=tuple(absorbers))


def design_from_dict(data: Mapping[str, Any], *, base: Design | None = None,
                     method: str | None = None) -> Design:
    """Build and validate a :class:`Design` from a parsed TOML mapping.

    Missing vehicle and controller fields, and missing axes, default to ``base``
    (the paper's design when not given); unknown keys are errors. The tables
    ``scenarios`` and ``build`` belong to other stages and are ignored; of
    ``tuning`` only ``method`` is read here (the rest is
    :func:`vdva_design.tuning_config.tuning_options`).

    When ``[tuning] method`` is ``"place"`` or ``"optimal"`` the tuner chooses β0,
    β1 and every absorber mass, so an ``[axes.NAME]`` table may give only
    ``absorbers = [{omega = …}, …]``: the design then holds placeholders, which
    the tuner overwrites: ``base``'s gains scaled by M/M_base (the same loop
    frequencies β0/M, β1/M on this vehicle; ``base``'s gains themselves on the
    paper's vehicle) and m_a = M/2. Axes not given at all get ``base``'s loop,
    scaled likewise. With ``"paper"`` (the default) gains and masses are
    required, and axes not given keep ``base``'s gains as they are (Eq. 22).

    Examples
    --------
    >>> d = design_from_dict({"tuning": {"method": "optimal"},
    ...                       "axes": {"x": {"absorbers": [{"omega": 3.0}]}}})
    >>> d.axes["x"].beta0, d.axes["x"].absorbers[0].mass       # placeholders
    (25.0, 0.49)
    """
    base = base or paper_design()
    data = _table(data, "CONFIG")
    reject_unknown_keys(data, {"name", "preset", "vehicle", "controller", "axes", *_PASS_THROUGH})
    if "preset" in data:
        preset = data["preset"]
        if not isinstance(preset, str) or preset not in PRESETS:
            raise ConfigError("preset", f"unknown preset {preset!r}; allowed: {', '.join(PRESETS)}")
        base = PRESETS[preset]()
    name = data.get("name", base.name)
    if not isinstance(name, str) or not 0 < len(name) <= 200:
        raise ConfigError("name", f"must be a string of 1..200 characters, got {name!r}")
    tuning = _table(data.get("tuning", {}), "tuning")
    where = "tuning.method" if method is None else "--method"
    method = tuning.get("method", base.tuning) if method is None else method
    if not isinstance(method, str) or method not in TUNING_METHODS:
        raise ConfigError(where, f"unknown method {method!r}; allowed: {', '.join(TUNING_METHODS)}")
    vehicle = _merge_table(base.vehicle, data, "vehicle", _VEHICLE_KEYS,
                           {"inertia": "[Jx, Jy, Jz] in kg·m²"})
    controller = _merge_table(base.controller, data, "controller", _CONTROLLER_KEYS,
                              {"max_torque": "[phi, theta, psi] in N·m"})
    axes_raw = _table(data.get("axes", {}), "axes")
    reject_unknown_keys(axes_raw, set(AXES), "axes")
    placeholders: set[str] = set()
    axes = {}
    for a in AXES:
        M = _axis_inertia_or_nan(vehicle, a)
        placeholder = base.axes[a]
        if method in ("place", "optimal"):
            # the tuner overwrites these: keep base's loop frequencies on this vehicle
            placeholder = _scaled(placeholder, M / base.vehicle.axis_inertia(a))
        if a in axes_raw:
            axes[a] = _axis_from_dict(a, _table(axes_raw[a], f"axes.{a}"), placeholder=placeholder,
                                      M=M, method=method, placeholders=placeholders)
        else:
            axes[a] = placeholder
            placeholders.add(f"axes.{a}")
    design = Design(name=name, vehicle=vehicle, axes=axes, controller=controller, tuning=method)
    try:
        return validate_design(design)
    except ConfigError as exc:
        if not any(exc.field == p or exc.field.startswith((p + ".", p + "["))
                   for p in placeholders):
            raise
        table = ".".join(exc.field.split(".")[:2]).split("[")[0]
        raise ConfigError(exc.field, f"{exc.message} (this config does not set it; the value "
                          f"is the {base.name!r} design's: set it in [{table}])") from None


def _scaled(loop: AxisLoop, ratio: float) -> AxisLoop:
    """``loop`` with β0, β1 and every m_a times ``ratio`` (same poles on M·ratio)."""
    return AxisLoop(beta0=loop.beta0 * ratio, beta1=loop.beta1 * ratio,
                    absorbers=tuple(replace(a, mass=a.mass * ratio) for a in loop.absorbers))


def _axis_inertia_or_nan(vehicle: Vehicle, axis: str) -> float:
    """M of ``axis`` as a float, NaN when the vehicle is invalid (validation then names it)."""
    try:
        M = float(vehicle.axis_inertia(axis))
    except (TypeError, ValueError, IndexError):
        return math.nan
    return M


def design_to_dict(design: Design) -> dict[str, Any]:
    """The TOML-ready mapping of ``design`` (gains as β0, β1; a valid CONFIG)."""
    v = design.vehicle
    vehicle = {
        "mass": v.mass, "inertia": list(v.inertia), "arm_length": v.arm_length, "g": v.g,
        "rotor_inertia": v.rotor_inertia, "rotor_speed": v.rotor_speed,
        "drag_coefficient": v.drag_coefficient,
    }
    if math.isfinite(v.max_rotor_force):
        vehicle["max_rotor_force"] = v.max_rotor_force
    c = design.controller
    controller = {k: getattr(c, k) for k in ControllerSettings.__dataclass_fields__}
    controller["max_torque"] = list(c.max_torque)
    axes = {}
    for a in AXES:
        loop = design.axes[a]
        axes[a] = {"beta0": loop.beta0, "beta1": loop.beta1,
                   "absorbers": [{"omega": ab.omega, "mass": ab.mass} for ab in loop.absorbers]}
    return {"name": design.name, "tuning": {"method": design.tuning}, "vehicle": vehicle,
            "controller": controller, "axes": axes}


def design_to_toml(design: Design) -> str:
    """The design as TOML text that :func:`load_design` reads back to an equal design."""
    return tomli_w.dumps(design_to_dict(design))


def load_config(path: str | Path) -> dict[str, Any]:
    """Parse a TOML config file; a syntax error is a :class:`ConfigError` on the file."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError("CONFIG", f"no such file or preset: {str(path)!r} "
                          f"(presets: {', '.join(PRESETS)})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), f"not valid TOML: {exc}") from None


def load_design(path: str | Path) -> Design:
    """Read and validate a design from a TOML file."""
    return design_from_dict(load_config(path))


def resolve_design(spec: str | Path | None, *, method: str | None = None) -> tuple[Design, dict[str, Any]]:
    """A design from a CONFIG argument: ``None`` (the paper's), a preset name, or a TOML path.

    ``method`` overrides the config's ``[tuning] method`` (``vdva design --method``), also
    for which gains the config must give (none with ``place`` or ``optimal``).

    Returns
    -------
    design : Design
    raw : dict
        The parsed TOML (empty for a preset), for the stages that read their own tables.
    """
    if spec is None:
        return validate_design(paper_design()), {}
    if str(spec) in PRESETS and not Path(spec).is_file():
        return validate_design(PRESETS[str(spec)]()), {}
    raw = load_config(spec)
    return design_from_dict(raw, method=method), raw
