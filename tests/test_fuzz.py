"""Fuzzed configs never crash: a bad one is ``error: FIELD: …`` and exit 2, nothing written.

1,000 seeded mutations of the paper's config and of the README example (wrong
types, signs, NaN, ±Inf, 1e308, 1e-300, missing and extra keys, wrong table shapes,
strings where numbers go, huge lists, gains left to the tuner) are validated by
:func:`~vdva_design.config.design_from_dict` and the ``[tuning]`` validators; a
seeded subset runs through the real ``vdva design`` (click's CliRunner).
"""

from __future__ import annotations

import copy
import math
import random
import re
import tomllib
from pathlib import Path

import pytest
import tomli_w
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.config import design_from_dict, design_to_dict, design_to_toml
from vdva_design.design import AXES, ConfigError, paper_design
from vdva_design.tuning.options import tuning_options, validate_options, validate_requests

ROOT = Path(__file__).resolve().parents[1]
COUNT = 1000
SEED = 20220235

#: Values that break naive validation.
NASTY = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-300, -1e-300, 0.0, 0, -1.0, -1,
         "5.0", "heavy", True, False, [], {}, [1.0, 2.0], {"value": 1.0}, 2**62, -(2**62),
         1e-12, 1e12, 1e30]


def _paper_config() -> dict:
    return design_to_dict(paper_design())


