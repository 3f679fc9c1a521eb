"""The CONFIG schema (vdva_design/config_schema) agrees with every parser, and what is
generated from it is current.

For every declared key: a config that sets it to its default (or example) is accepted by
the parsers and by the JSON Schema; a value just outside its declared range, of the wrong
type or not among its choices is rejected by the parser with a message naming the key (and
by the JSON Schema where the bound does not depend on other keys); an unknown key in every
table is rejected. The parsers' own declarations (dataclass fields and defaults, range
constants) are compared with the schema's.
"""

from __future__ import annotations

import inspect
import math
import re
import tomllib
from dataclasses import fields
from pathlib import Path

import jsonschema
import pytest

from vdva_design.config import design_from_dict, design_to_dict
from vdva_design.config_schema.render import child_table, json_schema, json_text, markdown_reference
from vdva_design.config_schema.schema import KEYS, PLACEHOLDERS, REFERENCE_AXES, TABLES, children
from vdva_design.config_schema.stage_keys import ROBUST_PARAMETERS
from vdva_design.config_schema.starter import starter_config
from vdva_design.design import ConfigError, ControllerSettings, EstimatorSettings, Vehicle, paper_design
from vdva_design.pipeline import robust_spec
from vdva_design.pipeline.build_options import COMPARISONS, DEFAULT_COMPARE_ON, build_options
from vdva_design.pipeline.plant_comparison import DEFAULT_PLANT_COMPARE_ON
from vdva_design.pipeline.robust_stage import BUILD_STUDY_RUNS
from vdva_design.scenarios import moving, plant
from vdva_design.scenarios.parse import config_plant, scenarios_from_config
from vdva_design.scenarios.references import SEGMENT_KINDS
from vdva_design.scenarios.scenario import REFERENCE_AXES as SCENARIO_REFERENCE_AXES
from vdva_design.scenarios.scenario import Disturbance, Noise, Scenario
from vdva_design.tuning import options
from vdva_design.tuning.options import tuning_options, validate_options, validate_requests
from vdva_design.tuning.resolve import resolve_scenario
from vdva_design.tuning.tune import tune

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = sorted({*ROOT.glob("examples/*.toml"), *ROOT.glob("tests/**/*.toml")})
VALIDATOR = jsonschema.Draft202012Validator(json_schema())
LEAVES = [k for k in KEYS if k.type not in TABLES or k.type.endswith("or table")]


# --------------------------------------------------------------------------- a config per key

def _names(key, kind: str | None) -> dict[str, str]:
    """The placeholder values a config of ``key`` uses (PARAM: an integer one for integers)."""
    param = "delay_samples" if kind == "integers" or "integer" in key.type else "mass_error"
    return {"AXIS": "x", "REF_AXIS": "z", "NAME": "s", "PARAM": param}


def _concrete(path: str, names: dict) -> str:
    return ".".join((names.get(p.removesuffix("[]"), p.removesuffix("[]")) + "[0]")
                    if p.endswith("[]") else names.get(p, p) for p in path.split("."))


def _set(raw: dict, path: str, value) -> None:
    node = raw
    parts = path.split(".")
    for part in parts[:-1]:
        m = re.fullmatch(r"(.+)\[0\]", part)
        node = node.setdefault(m.group(1), [{}])[0] if m else node.setdefault(part, {})
    node[parts[-1]] = value


def _siblings(key, kind: str | None, names: dict) -> dict[str, object]:
    """Concrete path → value of what the table of ``key`` (and each table above) needs."""
    out = {}
    table = key.table
    while table:
        for k in children(table):
            if k is key or not (k.required or k.name in ("kind", "dist")):
                continue
            if k.kinds and kind not in k.kinds:
                continue
            value = kind if k.name in ("kind", "dist") and k.table == key.table else k.value("x")
            if kind == "integers" and k.name in ("low", "high"):
                value = {"low": 0, "high": 1}[k.name]
            if k.name in ("kind", "dist") and k.table != key.table:
                value = k.choices[0]
            if value is not None:
                out[_concrete(k.path, names)] = value
        table = ".".join(table.split(".")[:-1])
    return out


