"""The plant a scenario flies: :class:`PlantSpec` and its TOML form (a ``[plant]`` table).

The controller always sees its design. The plant is what it flies:

``"ideal"``
    The paper's Eq. 3 with the design's own parameters (the paper's results, reproducible).
``"rigid-body"``
    The independent 6-DoF plant of :mod:`vdva_design.sim.rigid_body`: quaternion, four
    rotors with thrust k_f ω², drag torque k_m ω², first-order motor lag, speed limits,
    parasitic drag. Its *true* parameters may differ from the design's, as relative
    errors (mass, inertia, arm) or values (centre-of-mass offset, motor lag). The
    controller's measurement is derived from the true state through the documented angle
    convention, optionally delayed by whole controller periods and biased.

A CONFIG's ``[plant]`` table applies to every scenario of the run; a scenario's own
``plant`` table overrides it; ``vdva simulate --plant MODEL`` overrides the model. Units:
s, m, kg·m² (through relative errors), rad/s, N/(m/s).

The rotor speed a design with rotor-driven absorbers is fed is a sensor of the plant: the
``speed_sensor_*`` keys (telemetry rate, delay, noise, dropouts, hold) give its
:class:`SpeedSensor` (:meth:`PlantSpec.speed_sensor`), which
:mod:`vdva_design.sim.speed_sensor` puts in front of the step; the defaults are the ideal
sensor (the true speed at every step).

Examples
--------
>>> p = plant_from_dict({"model": "rigid-body", "mass_error": 0.1, "motor_time_constant": 0.02})
>>> p.model, p.mass_error, p.motor_time_constant, p.delay_samples
('rigid-body', 0.1, 0.02, 0)
>>> plant_from_dict({"model": "stiff"})
Traceback (most recent call last):
    ...
vdva_design.design.ConfigError: plant.model: must be one of 'ideal', 'rigid-body', got 'stiff'
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from vdva_design.config import reject_unknown_keys
from vdva_design.config_schema.schema import schema_key
from vdva_design.design import ConfigError

__all__ = ["DELAY_SAMPLES_MAX", "PLANT_MODELS", "RELATIVE_ERROR_MAX", "PlantSpec", "SpeedSensor",
           "plant_from_dict", "validate_plant"]

#: The plant models.
PLANT_MODELS = ("ideal", "rigid-body")

#: Largest relative parameter error (|error| < this): a mass or inertia error of −100 %
#: would leave no vehicle.
RELATIVE_ERROR_MAX = schema_key("plant.mass_error").high

#: Largest measurement delay, controller periods.
DELAY_SAMPLES_MAX = int(schema_key("plant.delay_samples").high)


@dataclass(frozen=True)
class SpeedSensor:
    """A rotor speed sensor (module notes).

    Attributes
    ----------
    rate : float
        Telemetry rate, Hz (``inf``: every controller step).
    delay : float
        Age of each sample when it arrives, s (less than one telemetry period).
    noise : float
        Standard deviation of the relative error of each sample (0.01: 1 %).
    dropout : float
        Length of each gap, s (0: none).
    dropout_interval : float
        One gap in every slot of this length, s (> ``dropout``).
    seed : int
        Of the hash behind the noise and the gaps' offsets.
    extrapolate : bool
        Feed the held sample extrapolated to the present (first-order hold) instead of as
        it is.
    """

    rate: float = math.inf
    delay: float = 0.0
    noise: float = 0.0
    dropout: float = 0.0
    dropout_interval: float = 1.0
    seed: int = 0
    extrapolate: bool = False

    @property
    def active(self) -> bool:
        """False for the ideal sensor (every step, no delay, noise or gap)."""
        return not (math.isinf(self.rate) and self.delay == 0.0 and self.noise == 0.0
                    and self.dropout == 0.0)

    def period_steps(self, period: float) -> int:
        """N: controller steps per telemetry sample (at least 1)."""
        return 1 if math.isinf(self.rate) else max(1, round(1.0 / (self.rate * period)))

    def delay_steps(self, period: float) -> int:
        """D: controller steps between a sample's measurement and its arrival."""
        return round(self.delay / period)

    def check(self, period: float, where: str = "plant") -> SpeedSensor:
        """This sensor, if it can run at controller period ``period`` (s); else a
        :class:`~vdva_design.design.ConfigError` naming the field and the range."""
        n = self.period_steps(period)
        if not self.delay_steps(period) < n:
            raise ConfigError(f"{where}.speed_sensor_delay",
                              f"must be less than one telemetry period ({(n - 1) * period:g} s at "
                              f"{self.rate:g} Hz), got {self.delay:g}")
        if self.dropout and not self.dropout < self.dropout_interval:
            raise ConfigError(f"{where}.speed_sensor_dropout",
                              f"must be less than speed_sensor_dropout_interval = "
                              f"{self.dropout_interval:g} s, got {self.dropout:g}")
        return self


