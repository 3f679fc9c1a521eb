"""The ``[robust]`` table of a Monte Carlo study, and how run k's uncertain parameters are drawn.

A study flies one resolved design on one scenario ``runs`` times; run k flies a plant and a
disturbance drawn from the table's distributions (``vdva robust``, issue 11)::

    [robust]
    runs = 1000
    seed = 7
    scenario = "paper-1-disturbed"
    mode = "sampled"              # continuous | sampled | c (default: see RobustSpec.mode)
    plant = "rigid-body"          # ideal | rigid-body (over CONFIG's [plant] table)
    duration = 20.0               # s (optional: the scenario's own)
    attenuation = "linear"        # linear | simulated (see robust_study)
    bound_position = 1.0          # m: |e| above it on x, y, z is unbounded
    bound_angle = 0.5             # rad: the same on φ, θ, ψ
    attenuation_target = 30.0     # dB: the 5th percentile each disturbed axis should keep
    omega_error = "common"        # per-frequency | common (one rotor speed)
    mass_error = {dist = "uniform", low = -0.1, high = 0.1}
    inertia_error = {dist = "normal", mean = 0.0, std = 0.05}
    motor_time_constant = {dist = "uniform", low = 0.005, high = 0.03}
    delay_samples = {dist = "integers", low = 0, high = 2}
    disturbance_omega_error = {dist = "uniform", low = -0.05, high = 0.05}
    disturbance_amplitude_error = 0.1       # a number: that value in every run

The uncertain parameters (:data:`PARAMETERS`) and their units:

=============================== ======== ========================================================
``mass_error``                  1        relative error of the true mass (rigid-body plant)
``inertia_error``               1        relative errors of J_x, J_y, J_z: three independent draws
``arm_length_error``            1        relative error of the arm length (rigid-body plant)
``motor_time_constant``         s        first-order motor lag τ_m (rigid-body plant)
``delay_samples``               periods  measurement delay, whole controller periods
``disturbance_omega_error``     1        Ω → Ω (1 + ε): one draw per distinct nominal frequency,
                                         shared by the disturbances at it (a common source; it
                                         also keeps the harmonic fit's frequencies apart)
``disturbance_amplitude_error`` 1        A → A (1 + ε): one draw per disturbance
=============================== ======== ========================================================

Distributions: ``uniform`` (low ≤ high), ``normal`` (mean, std ≥ 0; a draw is clipped to
the parameter's range), ``integers`` (low ≤ high, both ends included; integer parameters),
``fixed`` (value), or a plain number (fixed). A table that names no distribution gets
:func:`default_distributions` of its plant; naming one replaces that whole default set.

Seeding. Parameter j of run k is drawn from
``Generator(PCG64(SeedSequence(seed, spawn_key=(k, j))))``, the j-th child of the k-th
child of ``SeedSequence(seed).spawn``: it depends on (seed, k, j) only, never on the number
of runs, the batching, the worker count, the order of execution or the other parameters.

Examples
--------
>>> spec = robust_spec_from_dict({"runs": 4, "seed": 1,
...                               "mass_error": {"dist": "uniform", "low": -0.1, "high": 0.1}},
...                              plant_model="rigid-body")
>>> spec.runs, list(spec.distributions)
(4, ['mass_error'])
>>> a = sample_run(spec, 2, n_frequencies=0, n_disturbances=0)
>>> a == sample_run(spec, 2, n_frequencies=0, n_disturbances=0), -0.1 <= a["mass_error"] <= 0.1
(True, True)
>>> robust_spec_from_dict({"mass_error": {"dist": "uniform", "low": 0.2, "high": 0.1}},
...                       plant_model="rigid-body")
Traceback (most recent call last):
    ...
vdva_design.design.ConfigError: robust.mass_error: needs low ≤ high, got low = 0.2, high = 0.1
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.config import reject_unknown_keys
from vdva_design.config_schema.schema import schema_key
from vdva_design.design import ConfigError
from vdva_design.scenarios.plant import DELAY_SAMPLES_MAX, PLANT_MODELS, RELATIVE_ERROR_MAX

__all__ = ["ATTENUATION_BASELINES", "DISTRIBUTIONS", "OMEGA_ERRORS", "PARAMETERS", "Distribution",
           "Parameter", "RobustSpec", "default_distributions", "robust_spec_from_dict", "sample_run"]

#: The distribution kinds.
DISTRIBUTIONS = ("fixed", "uniform", "normal", "integers")

#: What a run's attenuation is measured against (see :mod:`vdva_design.pipeline.robust_study`).
ATTENUATION_BASELINES = ("linear", "simulated")

_MODES = ("continuous", "sampled", "c")

#: How the disturbance frequencies' errors are drawn (``robust.omega_error``).
OMEGA_ERRORS = ("per-frequency", "common")
_RUNS_MAX = int(schema_key("robust.runs").high)


@dataclass(frozen=True)
class Parameter:
    """One uncertain parameter: its unit, range, whether it is integer and needs the rigid body."""

    name: str
    unit: str
    low: float
    high: float
    integer: bool = False
    rigid_body_only: bool = False


#: The uncertain parameters, in stream order (j of the seeding is the index here).
PARAMETERS: tuple[Parameter, ...] = (
    Parameter("mass_error", "1", -RELATIVE_ERROR_MAX, RELATIVE_ERROR_MAX, rigid_body_only=True),
    Parameter("inertia_error", "1", -RELATIVE_ERROR_MAX, RELATIVE_ERROR_MAX, rigid_body_only=True),
    Parameter("arm_length_error", "1", -RELATIVE_ERROR_MAX, RELATIVE_ERROR_MAX,
              rigid_body_only=True),
    Parameter("motor_time_constant", "s", 0.0, 1.0, rigid_body_only=True),
    Parameter("delay_samples", "periods", 0, DELAY_SAMPLES_MAX, integer=True),
    Parameter("disturbance_omega_error", "1", -0.9, 0.9),
    Parameter("disturbance_amplitude_error", "1", -1.0, 10.0),
)
_BY_NAME = {p.name: p for p in PARAMETERS}


@dataclass(frozen=True)
class Distribution:
    """A distribution of one parameter (see the module notes); unused fields are 0."""

    dist: str
    low: float = 0.0
    high: float = 0.0
    mean: float = 0.0
    std: float = 0.0
    value: float = 0.0

    def draw(self, rng: np.random.Generator, size: int, param: Parameter) -> list:
        """``size`` draws from ``rng`` (ints for an integer parameter), inside ``param``'s range."""
        if self.dist == "fixed":
            x = np.full(size, self.value)
        elif self.dist == "uniform":
            x = rng.uniform(self.low, self.high, size)
        elif self.dist == "normal":
            x = np.clip(rng.normal(self.mean, self.std, size), param.low, param.high)
        else:
            x = rng.integers(int(self.low), int(self.high), size, endpoint=True)
        return [int(v) for v in x] if param.integer else [float(v) for v in x]

    def to_dict(self) -> dict:
        """The TOML/JSON form: ``dist`` and the fields it uses."""
        keys = {"fixed": ("value",), "uniform": ("low", "high"), "normal": ("mean", "std"),
                "integers": ("low", "high")}[self.dist]
        return {"dist": self.dist, **{k: getattr(self, k) for k in keys}}