def _context(key) -> dict[str, object]:
    """What the key needs elsewhere in the CONFIG (a moving absorber, the place method, …)."""
    p = key.path
    ab = "axes.x.absorbers[0]"
    if p.startswith("axes.AXIS.absorbers[].estimator"):
        return {f"{ab}.omega": 5.0, f"{ab}.mass": 0.49, f"{ab}.source": "estimate",
                f"{ab}.omega_min": 4.0, f"{ab}.omega_max": 6.0}
    if p.startswith("axes.AXIS.absorbers[].") and key.name in ("harmonic", "omega_min", "omega_max",
                                                               "stiffness_law"):
        return {f"{ab}.omega": 5.0, f"{ab}.mass": 0.49, f"{ab}.source": "rotor",
                f"{ab}.harmonic": 1.0, f"{ab}.omega_min": 4.0, f"{ab}.omega_max": 6.0}
    if p.startswith("axes.AXIS.absorbers[]."):
        return {f"{ab}.omega": 5.0, f"{ab}.mass": 0.49}
    if p in ("axes.AXIS.omega_n", "axes.AXIS.zeta"):
        return {"axes.x.omega_n": 5.0, "axes.x.zeta": 0.1}
    if p in ("axes.AXIS.beta0", "axes.AXIS.beta1"):
        return {"axes.x.beta0": 25.0, "axes.x.beta1": 1.0}
    if p.startswith("tuning.place.AXIS.") and key.name != "poles":
        return {"tuning.method": "place", "tuning.place.x.omega_n": 20.0, "tuning.place.x.zeta": 1.0}
    if p.startswith("tuning.place."):
        return {"tuning.method": "place"}
    if p.startswith("robust."):
        return {"robust.plant": "rigid-body"}
    if p in ("build.compare_on", "build.plant_compare_on"):
        return {"build.scenarios": ["paper-1", "paper-1-disturbed"]}
    return {}


def _config(key, value, kind: str | None = None) -> tuple[dict, str]:
    """(a CONFIG that sets ``key`` to ``value``, the key's concrete path)."""
    tag = key.name in ("kind", "dist") and bool(key.choices)
    kind = kind or (key.kinds[0] if key.kinds else value if tag else None)
    names = _names(key, kind)
    raw: dict = {}
    for path, v in {**_context(key), **_siblings(key, kind, names)}.items():
        _set(raw, path, v)
    path = _concrete(key.path, names)
    _set(raw, path, value)
    return raw, path


def _parse(raw: dict) -> None:
    """Every parser of a CONFIG, as the commands call them (the tuners' checks, not the tuners)."""
    design = design_from_dict(raw)
    opts = tuning_options(raw.get("tuning"))
    validate_options(design, opts.get("method", design.tuning), opts.get("bounds"),
                     opts.get("damping_weight", 0.0), opts.get("starts", 16), opts.get("seed", 0))
    if opts.get("method", design.tuning) == "place":
        validate_requests(design, opts.get("poles", {}), opts.get("spec", {}))
    config_plant(raw)
    for scenario in scenarios_from_config(raw).values():
        resolve_scenario(scenario)      # its design preset is read when flown without CONFIG
    build_options(raw, True)
    robust_spec.robust_spec_from_dict(raw.get("robust"))


def _kinds(key) -> list[str | None]:
    return list(key.kinds) or [None]


@pytest.mark.parametrize("key", LEAVES, ids=[f"{k.path}{k.kinds or ''}" for k in LEAVES])
def test_every_key_at_its_default_is_accepted(key):
    for kind in _kinds(key):
        value = key.value("x")
        if kind == "integers" and key.name in ("low", "high"):
            value = {"low": 0, "high": 1}[key.name]
        assert value is not None, f"{key.path}: neither a default nor an example"
        raw, _ = _config(key, value, kind)
        _parse(raw)
        assert VALIDATOR.is_valid(raw), [e.message for e in VALIDATOR.iter_errors(raw)]


def _outside(key) -> list:
    """Values just outside the key's static range (or choices), and of the wrong type."""
    out = []
    if key.choices:
        out.append(["no-such-choice"] if key.type == "string[]" else "no-such-choice")
    if key.type == "string" and key.low is not None:
        out += [""] + ([] if key.high is None else ["n" * (key.high + 1)])
    if key.type.split()[0] in ("float", "integer", "float[3]", "float[6]"):
        integer = key.type.startswith("integer")
        if key.low is not None:
            step = 1 if integer else 1e-9 * max(1.0, abs(key.low))
            out.append(key.low if key.low_open else key.low - step)
        if key.high is not None and math.isfinite(key.high):
            step = 1 if integer else 1e-9 * max(1.0, abs(key.high))
            out.append(key.high if key.high_open else key.high + step)
        out.append("a string")
    n = int(key.type[-2]) if key.type[-2:-1].isdigit() else 0
    return [[v] * n if n and not isinstance(v, str) else v for v in out]


