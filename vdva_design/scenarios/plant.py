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

__all__ = ["DELAY_SAMPLES_MAX", "PLANT_MODELS", "RELATIVE_ERROR_MAX", "PlantSpec", "plant_from_dict",
           "validate_plant"]

#: The plant models.
PLANT_MODELS = ("ideal", "rigid-body")

#: Largest relative parameter error (|error| < this): a mass or inertia error of −100 %
#: would leave no vehicle.
RELATIVE_ERROR_MAX = schema_key("plant.mass_error").high

#: Largest measurement delay, controller periods.
DELAY_SAMPLES_MAX = int(schema_key("plant.delay_samples").high)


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
