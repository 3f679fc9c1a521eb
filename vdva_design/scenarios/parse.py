"""Scenarios from names and TOML: validation, ``[scenarios.NAME]`` tables, :func:`get_scenario`.

A :class:`~vdva_design.scenarios.scenario.Scenario` holds everything a closed-loop run
needs besides the design: the planned references of the offline axes x, y, z, ψ (the φ, θ
references are computed online, Eqs. 15–16), the harmonic disturbances of Eq. 3, the
sensor noise of Eq. 23, the initial state, the duration and the integration step. The
built-in presets reproduce the paper's Section 4; every choice the paper leaves open is
a named field (see :data:`~vdva_design.scenarios.presets.PRESETS` and DESIGN.md, "Gaps
and errata").

References are piecewise, built from the segments of :mod:`vdva_design.scenarios.references`:
:class:`Constant`, :class:`Bezier` (Eqs. 19–20 with the
corrected polynomial), :class:`Cosine` (Eq. 21) and :class:`Lissajous` (Table 2).
Their first and second derivatives are derived by SymPy, never typed by hand.

A user's scenario is a ``[scenarios.NAME]`` table of the CONFIG (see
:func:`scenario_from_dict`), e.g.::

    [scenarios.gusty-hover]
    base = "paper-1"              # start from a preset (optional)
    design = "config"             # run CONFIG's design (or a preset: "paper", "paper-2")
    duration = 30.0               # s
    step = 0.001                  # s, RK4 step
    metrics_window = [25.0, 30.0] # s
    references.z = [{kind = "bezier", initial = 0.0, final = 5.0, t1 = 1.0, t2 = 6.0}]
    references.psi = [{kind = "constant", value = 0.0},
                      {kind = "cosine", amplitude = 0.2, omega = 0.5, start = 10.0}]
    disturbances = [{axis = "x", amplitude = 0.5, omega = 7.0, start = 12.0},
                    {axis = "psi", amplitude = 0.2, omega = 40.0, start = 15.0, phase = 0.0}]
    noise = {amplitude = 0.01, axes = ["phi", "theta"], seed = 1}
    plant = {model = "rigid-body", mass_error = 0.1}   # the plant it flies (optional)

A disturbance whose frequency moves has a ``frequency`` table
(:mod:`vdva_design.scenarios.moving`), e.g. ``{axis = "x", amplitude = 1.0, omega = 5.0,
start = 20.0, frequency = {kind = "ramp", start = 25.0, rate = 0.2, range = 0.3,
bounce = true, stop = 45.0}}`` (kinds ``ramp``, ``step``, ``sweep``).

The plant (:class:`~vdva_design.scenarios.plant.PlantSpec`): a CONFIG's top-level
``[plant]`` table applies to every scenario run from that CONFIG (presets included); a
scenario's own ``plant`` table is read key by key over it (field names
``scenarios.NAME.plant.KEY``). Without either, the ideal plant (Eq. 3, the design's
parameters).

Examples
--------
>>> s = get_scenario("paper-2.3")
>>> s.design, s.absorbers, s.duration
('paper-2', True, 40.0)
>>> from vdva_design.scenarios.scenario import reference_values
>>> r = reference_values(s, [0.0, 30.0])        # x*, ẋ*, ẍ*, y*, …, ψ̈* (12 rows)
>>> r.shape
(12, 2)
>>> import sympy as sp
>>> from vdva_design.scenarios.references import bezier_polynomial
>>> bezier_polynomial(1), bezier_polynomial(sp.Rational(1, 2))      # not symmetric
(1, 319/512)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import fields, replace
from typing import Any

from vdva_design.config import reject_unknown_keys
from vdva_design.design import AXES, ConfigError
from vdva_design.design import PRESETS as DESIGN_PRESETS
from vdva_design.scenarios.moving import frequency_from_dict, validate_frequency
from vdva_design.scenarios.plant import PlantSpec, plant_from_dict, validate_plant
from vdva_design.scenarios.presets import PRESETS
from vdva_design.scenarios.references import SEGMENT_KINDS, AxisReference, Bezier, Lissajous
from vdva_design.scenarios.scenario import REFERENCE_AXES, Disturbance, ExpectedFailure, Noise, Scenario

__all__ = [
    "config_plant",
    "get_scenario",
    "list_scenarios",
    "scenario_from_dict",
    "scenarios_from_config",
    "validate_scenario",
]


# --------------------------------------------------------------------------- validation

def _finite(where: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(where, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(where, f"must be finite, got {value!r}")
    if positive and value <= 0.0:
        raise ConfigError(where, f"must be > 0, got {value:g}")
    if nonneg and value < 0.0:
        raise ConfigError(where, f"must be ≥ 0, got {value:g}")
    return value


def validate_scenario(s: Scenario, where: str | None = None) -> Scenario:
    """Check every field of ``s``; raise :class:`ConfigError` naming the first bad one.

    Duration and step > 0 and finite, step ≤ duration; every amplitude, time and
    frequency finite; a moving frequency's profile
    (:func:`~vdva_design.scenarios.moving.validate_frequency`); Bézier t1 < t2; segment
    starts increasing; references only on x, y, z, ψ; disturbances on one of the six
    axes; metrics window inside [0, duration]; the plant
    (:func:`~vdva_design.scenarios.plant.validate_plant`).

    Returns
    -------
    Scenario
        The same scenario, for chaining.
    """
    w = where or f"scenarios.{s.name}"
    duration = _finite(f"{w}.duration", s.duration, positive=True)
    step = _finite(f"{w}.step", s.step, positive=True)
    if step > duration:
        raise ConfigError(f"{w}.step", f"{step:g} s is larger than the duration {duration:g} s")
    if s.design is not None and (not isinstance(s.design, str) or s.design not in DESIGN_PRESETS):
        raise ConfigError(f"{w}.design", f"must be 'config', '' or a design preset "
                          f"({', '.join(DESIGN_PRESETS)}), got {s.design!r}")
    seen = set()
    for ref in s.references:
        if ref.axis not in REFERENCE_AXES:
            raise ConfigError(f"{w}.references.{ref.axis}",
                              "no planned reference on this axis; allowed: "
                              f"{', '.join(REFERENCE_AXES)}"
                              " (φ*, θ* are computed online, Eqs. 15–16)")
        if ref.axis in seen:
            raise ConfigError(f"{w}.references.{ref.axis}", "given twice")
        seen.add(ref.axis)
        if not ref.segments:
            raise ConfigError(f"{w}.references.{ref.axis}", "needs at least one segment")
        last = -math.inf
        for k, seg in enumerate(ref.segments):
            sw = f"{w}.references.{ref.axis}[{k}]"
            for f in fields(seg):
                if f.name != "component":
                    _finite(f"{sw}.{f.name}", getattr(seg, f.name))
            if seg.start <= last:
                raise ConfigError(f"{sw}.start", "segment starts must increase")
            last = seg.start
            if isinstance(seg, Bezier) and not seg.t1 < seg.t2:
                raise ConfigError(f"{sw}.t2", f"must be > t1 = {seg.t1:g} s, got {seg.t2:g}")
            if isinstance(seg, Lissajous) and seg.component not in ("cos", "sin"):
                raise ConfigError(f"{sw}.component",
                                  f"must be 'cos' or 'sin', got {seg.component!r}")
    for k, d in enumerate(s.disturbances):
        dw = f"{w}.disturbances[{k}]"
        if d.axis not in AXES:
            raise ConfigError(f"{dw}.axis", f"must be one of {', '.join(AXES)}, got {d.axis!r}")
        _finite(f"{dw}.amplitude", d.amplitude)
        _finite(f"{dw}.omega", d.omega, nonneg=True)
        _finite(f"{dw}.start", d.start)
        _finite(f"{dw}.phase", d.phase)
        if d.frequency is not None:
            validate_frequency(d.frequency, d.omega, f"{dw}.frequency", nyquist=math.pi / step)
    if s.noise is not None:
        _finite(f"{w}.noise.amplitude", s.noise.amplitude, nonneg=True)
        if isinstance(s.noise.seed, bool) or not isinstance(s.noise.seed, int) or s.noise.seed < 0:
            raise ConfigError(f"{w}.noise.seed", f"must be an integer ≥ 0, got {s.noise.seed!r}")
        for a in s.noise.axes:
            if a not in AXES:
                raise ConfigError(f"{w}.noise.axes",
                                  f"unknown axis {a!r}; allowed: {', '.join(AXES)}")
    for name, vec in (("initial_pose", s.initial_pose), ("initial_rates", s.initial_rates)):
        if vec is None:
            continue
        if len(vec) != 6:
            raise ConfigError(f"{w}.{name}", "must be six numbers (x, y, z, phi, theta, psi)")
        for a, val in zip(AXES, vec, strict=True):
            _finite(f"{w}.{name}.{a}", val)
    pose = s.initial_pose
    if pose is not None and max(abs(pose[3]), abs(pose[4])) >= math.pi / 2:
        raise ConfigError(f"{w}.initial_pose", "|phi| and |theta| must be < π/2")
    if s.metrics_window is not None:
        if len(s.metrics_window) != 2:
            raise ConfigError(f"{w}.metrics_window", "must be [t0, t1] in s")
        t0, t1 = (_finite(f"{w}.metrics_window", v) for v in s.metrics_window)
        if not 0.0 <= t0 < t1 <= duration:
            raise ConfigError(f"{w}.metrics_window",
                              f"must satisfy 0 ≤ t0 < t1 ≤ duration = {duration:g} s, "
                              f"got [{t0:g}, {t1:g}]")
    if s.plant is not None:
        if not isinstance(s.plant, PlantSpec):
            raise ConfigError(f"{w}.plant", f"must be a PlantSpec, got {s.plant!r}")
        validate_plant(s.plant, f"{w}.plant")
    return s


# --------------------------------------------------------------------------- TOML

# the table's own name is the scenario's: a ``name`` key would be silently overridden
_SCENARIO_KEYS = ({f.name for f in fields(Scenario)} - {"name"}) | {"base"}


def _segment_from_dict(data: Any, where: str):
    if not isinstance(data, Mapping):
        raise ConfigError(where, "must be a table {kind = ..., ...}")
    data = dict(data)
    kind = data.pop("kind", None)
    if kind not in SEGMENT_KINDS:
        raise ConfigError(f"{where}.kind",
                          f"must be one of {', '.join(SEGMENT_KINDS)}, got {kind!r}")
    cls = SEGMENT_KINDS[kind]
    allowed = {f.name for f in fields(cls)}
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{where}.{key}",
                              f"unknown key for {kind}; allowed: {', '.join(sorted(allowed))}")
    try:
        return cls(**data)
    except TypeError:
        missing = [f.name for f in fields(cls) if f.name not in data]
        raise ConfigError(f"{where}.{missing[0] if missing else kind}", "is required") from None


def scenario_from_dict(name: str, data: Mapping[str, Any], *,
                       base: Scenario | None = None, plant: PlantSpec | None = None) -> Scenario:
    """Build and validate a :class:`Scenario` from a ``[scenarios.NAME]`` TOML table.

    Keys are the :class:`Scenario` fields plus ``base`` (a preset to start from).
    ``references`` maps an axis to a list of segment tables with a ``kind``
    (``constant``, ``bezier``, ``cosine``, ``lissajous``); ``disturbances`` is a
    list of {axis, amplitude, omega, start, phase, frequency} (``frequency``: a moving
    frequency's table, :func:`~vdva_design.scenarios.moving.frequency_from_dict`); ``noise`` a table
    {amplitude, axes, seed} (or ``false``); ``plant`` a ``[plant]`` table
    (:func:`~vdva_design.scenarios.plant.plant_from_dict`) read over ``plant`` (the
    CONFIG's), else over the base scenario's plant. Without a ``plant`` key the scenario
    keeps ``plant`` (or its base's).

    Examples
    --------
    >>> s = scenario_from_dict("hop", {"base": "paper-1", "duration": 8.0,
    ...     "references": {"z": [{"kind": "bezier", "initial": 0, "final": 2, "t1": 1, "t2": 3}]}})
    >>> s.duration, s.reference("z").segments[0].final, s.reference("x").segments[0].final
    (8.0, 2, 5.0)
    """
    w = f"scenarios.{name}"
    if not isinstance(data, Mapping):
        raise ConfigError(w, "must be a table")
    reject_unknown_keys(data, _SCENARIO_KEYS, w)
    if "base" in data:
        if data["base"] not in PRESETS:
            raise ConfigError(f"{w}.base", f"unknown scenario {data['base']!r}; "
                              f"presets: {', '.join(PRESETS)}")
        base = PRESETS[data["base"]]
    changes: dict[str, Any] = {"name": name}
    if "base" in data:
        # the config's own design flies it unless it names one; the base's description holds
        # only for what the table keeps
        replaced = [k for k in ("references", "disturbances") if k in data]
        changes["design"] = None
        changes["description"] = (f"based on {data['base']}: {base.description}" if not replaced
                                  else f"based on {data['base']} (its timing and what this table "
                                       f"keeps), with its own {' and '.join(replaced)}")
    base = base or Scenario(name=name, design=None)
    for key in ("description", "design", "absorbers", "duration", "step"):
        if key in data:
            changes[key] = data[key]
    if "design" in data and data["design"] in ("config", ""):
        changes["design"] = None
    if "absorbers" in data and not isinstance(data["absorbers"], bool):
        raise ConfigError(f"{w}.absorbers", "must be true or false")
    if "references" in data:
        refs_raw = data["references"]
        if not isinstance(refs_raw, Mapping):
            raise ConfigError(f"{w}.references", "must be a table axis = [segments]")
        refs = {r.axis: r for r in base.references}
        for axis, segs in refs_raw.items():
            if isinstance(segs, Mapping):
                segs = [segs]
            if not isinstance(segs, list):
                raise ConfigError(f"{w}.references.{axis}", "must be a list of segment tables")
            refs[axis] = AxisReference(axis, tuple(
                _segment_from_dict(sg, f"{w}.references.{axis}[{k}]") for k, sg in enumerate(segs)))
        changes["references"] = tuple(refs.values())
    if "disturbances" in data:
        raw = data["disturbances"]
        if not isinstance(raw, list):
            raise ConfigError(f"{w}.disturbances", "must be a list of tables")
        dist = []
        allowed = {f.name for f in fields(Disturbance)}
        for k, d in enumerate(raw):
            dw = f"{w}.disturbances[{k}]"
            if not isinstance(d, Mapping):
                raise ConfigError(dw, "must be a table {axis, amplitude, omega, start, phase}")
            reject_unknown_keys(d, allowed, dw)
            for key in ("axis", "amplitude", "omega"):
                if key not in d:
                    raise ConfigError(f"{dw}.{key}", "is required")
            d = dict(d)
            if "frequency" in d:
                d["frequency"] = frequency_from_dict(d["frequency"], f"{dw}.frequency")
            dist.append(Disturbance(**d))
        changes["disturbances"] = tuple(dist)
    if "noise" in data:
        raw = data["noise"]
        if raw is False:
            changes["noise"] = None
        elif isinstance(raw, Mapping):
            allowed = {f.name for f in fields(Noise)}
            reject_unknown_keys(raw, allowed, f"{w}.noise")
            kw = dict(raw)
            if "axes" in kw:
                if not isinstance(kw["axes"], list):
                    raise ConfigError(f"{w}.noise.axes", "must be a list of axis names")
                kw["axes"] = tuple(kw["axes"])
            changes["noise"] = Noise(**kw)
        else:
            raise ConfigError(f"{w}.noise", "must be a table {amplitude, axes, seed} or false")
    for key in ("initial_pose", "initial_rates", "metrics_window"):
        if key in data:
            if not isinstance(data[key], list):
                raise ConfigError(f"{w}.{key}", "must be a list of numbers")
            changes[key] = tuple(data[key])
    # a preset's expected failures are its own: a table built on it declares its own
    changes["expected_failures"] = _expected_failures(data.get("expected_failures", []),
                                                      f"{w}.expected_failures")
    plant = plant if plant is not None else base.plant
    if "plant" in data:
        plant = plant_from_dict(data["plant"], base=plant, where=f"{w}.plant")
    changes["plant"] = plant
    return validate_scenario(replace(base, **changes), w)


def _expected_failures(raw: Any, where: str) -> tuple[ExpectedFailure, ...]:
    """``expected_failures = [{match = "...", reason = "..."}]``: failures the scenario
    exists to show, each a non-empty text its message contains and a non-empty reason."""
    if not isinstance(raw, list):
        raise ConfigError(where, "must be a list of tables {match, reason}")
    out = []
    for k, item in enumerate(raw):
        iw = f"{where}[{k}]"
        if not isinstance(item, Mapping):
            raise ConfigError(iw, "must be a table {match, reason}")
        reject_unknown_keys(item, {"match", "reason"}, iw)
        for key in ("match", "reason"):
            if not (isinstance(item.get(key), str) and item[key].strip()):
                raise ConfigError(f"{iw}.{key}", "must be a non-empty string")
        out.append(ExpectedFailure(item["match"], item["reason"]))
    return tuple(out)


def config_plant(raw: Mapping[str, Any] | None) -> PlantSpec | None:
    """The CONFIG's top-level ``[plant]`` table as a :class:`PlantSpec`, or None without one.

    Examples
    --------
    >>> config_plant({"plant": {"model": "rigid-body"}}).model
    'rigid-body'
    >>> config_plant({}) is None
    True
    """
    if raw is None or "plant" not in raw:
        return None
    return plant_from_dict(raw["plant"], where="plant")


def scenarios_from_config(raw: Mapping[str, Any] | None) -> dict[str, Scenario]:
    """The user's scenarios of a parsed TOML config (its ``[scenarios.NAME]`` tables)."""
    table = (raw or {}).get("scenarios", {})
    if not isinstance(table, Mapping):
        raise ConfigError("scenarios", "must be a table of [scenarios.NAME] tables")
    plant = config_plant(raw)
    return {name: scenario_from_dict(name, data, plant=plant) for name, data in table.items()}


def list_scenarios(raw: Mapping[str, Any] | None = None) -> dict[str, Scenario]:
    """Every scenario available: the presets, then (overriding) the config's own.

    The CONFIG's ``[plant]`` table (:func:`config_plant`) is the plant of every scenario
    without its own.
    """
    plant = config_plant(raw)
    presets = PRESETS if plant is None else {
        k: s if s.plant is not None else replace(s, plant=plant) for k, s in PRESETS.items()}
    return {**presets, **scenarios_from_config(raw)}


def get_scenario(name: str, raw: Mapping[str, Any] | None = None, **overrides) -> Scenario:
    """The scenario ``name`` (a preset or one of the config's), with field ``overrides``.

    Raises
    ------
    ConfigError
        Unknown name, or an override that makes the scenario invalid.
    """
    available = list_scenarios(raw)
    if name not in available:
        raise ConfigError("scenario",
                          f"unknown scenario {name!r}; available: {', '.join(available)}")
    s = available[name]
    changes = {k: v for k, v in overrides.items() if v is not None}
    if changes:
        s = replace(s, **changes)
    return validate_scenario(s, "scenario")