def _readme_config() -> dict:
    block = re.search(r"```toml\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    return tomllib.loads(block)


def _leaves(node, path=()):
    """Every (path, value) below ``node``; paths index dicts by key and lists by position."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for key, value in items:
        yield (*path, key), value
        if isinstance(value, dict | list) and len(value) < 50:
            yield from _leaves(value, (*path, key))


def _parent(root, path):
    node = root
    for key in path[:-1]:
        node = node[key]
    return node


def _numberish(rng: random.Random, value):
    """A value of the same kind scaled wildly, or a nasty one."""
    if isinstance(value, int | float) and not isinstance(value, bool) and rng.random() < 0.5:
        return value * 10.0 ** rng.randint(-15, 15) * rng.choice((1, 1, -1))
    return copy.deepcopy(rng.choice(NASTY))


def _mutate(rng: random.Random, cfg: dict) -> None:
    """Apply one random mutation to ``cfg`` in place."""
    kind = rng.choice(("value", "value", "value", "delete", "extra", "shape", "huge",
                       "tuning", "tuning", "gains", "absorber"))
    leaves = list(_leaves(cfg))
    if kind == "value" and leaves:
        path, value = rng.choice(leaves)
        _parent(cfg, path)[path[-1]] = _numberish(rng, value)
    elif kind == "delete" and leaves:
        path, _ = rng.choice(leaves)
        parent = _parent(cfg, path)
        if isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent.pop(path[-1])
    elif kind == "extra":
        tables = [cfg] + [v for _, v in leaves if isinstance(v, dict)]
        rng.choice(tables)[rng.choice(("masss", "beta2", "omega", "x", "seed", "pi"))] = \
            _numberish(rng, 1.0)
    elif kind == "shape" and leaves:
        path, value = rng.choice([(p, v) for p, v in leaves if isinstance(v, dict | list)]
                                 or leaves)
        _parent(cfg, path)[path[-1]] = rng.choice(
            ([] if isinstance(value, dict) else {}, 3.0, "table", [[1.0]], [{"a": 1}]))
    elif kind == "huge":
        axis = rng.choice(AXES)
        n = rng.choice((5, 50, 1000))
        big = rng.choice((
            ("axes", axis, "absorbers", [{"omega": 1.0 + k, "mass": 0.1} for k in range(n)]),
            ("vehicle", "inertia", [0.01] * n),
            ("controller", "max_torque", [1.0] * n),
            ("tuning", "place", {axis: {"poles": [[-1.0 - k, 0.0] for k in range(n)]}}),
        ))
        node = cfg
        for key in big[:-2]:
            node = node.setdefault(key, {}) if isinstance(node, dict) else node
        if isinstance(node, dict):
            node[big[-2]] = big[-1]
    elif kind == "tuning":
        table = cfg.setdefault("tuning", {})
        if not isinstance(table, dict):
            return
        key = rng.choice(("method", "starts", "seed", "damping_weight", "bounds", "place"))
        axis = rng.choice(AXES)
        table[key] = {
            "method": rng.choice(("paper", "place", "optimal", "optimal", "fastest", 3)),
            "starts": rng.choice((1, 4, 0, -3, 10**9, 2.5, "many", math.nan)),
            "seed": rng.choice((0, 7, -1, 2**63 - 1, 1.5, "x")),
            "damping_weight": rng.choice((0.0, 0.5, 1.0, -0.1, math.nan, math.inf)),
            "bounds": rng.choice((
                {rng.choice(("beta0_min", "beta1_max", "effort_max", "damping_min")):
                 _numberish(rng, rng.choice((1.0, 50.0, 0.5)))},
                {axis: {rng.choice(("beta0_min", "beta1_max", "effort_max", "damping_min",
                                    "zeta")): _numberish(rng, 10.0)}},
                {axis: 3.0}, "loose")),
            "place": rng.choice((
                {axis: {"omega_n": _numberish(rng, 10.0), "zeta": rng.choice((1.0, 0.7, 1e3))}},
                {axis: {"omega_n": 10.0, "zeta": 1.0, "separation": _numberish(rng, 2.0)}},
                {axis: {"poles": [[-4.0, 0.0], [-5.0, 0.0], [-6.0, 1.0], [-6.0, -1.0]]}},
                {axis: {"poles": [[_numberish(rng, -4.0), 0.0], -5.0, -6.0, -7.0]}},
                {axis: {"poles": [[-1e-300, 0.0], -5.0, [-6.0, 1e308], -7.0]}},
                {axis: "fast"}, {"w": {"omega_n": 1.0, "zeta": 1.0}})),
        }[key]
    elif kind == "gains":
        # Leave the gains of an axis to the tuner (item: gains optional for place/optimal).
        axes = cfg.setdefault("axes", {})
        if isinstance(axes, dict):
            axis = rng.choice(AXES)
            table = axes.setdefault(axis, {"absorbers": [{"omega": 7.0}]})
            if isinstance(table, dict):
                for key in ("beta0", "beta1", "omega_n", "zeta"):
                    table.pop(key, None)
                if rng.random() < 0.7 and isinstance(cfg.get("tuning"), dict):
                    cfg["tuning"]["method"] = rng.choice(("place", "optimal"))
    elif kind == "absorber":
        axes = cfg.get("axes")
        if isinstance(axes, dict):
            axis = rng.choice(AXES)
            table = axes.setdefault(axis, {"beta0": 25.0, "beta1": 1.0})
            if isinstance(table, dict):
                entry = {"omega": _numberish(rng, 9.0)}
                if rng.random() < 0.6:
                    entry["mass"] = _numberish(rng, 0.3)
                absorbers = table.setdefault("absorbers", [])
                if isinstance(absorbers, list):
                    absorbers.append(entry)


def fuzzed_configs(count: int = COUNT, seed: int = SEED) -> list[dict]:
    """``count`` seeded mutants, alternating between the paper and the README config."""
    rng = random.Random(seed)
    bases = (_paper_config(), _readme_config())
    out = []
    for k in range(count):
        cfg = copy.deepcopy(bases[k % 2])
        for _ in range(rng.choice((1, 1, 2, 3))):
            _mutate(rng, cfg)
        out.append(cfg)
    return out


def _validate(raw: dict):
    """(design, options) of ``raw`` as ``vdva design`` validates them; ConfigError if bad."""
    design = design_from_dict(raw)
    options = tuning_options(raw.get("tuning"))
    method = options.get("method", design.tuning)
    validate_options(design, method, options.get("bounds"), options.get("damping_weight", 0.0),
                     options.get("starts", 16), options.get("seed", 0))
    if method == "place":
        validate_requests(design, options.get("poles") or {}, options.get("spec") or {})
    return design, options


@pytest.fixture(scope="module")
def configs():
    return fuzzed_configs()


@pytest.fixture(scope="module")
def verdicts(configs):
    """Per config: None when valid, else the ConfigError; any other exception fails here."""
    out = []
    for k, raw in enumerate(configs):
        try:
            _validate(raw)
        except ConfigError as exc:
            out.append(exc)
        except Exception as exc:            # any other exception is the bug sought
            pytest.fail(f"config {k} raised {type(exc).__name__}: {exc}\n{raw!r}")
        else:
            out.append(None)
    return out


def test_fuzzed_configs_validate_or_name_a_field(configs, verdicts):
    valid = [raw for raw, v in zip(configs, verdicts, strict=True) if v is None]
    errors = [v for v in verdicts if v is not None]
    assert 0.2 * COUNT < len(errors) < 0.9 * COUNT      # both outcomes well represented
    for exc in errors:
        assert exc.field and exc.message and "\n" not in str(exc)
    for raw in valid:                                   # a valid design round-trips
        design = design_from_dict(raw)
        assert design_from_dict(tomllib.loads(design_to_toml(design))) == design


def test_gains_left_to_the_tuner():
    table = {"absorbers": [{"omega": 7.0}]}
    for method in ("place", "optimal"):
        d = design_from_dict({"tuning": {"method": method}, "axes": {"x": table}})
        paper = paper_design().axes["x"]
        assert (d.axes["x"].beta0, d.axes["x"].beta1) == (paper.beta0, paper.beta1)
        assert d.axes["x"].absorbers[0].mass == pytest.approx(0.98 / 2)
    with pytest.raises(ConfigError) as err:
        design_from_dict({"axes": {"x": table}})
    assert err.value.field == "axes.x.absorbers[0].mass"
    assert "required with [tuning] method = 'paper'" in err.value.message
    # with "paper", gains not given keep the paper's (the README's promise on defaults)
    d = design_from_dict({"axes": {"x": {"absorbers": [{"omega": 7.0, "mass": 0.5}]}}})
    assert (d.axes["x"].beta0, d.axes["x"].beta1) == (paper.beta0, paper.beta1)
    with pytest.raises(ConfigError) as err:
        design_from_dict({"axes": {"x": {"beta0": 1.0, "absorbers": []}}})
    assert err.value.field == "axes.x.beta1" and err.value.message == "is required with beta0"


def _run_cli(tmp_path: Path, k: int, raw: dict):
    """Run ``vdva design`` on config ``k``; assert the exit-code contract."""
    cfg = tmp_path / f"fuzz{k}.toml"
    cfg.write_text(tomli_w.dumps(raw))
    out = tmp_path / f"fuzz{k}.out.toml"
    args = ["design", str(cfg), "--out", str(out)]
    try:
        design, options = _validate(raw)
    except ConfigError:
        pass
    else:
        method = options.get("method", design.tuning)
        if method == "optimal" and max(design.absorber_counts()) > 1:
            # the multistart optimiser takes tens of seconds per such axis (test_tuning
            # covers it): run the same config with the fast exact placement instead
            args += ["--method", "place"]
    result = CliRunner().invoke(main, args)
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"config {k} crashed:\n{tomli_w.dumps(raw)}\n{result.stderr}")
    assert result.exit_code in (0, 1, 2), result.output
    if result.exit_code == 2:
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and re.match(r"error: [^:\s][^:]*: \S", lines[0]), result.stderr
        assert not out.exists()
    else:
        assert out.exists()
    return result.exit_code


def _serialisable(raw: dict) -> bool:
    try:
        tomllib.loads(tomli_w.dumps(raw))
    except (TypeError, ValueError):
        return False
    return True


def _cli_subset(configs, count: int, seed: int):
    candidates = [k for k, raw in enumerate(configs) if _serialisable(raw)]
    return random.Random(seed).sample(candidates, count)


def test_fuzzed_configs_through_the_cli_quick(tmp_path, configs, verdicts):
    codes = [_run_cli(tmp_path, k, configs[k]) for k in _cli_subset(configs, 8, 1)]
    assert set(codes) <= {0, 1, 2}


@pytest.mark.slow
def test_fuzzed_configs_through_the_cli(tmp_path, configs, verdicts):
    codes = [_run_cli(tmp_path, k, configs[k]) for k in _cli_subset(configs, 40, 2)]
    assert 2 in codes and (0 in codes or 1 in codes)
