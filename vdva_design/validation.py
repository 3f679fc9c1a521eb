"""Validation of a :class:`~vdva_design.design.Design`: every field in its physical range.

The ranges and units are the CONFIG schema's (:mod:`vdva_design.config_schema`), read by
one checker, :func:`check_value`; an out-of-range field raises
:class:`~vdva_design.design.ConfigError` naming the field and the allowed range. The
constraints between fields (the weight against the thrust, the loop frequencies against
the rate, distinct absorbers) are :func:`validate_design`'s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

# FREQUENCY_MIN/MAX (rad/s) are the schema's; later stages still import them from here
from vdva_design.config_schema.keys import FREQUENCY_MAX, FREQUENCY_MIN
from vdva_design.config_schema.schema import schema_key
from vdva_design.design import (
    ANGLE_AXES,
    AXES,
    POSITION_AXES,
    STIFFNESS_LAWS,
    Absorber,
    AxisLoop,
    ConfigError,
    Design,
    EstimatorSettings,
)

__all__ = [
    "ADAPTIVE_NYQUIST_FRACTION",
    "AMPLITUDE_MIN",
    "ATTITUDE_MODELS",
    "HARMONIC_MAX",
    "MAX_ABSORBERS",
    "adaptive_frequency_limit",
    "check_value",
    "frequency_limits",
    "validate_design",
    "validate_estimator_settings",
]


# --------------------------------------------------------------------------- validation

#: The smallest ``estimator.amplitude_min``, N or N·m (its square stays a normal float).
AMPLITUDE_MIN = schema_key("axes.AXIS.absorbers[].estimator.amplitude_min").low
#: Allowed ``controller.attitude_model`` values: which rotational dynamics Eq. 13's torques
#: invert (``"paper"``: Eq. 3's rows; ``"rigid-body"``: the exact rigid body, model.attitude_law).
ATTITUDE_MODELS = schema_key("controller.attitude_model").choices
#: Largest harmonic k of a rotor absorber.
HARMONIC_MAX = schema_key("axes.AXIS.absorbers[].harmonic").high
#: Most absorbers per axis (the symbolic loop of N = 6 takes minutes).
MAX_ABSORBERS = schema_key("axes.AXIS.absorbers").max_items
LOOP_FREQUENCY_FACTOR = 10.0             # loop frequencies ≤ this × the sampling frequency 2π·rate
ABSORBER_MASS_RATIO = (1e-12, 1e6)       # m_a / M (the tuner may make an absorber vanish)
ABSORBER_SEPARATION = 1e-3               # smallest relative gap between two Ω of one axis
#: A moving absorber's omega_max ≤ this × Nyquist (π·rate): at least four samples per period
#: of the disturbance it follows, so cos Ω_kT stays ≥ 0 away from −1, where the discrete
#: resonator's pole pair would merge and a small error in the rotor speed would move the
#: notch most (dΩ/d cos ΩT = −1/(T sin ΩT)).
ADAPTIVE_NYQUIST_FRACTION = 0.5
_ESTIMATOR = "axes.AXIS.absorbers[].estimator"     # the schema's path of an estimator table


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


def adaptive_frequency_limit(rate: float) -> float:
    """The largest ``omega_max`` (rad/s) of a moving absorber at ``rate`` Hz: half of Nyquist.

    >>> round(adaptive_frequency_limit(1000.0), 1)
    1570.8
    """
    return ADAPTIVE_NYQUIST_FRACTION * frequency_limits(rate)[1]


def check_value(path: str, value: Any, *, low: float | None = None, high: float | None = None,
                ranged: bool = True, key: str | None = None) -> Any:
    """Check ``value`` of the CONFIG key at the concrete ``path`` against the schema; return it.

    The type, the unit and the range are the key's
    (:func:`~vdva_design.config_schema.schema.schema_key`); ``low`` or ``high`` replace a bound
    that depends on other keys (Nyquist at the controller's rate), keeping whether it is
    included. A string key is checked against its choices. ``ranged=False`` checks only that
    a number is finite (the caller states the range). ``key``: the schema's path of the key
    when the message names the field otherwise.

    Messages: ``must be in LOW..HIGH UNIT`` when both bounds are included, else the bound that
    fails (``must be > 0``, ``must be < 3141.59 rad/s``), ``must be finite``, ``must be a
    number in UNIT``; a choice: ``must be one of 'a', 'b'``.

    Raises
    ------
    ConfigError
        Naming ``path``.

    Examples
    --------
    >>> check_value("vehicle.mass", -1)
    Traceback (most recent call last):
    ...
    vdva_design.design.ConfigError: vehicle.mass: must be in 0.001..10000 kg, got -1
    >>> check_value("axes.phi.absorbers[0].omega", 4000.0, high=3141.59)
    Traceback (most recent call last):
    ...
    vdva_design.design.ConfigError: axes.phi.absorbers[0].omega: must be < 3141.59 rad/s, got 4000
    >>> check_value("controller.precision", "half")
    Traceback (most recent call last):
    ...
    vdva_design.design.ConfigError: controller.precision: must be one of 'float', 'double', got 'half'
    """
    k = schema_key(path if key is None else key)
    if k.choices:
        if not isinstance(value, str) or value not in k.choices:
            allowed = ", ".join(repr(c) for c in k.choices)
            raise ConfigError(path, f"must be one of {allowed}, got {value!r}")
        return value
    unit = k.unit_at(path)
    if not ranged:
        return _check_number(path, value, low=None, unit=unit)
    return _check_number(path, value, low=k.low if low is None else low, strict=k.low_open,
                         high=k.high if high is None else high, high_strict=k.high_open,
                         unit=unit, allow_inf=k.inf_ok)


def _check_number(name: str, value: Any, *, low: float | None = 0.0, strict: bool = True,
                  high: float | None = None, unit: str = "", allow_inf: bool = False,
                  high_strict: bool = True) -> float:
    """Check ``value`` is a finite real in the stated range (``strict``: the bound excluded);
    return it as float. Both bounds included: ``must be in LOW..HIGH``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(name, f"must be a number{unit and ' in ' + unit}, got {value!r}")
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not (allow_inf and value > 0)):
        raise ConfigError(name, f"must be finite, got {value!r}")
    if allow_inf and math.isinf(value):
        return value
    u = unit and " " + unit
    if low is not None and high is not None and not strict and not high_strict:
        if not low <= value <= high:
            raise ConfigError(name, f"must be in {low:g}..{high:g}{u}, got {value:g}")
        return value
    if low is not None and (value <= low if strict else value < low):
        op = ">" if strict else "≥"
        raise ConfigError(name, f"must be {op} {low:g}{u}, got {value:g}")
    if high is not None and (value >= high if high_strict else value > high):
        op = "<" if high_strict else "≤"
        raise ConfigError(name, f"must be {op} {high:g}{u}, got {value:g}")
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
    frequency (rad/s). Each key's own range and unit are its declaration in the CONFIG
    schema (:mod:`vdva_design.config_schema`, ``docs/config.md``), checked by
    :func:`check_value`; this table adds the reasons and the limits between fields.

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
    vehicle.motor_time_constant       0 .. 1 s (0: not stated)         ESCs 5–100 ms; 1 s is no rotor
    controller.rate                   1 .. 1e6 Hz
    controller.precision              "float" or "double"
    controller.attitude_reference     "filter" or "none"
    controller.filter_omega           1e-3 rad/s .. < min(π·rate, 1e5)  below Nyquist
    controller.filter_zeta            1e-2 .. 100
    controller.tilt_limit             1e-2 .. 1.5 rad                  keeps cos φ cos θ ≥ 0.005
    controller.max_thrust             > m·g .. 1e7 N                   hover must be possible
    controller.max_torque (each)      1e-9 .. 1e6 N·m
    controller.attitude_model         "paper" or "rigid-body"          ATTITUDE_MODELS
    axes.A.beta0                      √(β0/M) in 1e-3 .. ω_max rad/s   ω_max = min(10·ω_s, 1e5):
    axes.A.beta1                      β1/M in 1e-3 .. ω_max rad/s      a decade above sampling
    axes.A.absorbers                  at most 4 per axis               symbolic proofs stay fast
    axes.A.absorbers[k].omega         1e-3 .. < min(π·rate, 1e5) rad/s below Nyquist; distinct
                                                                       by ≥ 0.1 % on one axis
    axes.A.absorbers[k].mass          1e-12·M .. 1e6·M, and            (LaSalle needs distinct Ω)
                                      √(k_a/M) ≤ ω_max, k_a = m_a·Ω²
    axes.A.absorbers[k].source        "fixed", "rotor" or "estimate"   ABSORBER_SOURCES
    axes.A.absorbers[k].harmonic      rotor: 0 < k ≤ 64; else unset    imbalance 1×, blade pass 2×
    axes.A.absorbers[k].omega_min,    moving: 1e-3 ≤ min ≤ Ω ≤ max ≤   ≥ 4 samples per period
      .omega_max                      ½·π·rate rad/s (estimate: min <  (ADAPTIVE_NYQUIST_FRACTION)
                                      max); fixed: unset
    ….estimator.k                     estimate: 0 < k < 2              SOGI damping (√2)
    ….estimator.gain                  0 < Γ ≤ k·omega_min/2 1/s        below the SOGI bandwidth
    ….estimator.amplitude_min         1e-15 .. 1e6 N or N·m            below: hold the estimate
    ….estimator.lock_threshold,       (0, 1) each                      lock and loss detection
      .loss_ratio
    ….estimator.lock_time             period .. 1e4 s
    ….estimator.hold_periods          0 < … < 1e4 periods
    axes.A.absorbers[k].stiffness_law "constant-ma" or "constant-ka"   STIFFNESS_LAWS; fixed: the
                                      (√(k_a/M) ≤ ω_max at omega_max)  default only
    ================================  ===============================  ==========================

    The absorbers of one axis must stay distinct over their ranges: the intervals
    [omega_min, omega_max] (a fixed absorber's is {Ω}) are disjoint by ≥ 0.1 %.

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
    >>> from vdva_design.design import paper_design
    >>> d = paper_design()
    >>> validate_design(replace(d, vehicle=replace(d.vehicle, mass=1e308)))
    Traceback (most recent call last):
    ...
    vdva_design.design.ConfigError: vehicle.mass: must be in 0.001..10000 kg, got 1e+308
    """
    v = design.vehicle
    mass = check_value("vehicle.mass", v.mass)
    if not isinstance(v.inertia, tuple | list) or len(v.inertia) != 3:
        raise ConfigError("vehicle.inertia", "must be three numbers [Jx, Jy, Jz] in kg·m²")
    for name, j in zip(("Jx", "Jy", "Jz"), v.inertia, strict=True):
        check_value(f"vehicle.inertia.{name}", j)
    check_value("vehicle.arm_length", v.arm_length)
    g = check_value("vehicle.g", v.g)
    weight = mass * g
    jr = check_value("vehicle.rotor_inertia", v.rotor_inertia)
    if jr > v.inertia[2]:
        raise ConfigError("vehicle.rotor_inertia", f"must be ≤ J_z = {v.inertia[2]:g} kg·m² "
                          f"(the rotors are part of the vehicle), got {jr:g}")
    check_value("vehicle.rotor_speed", v.rotor_speed)
    check_value("vehicle.drag_coefficient", v.drag_coefficient)
    f_max = check_value("vehicle.max_rotor_force", v.max_rotor_force)
    if 4.0 * f_max <= weight:
        raise ConfigError("vehicle.max_rotor_force", f"four rotors must lift the weight "
                          f"m·g = {weight:g} N: needs > {weight / 4.0:g} N, got {f_max:g}")
    check_value("vehicle.motor_time_constant", v.motor_time_constant)

    c = design.controller
    rate = check_value("controller.rate", c.rate)
    check_value("controller.precision", c.precision)
    check_value("controller.attitude_reference", c.attitude_reference)
    omega_max, nyquist = frequency_limits(rate)
    check_value("controller.filter_omega", c.filter_omega, high=nyquist)
    check_value("controller.filter_zeta", c.filter_zeta)
    check_value("controller.tilt_limit", c.tilt_limit)
    thrust = check_value("controller.max_thrust", c.max_thrust)
    if thrust <= weight:
        raise ConfigError("controller.max_thrust", f"must exceed the weight m·g = {weight:g} N "
                          f"(the vehicle cannot hover otherwise), got {thrust:g}")
    if not isinstance(c.max_torque, tuple | list) or len(c.max_torque) != 3:
        raise ConfigError("controller.max_torque", "must be three numbers [phi, theta, psi] in N·m")
    for name, lim in zip(ANGLE_AXES, c.max_torque, strict=True):
        check_value(f"controller.max_torque.{name}", lim)
    check_value("controller.attitude_model", c.attitude_model)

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
                       nyquist, omega_max, band, adaptive_frequency_limit(rate))
    return design


def _validate_axis(axis: str, loop: AxisLoop, M: float, nyquist: float, omega_max: float,
                   band: str, adaptive_max: float) -> None:
    """The ranges of :func:`validate_design` for one axis' gains and absorbers."""
    position = axis in POSITION_AXES
    sym = "M" if position else "J"
    beta0 = check_value(f"axes.{axis}.beta0", loop.beta0)
    beta1 = check_value(f"axes.{axis}.beta1", loop.beta1)
    _check_frequency(f"axes.{axis}.beta0", f"√(β0/{sym})", math.sqrt(beta0 / M), omega_max, band)
    _check_frequency(f"axes.{axis}.beta1", f"β1/{sym}", beta1 / M, omega_max, band)
    if not isinstance(loop.absorbers, tuple | list):
        raise ConfigError(f"axes.{axis}.absorbers", "must be a list of {omega, mass} tables")
    if len(loop.absorbers) > MAX_ABSORBERS:
        raise ConfigError(f"axes.{axis}.absorbers", f"at most {MAX_ABSORBERS} absorbers per axis, "
                          f"got {len(loop.absorbers)}")
    seen: list[tuple[float, float]] = []
    lo, hi = (r * M for r in ABSORBER_MASS_RATIO)
    for k, ab in enumerate(loop.absorbers):
        where = f"axes.{axis}.absorbers[{k}]"
        if not isinstance(ab, Absorber):
            raise ConfigError(where, "must be a table {omega, mass}")
        omega = check_value(f"{where}.omega", ab.omega, high=nyquist)
        mass = check_value(f"{where}.mass", ab.mass)
        if not lo <= mass <= hi:
            raise ConfigError(f"{where}.mass", f"must be in {lo:.4g}..{hi:.4g} "
                              f"{'kg' if position else 'kg·m²'} (1e-12..1e6 × {sym} = {M:g}), "
                              f"got {mass:g}")
        low, high = _validate_source(where, ab, omega, adaptive_max)
        # the largest k_a: at omega_max with constant m_a (k_a = m_a Ω_k²), else at Ω
        top = high if ab.stiffness_law == "constant-ma" else omega
        ka_frequency = top * math.sqrt(mass / M)
        if ka_frequency > omega_max:
            raise ConfigError(f"{where}.mass", f"gives √(k_a/{sym}) = Ω·√(m_a/{sym}) = "
                              f"{ka_frequency:g} rad/s; it must be ≤ {omega_max:g} rad/s ({band})")
        # the gap between the two ranges (|Ω − Ω'| for two fixed absorbers)
        close = [(lo_o, hi_o) for lo_o, hi_o in seen
                 if max(low - hi_o, lo_o - high) < ABSORBER_SEPARATION * max(high, hi_o)]
        if close:
            other = (f"{close[0][0]:g} rad/s" if close[0][0] == close[0][1]
                     else f"{close[0][0]:g}..{close[0][1]:g} rad/s")
            raise ConfigError(f"{where}.omega",
                              f"duplicates another absorber at {other} on axis {axis}: "
                              "absorber frequencies on one axis must be distinct (by ≥ "
                              f"{100 * ABSORBER_SEPARATION:g} %, over their declared ranges)")
        seen.append((low, high))


def _validate_source(where: str, ab: Absorber, omega: float, adaptive_max: float) -> tuple[float, float]:
    """Check the frequency source of absorber ``ab`` (nominal Ω = ``omega``, rad/s); return the
    range its frequency covers, rad/s ((Ω, Ω) when fixed)."""
    check_value(f"{where}.source", ab.source)
    check_value(f"{where}.stiffness_law", ab.stiffness_law)
    if ab.estimator is not None and not ab.estimated:
        raise ConfigError(f"{where}.estimator", "is only for source = 'estimate'; this one is "
                          f"{ab.source!r}")
    if not ab.adaptive:
        for name in ("harmonic", "omega_min", "omega_max"):
            if getattr(ab, name) is not None:
                raise ConfigError(f"{where}.{name}", "is only for a moving absorber "
                                  "(source = 'rotor' or 'estimate'); this one is fixed")
        if ab.stiffness_law != STIFFNESS_LAWS[0]:
            raise ConfigError(f"{where}.stiffness_law", "is only for a moving absorber "
                              "(source = 'rotor'); a fixed one has one k_a = m_a·Ω²")
        return omega, omega
    required = ("harmonic",) * (ab.source == "rotor") + ("omega_min", "omega_max")
    for name in required:
        if getattr(ab, name) is None:
            raise ConfigError(f"{where}.{name}", f"is required with source = {ab.source!r}")
    if ab.estimated and ab.harmonic is not None:
        raise ConfigError(f"{where}.harmonic", "is only for source = 'rotor'; an 'estimate' "
                          "absorber follows its own estimate")
    if not ab.estimated:
        check_value(f"{where}.harmonic", ab.harmonic)
    text = f"{FREQUENCY_MIN:g} ≤ omega_min ≤ omega = {omega:g} ≤ omega_max ≤ {adaptive_max:g} rad/s"
    low = check_value(f"{where}.omega_min", ab.omega_min, ranged=False)
    if not FREQUENCY_MIN <= low <= omega:
        raise ConfigError(f"{where}.omega_min", f"must satisfy {text} (half of Nyquist π·rate), "
                          f"got {low:g}")
    high = check_value(f"{where}.omega_max", ab.omega_max, ranged=False)
    if not omega <= high <= adaptive_max:
        raise ConfigError(f"{where}.omega_max", f"must satisfy {text} (half of Nyquist π·rate), "
                          f"got {high:g}")
    if ab.estimated:
        if low == high:
            raise ConfigError(f"{where}.omega_max", f"must exceed omega_min = {low:g} rad/s for an "
                              "estimated frequency")
        validate_estimator_settings(f"{where}.estimator", ab.estimator_settings(), low, high,
                                    ADAPTIVE_NYQUIST_FRACTION * math.pi / adaptive_max)
    return low, high


def validate_estimator_settings(where: str, s: EstimatorSettings, omega_min: float,
                                omega_max: float, period: float) -> EstimatorSettings:
    """Check the estimator of an absorber on [``omega_min``, ``omega_max``] (rad/s) at period T
    (s); a :class:`ConfigError` names the field and its allowed range."""
    if not isinstance(s, EstimatorSettings):
        raise ConfigError(where, "must be a table of estimator settings")
    if s.k is not None:
        check_value(f"{where}.k", s.k, key=f"{_ESTIMATOR}.k")
    bound = 0.5 * (math.sqrt(2.0) if s.k is None else s.k) * omega_min
    if s.gain is not None:
        check_value(f"{where}.gain", s.gain, key=f"{_ESTIMATOR}.gain", high=bound)
    check_value(f"{where}.amplitude_min", s.amplitude_min, key=f"{_ESTIMATOR}.amplitude_min")
    check_value(f"{where}.lock_threshold", s.lock_threshold, key=f"{_ESTIMATOR}.lock_threshold")
    check_value(f"{where}.lock_time", s.lock_time, key=f"{_ESTIMATOR}.lock_time", low=period)
    if s.loss_ratio is not None:
        check_value(f"{where}.loss_ratio", s.loss_ratio, key=f"{_ESTIMATOR}.loss_ratio")
    check_value(f"{where}.hold_periods", s.hold_periods, key=f"{_ESTIMATOR}.hold_periods")
    return s