@dataclass(frozen=True)
class PlantSpec:
    """What the controller flies (see the module docstring).

    Attributes
    ----------
    model : {"ideal", "rigid-body"}
    mass_error : float
        Relative error of the true mass against the design's (0.1: 10 % heavier).
    inertia_error : tuple of 3 float
        Relative errors of J_x, J_y, J_z.
    arm_length_error : float
        Relative error of the arm length l.
    com_offset : tuple of 3 float
        Centre of mass from the geometric centre, body frame, m.
    motor_time_constant : float or None
        First-order motor lag τ_m, s; ``None``: the design's ``vehicle.motor_time_constant``.
    rotor_speed_max : float
        Rotor speed limit, rad/s (``inf``: none).
    linear_drag : tuple of 3 float
        Parasitic drag coefficients on the world velocity, N/(m/s).
    geometry : {"plus", "x"}
        Rotor layout (Eq. 1 is ``"plus"``).
    delay_samples : int
        Measurement delay, whole controller periods (0: none).
    bias : tuple of 6 float
        Constant measurement bias on (x, y, z, φ, θ, ψ): m and rad.
    speed_sensor_rate, speed_sensor_delay, speed_sensor_noise, speed_sensor_dropout, \
speed_sensor_dropout_interval, speed_sensor_seed, speed_sensor_extrapolate
        The rotor speed sensor's :class:`SpeedSensor` fields (Hz, s, fraction, s, s, -, bool).

    Only ``model`` (and the measurement ``delay_samples``, ``bias``) matter for ``"ideal"``;
    the true-vehicle fields need ``"rigid-body"``.
    """

    model: str = "ideal"
    mass_error: float = 0.0
    inertia_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    arm_length_error: float = 0.0
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    motor_time_constant: float | None = None
    rotor_speed_max: float = math.inf
    linear_drag: tuple[float, float, float] = (0.0, 0.0, 0.0)
    geometry: str = "plus"
    delay_samples: int = 0
    bias: tuple[float, ...] = (0.0,) * 6
    speed_sensor_rate: float = math.inf
    speed_sensor_delay: float = 0.0
    speed_sensor_noise: float = 0.0
    speed_sensor_dropout: float = 0.0
    speed_sensor_dropout_interval: float = 1.0
    speed_sensor_seed: int = 0
    speed_sensor_extrapolate: bool = False

    def speed_sensor(self) -> SpeedSensor:
        """The rotor speed sensor of the ``speed_sensor_*`` fields."""
        return SpeedSensor(**{f.name: getattr(self, f"speed_sensor_{f.name}") for f in fields(SpeedSensor)})


_VECTORS = {"inertia_error": 3, "com_offset": 3, "linear_drag": 3, "bias": 6}


