"""One verdict for every command: findings, expected failures, exit codes."""

import pytest
from click.testing import CliRunner
from test_rigid_check import DEFECT_CONFIG

from vdva_design.analysis.verdict import Finding, Verdict
from vdva_design.cli import main
from vdva_design.design import ConfigError
from vdva_design.scenarios.parse import get_scenario, scenario_from_dict
from vdva_design.scenarios.scenario import ExpectedFailure


def test_a_failure_fails_and_an_expected_one_is_listed_apart():
    rule = ExpectedFailure("separation", "published gains")
    v = Verdict("design `d`").add("design check", ["time-scale separation 4.2 (< 5)", "x: unstable"], [rule])
    assert not v.ok and v.exit_code == 1
    assert [f.message for f in v.failures()] == ["x: unstable"]
    assert [f.expected for f in v.expected()] == ["published gains"]
    assert v.headline().startswith("NOT READY: 1 failure — design check: x: unstable")
    assert v.lines() == ["FAIL design check: x: unstable",
                         "EXPECTED design check: time-scale separation 4.2 (< 5) — expected: published gains"]
    only = Verdict("design `d`").add("design check", ["time-scale separation 4.2 (< 5)"], [rule])
    assert only.ok and only.exit_code == 0 and "except 1 expected failure" in only.headline()
    assert Verdict("design `d`").headline() == "every proof and check holds"


def test_findings_are_kept_once_in_order():
    v = Verdict("d", (Finding("a", "1"), Finding("b", "2"), Finding("a", "1")))
    assert [(f.source, f.message) for f in v.findings] == [("a", "1"), ("b", "2")]
    assert v.to_dict()["failures"] == [{"source": "a", "message": "1", "expected": None},
                                       {"source": "b", "message": "2", "expected": None}]


def test_the_paper_2_scenarios_declare_what_they_exist_to_show():
    """The published gains' separation on every case; on the disturbed, absorbers-on cases the
    rigid body's divergence when it diverges even undisturbed (the trajectory's own demand, and
    Eq. 23's noise), never a divergence the disturbances cause."""
    for name in ("paper-2.1", "paper-2.2", "paper-2.3", "paper-2.4"):
        rules = get_scenario(name).expected_failures
        assert rules[0].match == "time-scale separation of attitude over position loops", name
        assert "Section 4.2" in rules[0].reason
        rigid = [r.match for r in rules[1:]]
        assert rigid == (["Without any disturbance the same flight diverges too"]
                         if name in ("paper-2.3", "paper-2.4") else []), name
    assert get_scenario("paper-1-disturbed").expected_failures == ()


def test_a_config_scenario_declares_its_own_and_does_not_inherit_the_presets():
    based = scenario_from_dict("mine", {"base": "paper-2.3", "design": "config"})
    assert based.expected_failures == ()       # the preset's reason is about the paper's gains
    own = scenario_from_dict("mine", {"base": "paper-2.3", "expected_failures": [
        {"match": "rejection", "reason": "shows the loss"}]})
    assert own.expected_failures == (ExpectedFailure("rejection", "shows the loss"),)


@pytest.mark.parametrize("value, field", [
    ("x", "scenarios.s.expected_failures"),
    ([{"match": "a"}], "scenarios.s.expected_failures[0].reason"),
    ([{"match": "", "reason": "r"}], "scenarios.s.expected_failures[0].match"),
    ([{"match": "a", "reason": "r", "why": 1}], "scenarios.s.expected_failures[0].why"),
])
def test_bad_expected_failures_name_the_field(value, field):
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict("s", {"expected_failures": value})
    assert exc.value.field == field


def test_design_exit_code_follows_the_verdict():
    res = CliRunner().invoke(main, ["design", "paper-2"])
    assert res.exit_code == 1
    assert "NOT READY: 1 failure — design check: time-scale separation" in res.output
    ok = CliRunner().invoke(main, ["design"])
    assert ok.exit_code == 0 and "verdict: every check holds" in ok.output


def test_simulate_lists_a_declared_failure_and_exits_0(tmp_path):
    res = CliRunner().invoke(main, ["simulate", "--scenario", "paper-2.1", "--duration", "0.5",
                                    "--no-plots", "--no-baseline", "--out", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output
    assert "EXPECTED design check: time-scale separation" in res.output
    assert "except 1 expected failure" in res.output


@pytest.mark.slow
def test_design_of_a_declared_rigid_body_it_cannot_fly_exits_1_with_the_cause(tmp_path):
    """The paper vehicle, optimal, τ_m = 10 ms, ``[plant] model = "rigid-body"``, the disturbed hover
    with its yaw torque inside the rotors' authority: ``vdva design`` flies it and exits 1 with the
    cause (a negative rotor force of Eq. 1, the wrench, the disturbance acting), not "passes"."""
    cfg = tmp_path / "defect.toml"
    cfg.write_text(DEFECT_CONFIG)
    res = CliRunner().invoke(main, ["design", str(cfg), "--out", str(tmp_path / "d.toml")])
    assert res.exit_code == 1, res.output
    line = next(x for x in res.output.splitlines() if x.strip().startswith("FAIL rigid body hover-yaw-005"))
    assert "negative force" in line and "τ = (" in line and "sin(" in line
    assert "every check holds" not in res.output


@pytest.mark.slow
def test_a_build_without_paper_1_flies_its_disturbed_scenario_on_the_rigid_body(tmp_path):
    """A CONFIG whose build flies only its own disturbed scenario: the rigid body flies it too, and
    the verdict says what it found there (the yaw torque beyond the rotors' authority, expected)."""
    cfg = tmp_path / "c.toml"
    cfg.write_text('[scenarios.short]\nbase = "paper-1-disturbed"\nduration = 17.0\n'
                   'metrics_window = [16.0, 17.0]\n'
                   '[build]\nscenarios = ["short"]\ncomparisons = []\nrobust_runs = 0\n')
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["build", str(cfg), "--out", str(out)])
    assert "short on the rigid body" in res.output                          # the progress line
    assert "EXPECTED rigid body short: τ_ψd = 1 sin(30 t) N·m from 16 s" in res.output
    head = (out / "reports" / "README.md").read_text().split("| axis |")[0]
    assert "**rigid body short**" in head
