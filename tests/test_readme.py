"""The README stays true: its config example is valid and its verdict excerpt is the report's."""

import doctest
import re
import textwrap
import tomllib
from pathlib import Path

import pytest

from vdva_design.config import design_from_dict
from vdva_design.design import AXES, ConfigError, paper_design
from vdva_design.pipeline.build_options import configured_scenarios
from vdva_design.pipeline.robust_spec import robust_spec_from_dict
from vdva_design.scenarios.parse import get_scenario

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _toml_blocks() -> list[str]:
    return re.findall(r"```toml\n(.*?)```", README, re.S)


def test_config_example_is_a_valid_config():
    block = next(b for b in _toml_blocks() if 'name = "my-quad"' in b)
    raw = tomllib.loads(block)
    design = design_from_dict(raw)
    assert design.name == "my-quad" and design.controller.rate == 500.0
    assert len(design.axes["z"].absorbers) == 2
    for name in configured_scenarios(raw, config_given=True):
        assert get_scenario(name, raw).name == name


def test_robust_example_is_a_valid_table():
    block = next(b for b in _toml_blocks() if b.lstrip().startswith("[robust]"))
    spec = robust_spec_from_dict(tomllib.loads(textwrap.dedent(block))["robust"])
    assert spec.plant == "rigid-body" and spec.runs == 200
    assert set(spec.distributions) == {"mass_error", "motor_time_constant", "delay_samples",
                                       "disturbance_omega_error"}


def test_verdict_excerpt_matches_committed_report():
    report = (ROOT / "reports" / "README.md").read_text()
    rows = [line for line in README.splitlines() if line.startswith("| ") and "stable (ρ" in line]
    assert len(rows) == 3
    for row in rows:
        assert row in report, row


def test_quick_start_commands():
    block = re.search(r"## Quick start\n\n```sh\n(.*?)```", README, re.S).group(1).splitlines()
    assert block == ["python3 -m pip install -e '.[test]' && vdva build", "python3 -m pytest"]
    assert "python3 -m pytest\n" in (ROOT / ".ci" / "run").read_text()


def test_python_example_runs():
    """The README's Python section is a doctest of the public API."""
    block = re.search(r"## From Python\n.*?```python\n(.*?)```", README, re.S).group(1)
    test = doctest.DocTestParser().get_doctest(block, {}, "README", "README.md", 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert runner.failures == 0 and runner.tries >= 8


def test_expected_failures_example_is_a_valid_scenario():
    block = next(b for b in _toml_blocks() if "expected_failures" in b)
    scenario = get_scenario("my-case", tomllib.loads(block))
    assert scenario.expected_failures[0].match == "time-scale separation"


def test_defaults_promise_holds():
    """"Vehicle and controller fields, whole axes and an axis's gains not given keep the paper's
    values; … with method = "paper" [an absorber's mass] is required": each clause, as read."""
    text = " ".join(README.split())
    assert ("Vehicle and controller fields, whole axes and an axis's gains (β0, β1) not given keep "
            "the paper's values") in text
    paper = paper_design()
    d = design_from_dict({"vehicle": {"mass": 1.2}, "controller": {"rate": 500.0},
                          "axes": {"z": {"absorbers": [{"omega": 12.0, "mass": 0.1}]}}})
    assert d.vehicle.inertia == paper.vehicle.inertia and d.vehicle.mass == 1.2
    assert d.controller.tilt_limit == paper.controller.tilt_limit
    assert (d.axes["z"].beta0, d.axes["z"].beta1) == (paper.axes["z"].beta0, paper.axes["z"].beta1)
    assert all(d.axes[a] == paper.axes[a] for a in AXES if a != "z")
    with pytest.raises(ConfigError, match=r"axes\.z\.absorbers\[0\]\.mass: is required"):
        design_from_dict({"axes": {"z": {"absorbers": [{"omega": 12.0}]}}})