def _number(where: str, value: Any, *, low: float | None = None, high: float | None = None,
            inf_ok: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(where, f"must be a number, got {value!r}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not inf_ok):
        raise ConfigError(where, f"must be finite, got {value!r}")
    if (low is not None and x < low) or (high is not None and x > high):
        raise ConfigError(where, f"must be in [{low:g}, {high:g}], got {x:g}")
    return x


def validate_plant(plant: PlantSpec, where: str = "plant") -> PlantSpec:
    """Check every field of ``plant``; return it. Raises ConfigError naming the field."""
    if plant.model not in PLANT_MODELS:
        raise ConfigError(f"{where}.model", "must be one of "
                          + ", ".join(repr(m) for m in PLANT_MODELS) + f", got {plant.model!r}")
    e = RELATIVE_ERROR_MAX
    _number(f"{where}.mass_error", plant.mass_error, low=-e, high=e)
    _number(f"{where}.arm_length_error", plant.arm_length_error, low=-e, high=e)
    for name, n in _VECTORS.items():
        vec = getattr(plant, name)
        if len(vec) != n:
            raise ConfigError(f"{where}.{name}", f"must have {n} entries, got {len(vec)}")
        for k, v in enumerate(vec):
            if name == "inertia_error":
                _number(f"{where}.{name}[{k}]", v, low=-e, high=e)
            elif name == "linear_drag":
                _number(f"{where}.{name}[{k}]", v, low=0.0, high=1e3)
            else:
                _number(f"{where}.{name}[{k}]", v, low=-10.0, high=10.0)
    if plant.motor_time_constant is not None:
        _number(f"{where}.motor_time_constant", plant.motor_time_constant, low=0.0, high=1.0)
    _number(f"{where}.rotor_speed_max", plant.rotor_speed_max, low=1.0, high=math.inf,
            inf_ok=True)
    if plant.geometry not in ("plus", "x"):
        raise ConfigError(f"{where}.geometry", f"must be 'plus' or 'x', got {plant.geometry!r}")
    for name in ("rate", "delay", "noise", "dropout", "dropout_interval"):
        key = schema_key(f"plant.speed_sensor_{name}")
        x = _number(f"{where}.speed_sensor_{name}", getattr(plant, f"speed_sensor_{name}"),
                    inf_ok=key.inf_ok)
        high = math.inf if key.high is None else key.high
        if x < key.low or (key.low_open and x == key.low) or x > high:
            raise ConfigError(f"{where}.speed_sensor_{name}", f"must be in {'(' if key.low_open else '['}"
                              f"{key.low:g}, {high:g}{')' if math.isinf(high) else ']'}, got {x:g}")
    seed = plant.speed_sensor_seed
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{where}.speed_sensor_seed", f"must be an integer ≥ 0, got {seed!r}")
    if not isinstance(plant.speed_sensor_extrapolate, bool):
        raise ConfigError(f"{where}.speed_sensor_extrapolate",
                          f"must be true or false, got {plant.speed_sensor_extrapolate!r}")
    d = plant.delay_samples
    if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= DELAY_SAMPLES_MAX:
        raise ConfigError(f"{where}.delay_samples",
                          f"must be an integer in [0, {DELAY_SAMPLES_MAX}], got {d!r}")
    return plant


def plant_from_dict(data: Mapping[str, Any] | None, *, base: PlantSpec | None = None,
                    where: str = "plant") -> PlantSpec:
    """A :class:`PlantSpec` from a TOML table (keys as the attributes), over ``base``."""
    base = base or PlantSpec()
    if data is None:
        return base
    if not isinstance(data, Mapping):
        raise ConfigError(where, "must be a table")
    names = [f.name for f in fields(PlantSpec)]
    reject_unknown_keys(data, names, where)
    values = {f.name: getattr(base, f.name) for f in fields(PlantSpec)}
    for key, value in data.items():
        if key in _VECTORS:
            if not isinstance(value, (list, tuple)):
                raise ConfigError(f"{where}.{key}", f"must be a list of {_VECTORS[key]} numbers")
            value = tuple(value)
        values[key] = value
    return validate_plant(PlantSpec(**values), where)