CHECKED = [k for k in LEAVES if _outside(k)]


@pytest.mark.parametrize("key", CHECKED, ids=[f"{k.path}{k.kinds or ''}" for k in CHECKED])
def test_a_value_outside_the_schema_is_rejected_naming_the_key(key):
    for kind in _kinds(key):
        for value in _outside(key):
            raw, path = _config(key, value, kind)
            with pytest.raises(ConfigError) as err:
                _parse(raw)
            field = err.value.field
            assert field.startswith(path.removesuffix("[0]")), (value, str(err.value))
            static = not (key.inf_ok and isinstance(value, float) and value > 0) and \
                "parameter's range" not in key.bound
            if static:
                assert not VALIDATOR.is_valid(raw), (path, value)


TABLE_PATHS = sorted({"", *(child_table(k) for k in KEYS if k.type in TABLES)} - {"scenarios"})


@pytest.mark.parametrize("table", TABLE_PATHS)
def test_an_unknown_key_is_rejected_in_every_table(table):
    leaves = [k for k in children(table) if k.type not in TABLES and k.name not in PLACEHOLDERS]
    if leaves:
        raw, path = _config(leaves[0], leaves[0].value("x"))
        where = ".".join(path.split(".")[:-1])
    else:                                          # a table of axes: no_such_key is no axis
        raw, where = {}, _concrete(table, _names(KEYS[0], None))
    _set(raw, f"{where}.no_such_key" if where else "no_such_key", 1.0)
    with pytest.raises(ConfigError) as err:
        _parse(raw)
    assert "no_such_key" in err.value.field, str(err.value)
    assert not VALIDATOR.is_valid(raw)


# --------------------------------------------------------------------------- the parsers' own declarations

def _names_in(table: str, kind: str | None = None) -> set[str]:
    return {k.name for k in children(table) if kind is None or not k.kinds or kind in k.kinds}


def test_the_tables_hold_the_dataclasses_fields():
    est = "axes.AXIS.absorbers[].estimator"
    assert _names_in("vehicle") == {f.name for f in fields(Vehicle)}
    assert _names_in("controller") == {f.name for f in fields(ControllerSettings)}
    assert _names_in(est) == {f.name for f in fields(EstimatorSettings)}
    assert _names_in("plant") == {f.name for f in fields(plant.PlantSpec)}
    # the parser also accepts a scenario's `name` and ignores it (the table's name wins)
    assert _names_in("scenarios.NAME") | {"name"} == {f.name for f in fields(Scenario)} | {"base"}
    assert _names_in("scenarios.NAME.disturbances[]") == {f.name for f in fields(Disturbance)}
    assert _names_in("scenarios.NAME.noise") == {f.name for f in fields(Noise)}
    for kind, cls in SEGMENT_KINDS.items():
        assert _names_in("scenarios.NAME.references.REF_AXIS[]", kind) == \
            {"kind"} | {f.name for f in fields(cls)}
    for kind, cls in moving.FREQUENCY_KINDS.items():
        assert _names_in("scenarios.NAME.disturbances[].frequency", kind) == \
            {"kind"} | {f.name for f in fields(cls)}
    assert [p.name for p in robust_spec.PARAMETERS] == list(ROBUST_PARAMETERS)
    assert PLACEHOLDERS["REF_AXIS"] == REFERENCE_AXES == SCENARIO_REFERENCE_AXES


def _default(path: str):
    return next(k for k in KEYS if k.path == path).default