@dataclass(frozen=True)
class RobustSpec:
    """A validated ``[robust]`` table (fields as in the module notes).

    Attributes
    ----------
    runs, seed : int
    scenario : str
    mode : str
        ``"continuous"``, ``"sampled"`` or ``"c"``. A table without one gets ``"sampled"``
        when it flies the rigid body or draws a delay (the vehicle's controller is
        discrete, and a delay counts its periods), else ``"continuous"``. An explicit
        ``"continuous"`` with a delay distribution that can draw > 0 is an error.
    plant : str
        The plant model every run flies (``"ideal"`` or ``"rigid-body"``).
    duration : float or None
        Overrides the scenario's duration, s.
    attenuation : {"linear", "simulated"}
    bound_position, bound_angle : float
        m and rad: a run whose |e| exceeds them on an axis is unbounded on that axis.
    attenuation_target : float
        dB: the 5th-percentile attenuation each disturbed axis should keep (default the
        design check's ``rejection_min_db``); the summary says per axis whether it does and,
        where not, which drawn parameter drives it
        (:mod:`vdva_design.pipeline.robust_drivers`).
    omega_error : {"per-frequency", "common"} or None
        ``"per-frequency"``: one Ω error per distinct nominal frequency; ``"common"``: the
        first (the lowest frequency's) scales every frequency, as one rotor speed's error
        scales all its harmonics. None: chosen by the study,
        :func:`vdva_design.pipeline.robust.prepare_study` (common for a design with
        rotor-driven absorbers, whose harmonics follow one speed, else per-frequency).
    distributions : dict
        Parameter name → :class:`Distribution`, in :data:`PARAMETERS` order.
    """

    runs: int = 100
    seed: int = 0
    scenario: str = "paper-1-disturbed"
    mode: str = "continuous"
    plant: str = "ideal"
    duration: float | None = None
    attenuation: str = "linear"
    bound_position: float = 1.0
    bound_angle: float = 0.5
    attenuation_target: float = THRESHOLDS.rejection_min_db
    omega_error: str | None = None
    distributions: dict[str, Distribution] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The JSON form (distributions as their tables)."""
        return {"runs": self.runs, "seed": self.seed, "scenario": self.scenario,
                "mode": self.mode, "plant": self.plant, "duration_s": self.duration,
                "attenuation_baseline": self.attenuation, "bound_position_m": self.bound_position,
                "bound_angle_rad": self.bound_angle,
                "attenuation_target_db": self.attenuation_target, "omega_error": self.omega_error,
                "distributions": {k: d.to_dict() for k, d in self.distributions.items()}}


def default_distributions(plant_model: str) -> dict[str, Distribution]:
    """The study of a table that names no distribution.

    Every plant: Ω within ±5 % and A within ±20 % (uniform). The rigid-body plant also:
    mass and each inertia within ±10 %, and a delay of 0 or 1 controller periods; its
    motor time constant is the vehicle's stated one (``vehicle.motor_time_constant``,
    which the design check and the tuners hold), not drawn: a default that drew lags the
    design was never asked to tolerate would only restate the check's failure.
    """
    dists = {"disturbance_omega_error": Distribution("uniform", low=-0.05, high=0.05),
             "disturbance_amplitude_error": Distribution("uniform", low=-0.2, high=0.2)}
    if plant_model == "rigid-body":
        dists = {"mass_error": Distribution("uniform", low=-0.1, high=0.1),
                 "inertia_error": Distribution("uniform", low=-0.1, high=0.1),
                 "delay_samples": Distribution("integers", low=0, high=1), **dists}
    return dists


def _number(where: str, value: Any, low: float, high: float, *, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(where, f"must be a number, got {value!r}")
    if integer and not (isinstance(value, int) or float(value).is_integer()):
        raise ConfigError(where, f"must be an integer, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or not low <= x <= high:
        raise ConfigError(where, f"must be in [{low:g}, {high:g}], got {value!r}")
    return x


def _distribution(where: str, data: Any, param: Parameter) -> Distribution:
    lo, hi = param.low, param.high
    if not isinstance(data, Mapping):
        return Distribution("fixed", value=_number(where, data, lo, hi, integer=param.integer))
    kind = data.get("dist")
    if kind not in DISTRIBUTIONS:
        raise ConfigError(f"{where}.dist", "must be one of "
                          + ", ".join(repr(k) for k in DISTRIBUTIONS) + f", got {kind!r}")
    keys = {"fixed": ("value",), "uniform": ("low", "high"), "normal": ("mean", "std"),
            "integers": ("low", "high")}[kind]
    reject_unknown_keys(data, ("dist", *keys), where)
    for k in keys:
        if k not in data:
            raise ConfigError(f"{where}.{k}", f"missing (a {kind!r} distribution needs "
                              + " and ".join(keys) + ")")
    if param.integer and kind in ("uniform", "normal"):
        raise ConfigError(f"{where}.dist", f"{param.name} is an integer: use 'integers' or "
                          f"'fixed', got {kind!r}")
    if kind == "integers" and not param.integer:
        raise ConfigError(f"{where}.dist", f"{param.name} is not an integer parameter: use "
                          "'uniform', 'normal' or 'fixed'")
    if kind == "fixed":
        return Distribution(kind, value=_number(f"{where}.value", data["value"], lo, hi,
                                                integer=param.integer))
    if kind == "normal":
        mean = _number(f"{where}.mean", data["mean"], lo, hi)
        return Distribution(kind, mean=mean, std=_number(f"{where}.std", data["std"], 0.0, hi - lo))
    low = _number(f"{where}.low", data["low"], lo, hi, integer=kind == "integers")
    high = _number(f"{where}.high", data["high"], lo, hi, integer=kind == "integers")
    if low > high:
        raise ConfigError(where, f"needs low ≤ high, got low = {data['low']:g}, "
                          f"high = {data['high']:g}")
    return Distribution(kind, low=low, high=high)


def _integer(where: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(where, f"must be an integer in [{low}, {high}], got {value!r}")
    return value


def robust_spec_from_dict(data: Mapping[str, Any] | None, *, plant_model: str | None = None,
                          **overrides) -> RobustSpec:
    """Validate a ``[robust]`` table (``None``: the default study) into a :class:`RobustSpec`.

    Parameters
    ----------
    data : mapping or None
    plant_model : str, optional
        The plant model when the table names none (CONFIG's ``[plant] model``); default ideal.
    **overrides
        ``runs``, ``seed``, ``scenario``, ``mode``, ``plant``, ``duration`` from the command
        line; ``None`` leaves the table's value.

    Raises
    ------
    ConfigError
        ``robust.FIELD: …`` naming the field and its allowed range.
    """
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ConfigError("robust", "must be a table")
    simple = ("runs", "seed", "scenario", "mode", "plant", "duration", "attenuation",
              "bound_position", "bound_angle", "attenuation_target", "omega_error")
    reject_unknown_keys(data, (*simple, *_BY_NAME), "robust")
    merged = {**dict(data), **{k: v for k, v in overrides.items() if v is not None}}
    unknown = set(overrides) - set(simple)
    if unknown:
        raise ValueError(f"unknown overrides {sorted(unknown)}")
    base = RobustSpec()
    runs = _integer("robust.runs", merged.get("runs", base.runs), 1, _RUNS_MAX)
    seed = _integer("robust.seed", merged.get("seed", base.seed), 0, 2**63 - 1)
    scenario = merged.get("scenario", base.scenario)
    if not isinstance(scenario, str) or not scenario:
        raise ConfigError("robust.scenario", f"must be a scenario name, got {scenario!r}")
    mode = merged.get("mode")
    if mode is not None and mode not in _MODES:
        raise ConfigError("robust.mode", "must be one of " + ", ".join(map(repr, _MODES))
                          + f", got {mode!r}")
    plant = merged.get("plant", plant_model or base.plant)
    if plant not in PLANT_MODELS:
        raise ConfigError("robust.plant", "must be one of " + ", ".join(map(repr, PLANT_MODELS))
                          + f", got {plant!r}")
    duration = merged.get("duration")
    if duration is not None:
        duration = _number("robust.duration", duration, 1e-6, 1e6)
    attenuation = merged.get("attenuation", base.attenuation)
    if attenuation not in ATTENUATION_BASELINES:
        raise ConfigError("robust.attenuation", "must be 'linear' or 'simulated', "
                          f"got {attenuation!r}")
    bounds = [_number(f"robust.{k}", merged.get(k, getattr(base, k)), 1e-9, 1e6)
              for k in ("bound_position", "bound_angle")]
    target = _number("robust.attenuation_target",
                     merged.get("attenuation_target", base.attenuation_target), 0.0, 400.0)
    omega_error = merged.get("omega_error")
    if omega_error is not None and omega_error not in OMEGA_ERRORS:
        raise ConfigError("robust.omega_error", "must be 'per-frequency' or 'common', "
                          f"got {omega_error!r}")
    named = [p for p in PARAMETERS if p.name in data]
    if named:
        dists = {p.name: _distribution(f"robust.{p.name}", data[p.name], p) for p in named}
    else:
        dists = default_distributions(plant)
    if plant == "ideal":
        for name in dists:
            if _BY_NAME[name].rigid_body_only:
                raise ConfigError(f"robust.{name}", "needs plant = 'rigid-body' (the ideal plant "
                                  "flies the design's own parameters, Eq. 3)")
    delay = dists.get("delay_samples")
    delayed = delay is not None and max(delay.value, delay.high) > 0
    if mode is None:
        mode = "sampled" if plant == "rigid-body" or delayed else "continuous"
    elif mode == "continuous" and delayed:
        raise ConfigError("robust.mode", "'continuous' has no controller period, and "
                          "robust.delay_samples draws a measurement delay of up to "
                          f"{max(delay.value, delay.high):g} periods: use mode 'sampled' or 'c'")
    return RobustSpec(runs=runs, seed=seed, scenario=scenario, mode=mode, plant=plant,
                      duration=duration, attenuation=attenuation, bound_position=bounds[0],
                      bound_angle=bounds[1], attenuation_target=target,
                      omega_error=omega_error, distributions=dists)


def sample_run(spec: RobustSpec, k: int, *, n_frequencies: int, n_disturbances: int) -> dict:
    """The drawn parameters of run ``k`` (0-based): name → value or list of values.

    ``inertia_error`` has 3 entries (J_x, J_y, J_z), ``disturbance_omega_error`` one per
    distinct nominal frequency (``n_frequencies``, ascending), ``disturbance_amplitude_error``
    one per disturbance (``n_disturbances``, the scenario's order). Only the parameters of
    ``spec.distributions`` appear.
    """
    sizes = {"inertia_error": 3, "disturbance_omega_error": n_frequencies,
             "disturbance_amplitude_error": n_disturbances}
    out: dict = {}
    for j, param in enumerate(PARAMETERS):
        dist = spec.distributions.get(param.name)
        if dist is None:
            continue
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(spec.seed,
                                                                          spawn_key=(k, j))))
        size = sizes.get(param.name, 1)
        values = dist.draw(rng, size, param)
        out[param.name] = values if param.name in sizes else values[0]
    return out