def test_the_defaults_and_ranges_are_the_parsers():
    for f in fields(plant.PlantSpec):
        want = getattr(plant.PlantSpec(), f.name)
        assert _default(f"plant.{f.name}") == (list(want) if isinstance(want, tuple) else want)
    for f in fields(Noise):
        want = getattr(Noise(), f.name)
        assert _default(f"scenarios.NAME.noise.{f.name}") == (list(want) if isinstance(want, tuple) else want)
    s = Scenario("s")
    for name in ("description", "absorbers", "duration", "step"):
        assert _default(f"scenarios.NAME.{name}") == getattr(s, name)
    assert _default("scenarios.NAME.initial_rates") == list(s.initial_rates)
    spec = robust_spec.RobustSpec()
    for name in ("runs", "seed", "scenario", "attenuation", "bound_position", "bound_angle"):
        assert _default(f"robust.{name}") == getattr(spec, name)
    for p in robust_spec.PARAMETERS:
        kind, unit, low, high, _ = ROBUST_PARAMETERS[p.name]
        assert (kind == "integer", unit or "1", low, high) == (p.integer, p.unit, p.low, p.high)
    signature = inspect.signature(tune).parameters
    for name in ("damping_weight", "starts", "seed"):
        assert _default(f"tuning.{name}") == signature[name].default
    key = {k.path: k for k in KEYS}
    assert key["tuning.starts"].high == options.STARTS_MAX
    assert key["tuning.seed"].high == options.SEED_MAX == key["robust.seed"].high
    assert (key["tuning.bounds.effort_max"].low, key["tuning.bounds.effort_max"].high) == options.EFFORT_RANGE
    assert (key["tuning.place.AXIS.zeta"].low, key["tuning.place.AXIS.zeta"].high) == options.ZETA_RANGE
    assert (key["tuning.place.AXIS.separation"].low,
            key["tuning.place.AXIS.separation"].high) == options.SEPARATION_RANGE
    assert {f"tuning.bounds.{b}" for b in options.BOUND_KEYS} <= set(key)
    assert key["tuning.method"].choices == options.METHODS
    assert key["plant.model"].choices == plant.PLANT_MODELS
    assert key["plant.mass_error"].high == plant.RELATIVE_ERROR_MAX
    assert key["plant.delay_samples"].high == plant.DELAY_SAMPLES_MAX
    assert key["robust.PARAM.dist"].choices == robust_spec.DISTRIBUTIONS
    assert key["robust.attenuation"].choices == robust_spec.ATTENUATION_BASELINES
    assert key["build.comparisons"].choices == COMPARISONS == tuple(key["build.comparisons"].default)
    assert key["build.robust_runs"].default == BUILD_STUDY_RUNS
    assert key["build.compare_on"].example == DEFAULT_COMPARE_ON
    assert key["build.plant_compare_on"].example == DEFAULT_PLANT_COMPARE_ON
    rate = "scenarios.NAME.disturbances[].frequency.rate"
    assert (key[rate].low, key[rate].high) == (-moving.MAX_RATE, moving.MAX_RATE)
    assert key["scenarios.NAME.disturbances[].frequency.range"].high == moving.MAX_RANGE


# --------------------------------------------------------------------------- the generated files

def test_docs_config_md_is_current():
    """Regenerate with ``python3 -m vdva_design.config_schema --markdown > docs/config.md``."""
    assert (ROOT / "docs" / "config.md").read_text(encoding="utf-8") == markdown_reference()


def test_the_json_schema_is_current_and_valid():
    """Regenerate with ``python3 -m vdva_design.config_schema --json-schema >
    docs/vdva-config.schema.json``."""
    assert (ROOT / "docs" / "vdva-config.schema.json").read_text(encoding="utf-8") == json_text()
    jsonschema.Draft202012Validator.check_schema(json_schema())


def test_no_generated_file_names_a_path_outside_the_repository():
    for text in (markdown_reference(), json_text(), starter_config("q")):
        assert "/work" not in text and "/tmp" not in text and "issue" not in text.lower()


@pytest.mark.parametrize("path", CONFIGS, ids=[str(p.relative_to(ROOT)) for p in CONFIGS])
def test_the_json_schema_accepts_every_config_of_the_repository(path):
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    assert VALIDATOR.is_valid(raw), [e.message for e in VALIDATOR.iter_errors(raw)]


def test_the_json_schema_accepts_the_design_files_and_the_starter():
    for raw in (design_to_dict(paper_design()), design_to_dict(paper_design(2)),
                tomllib.loads(starter_config("q", {"vehicle.mass": 1.5}))):
        assert VALIDATOR.is_valid(raw), [e.message for e in VALIDATOR.iter_errors(raw)]


def test_the_json_schema_rejects_an_unknown_key_and_an_out_of_range_value():
    assert CONFIGS, "no CONFIG in the repository to start from"
    raw = tomllib.loads(CONFIGS[0].read_text(encoding="utf-8"))
    assert not VALIDATOR.is_valid({**raw, "vehicle": {**raw["vehicle"], "masss": 1.0}})
    assert not VALIDATOR.is_valid({**raw, "vehicle": {**raw["vehicle"], "mass": -1.0}})
    assert not VALIDATOR.is_valid({**raw, "tunning": {}})
