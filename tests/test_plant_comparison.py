"""The build's rigid-body flight is a verdict: a design the rigid body cannot fly fails the build.

The case that made it one: the ``optimal`` tuning with ``controller.attitude_model =
"rigid-body"`` passes every check and flies Eq. 3, but on the rigid body in scenario 1 with
τ_φd = 0.3 sin 100t it diverges once the x manoeuvre tilts θ (≈ 7.5 s). The law is exact
(``tests/test_attitude_model.py``); what fails is the rotors. At tilt the inversion carries the
body-x harmonic into the ψ channel, (J_z/J_x) tan θ cos ψ τ_φd, that design's soft ψ loop
answers it with a 100 rad/s yaw torque of ≈ 0.4 |tan θ| N·m, and Eq. 1 then asks a rotor for a
negative force: the rotors' yaw authority is c·u ≈ 0.165 N·m. The same design with the paper's
attitude law, and the paper's gains with either law, fly it.
"""

from __future__ import annotations

from dataclasses import replace

import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.design import paper_design
from vdva_design.pipeline.build import build_options
from vdva_design.pipeline.plant_comparison import plant_comparison, plant_comparison_lines
from vdva_design.scenarios.parse import get_scenario
from vdva_design.tuning.tune import tune

#: Scenario 1 with its disturbances, cut after the x manoeuvre (7–10 s) and the divergence.
SHORT = replace(get_scenario("paper-1-disturbed"), duration=11.0, metrics_window=None)


@pytest.fixture(scope="module")
def optimal():
    return tune(paper_design(), "optimal").design


def _attitude(design, model):
    return replace(design, controller=replace(design.controller, attitude_model=model))


def test_rigid_body_divergence_is_a_failure_with_its_cause(optimal):
    """optimal + rigid-body attitude: the rigid body diverges; the failure names when Eq. 1 first
    asked a rotor for a negative force (during the manoeuvre, before the stop) and the wrench
    there; the yaw disturbance (1 N·m, beyond c·m g) was scaled within the authority first."""
    c = plant_comparison(_attitude(optimal, "rigid-body"), SHORT)
    assert not c.completed and c.scaled
    assert c.scenario == "paper-1-disturbed"          # the name kept: a scenario a user can run
    lim = c.negative_force
    stop = float(c.error.split("t = ")[1].split(" s")[0])
    assert 7.2 < lim.time < stop < 11.0
    assert lim.kind == "negative" and lim.force < 0 and lim.rotor in (1, 2, 3, 4) and len(lim.wrench) == 4
    assert lim.yaw_authority == pytest.approx(optimal.vehicle.drag_coefficient * lim.wrench[0])
    [line] = c.failures()
    assert "rigid-body plant" in line and f"rotor {lim.rotor} for a negative force" in line
    assert "yaw authority" in line and "the vehicle flips" in line
    assert "Eq. 3 and the thrust of Eq. 13 are singular" not in line     # the cause, not Eq. 3's
    symbol = {"z": "u/4", "phi": "τ_φ", "theta": "τ_θ", "psi": "τ_ψ"}[lim.channel]
    assert f"its {symbol} term" in line
    assert " acts." in line or " act." in line                          # the disturbances then
    assert "**The design fails the build on the rigid body.**" in "\n".join(plant_comparison_lines(c))


@pytest.mark.parametrize("method, model", [("optimal", "paper"), ("paper", "rigid-body")])
def test_designs_that_fly_the_rigid_body_do_not_fail(optimal, method, model):
    """The same scenario: the optimal gains with the paper's attitude law, and the paper's gains
    with the rigid-body law, fly the rigid body; no failure, no "fails" sentence."""
    design = optimal if method == "optimal" else paper_design()
    c = plant_comparison(_attitude(design, model), SHORT)
    assert c.completed and c.failures() == []
    assert "fails the build" not in "\n".join(plant_comparison_lines(c))


def test_a_build_without_paper_1_compares_the_plants_on_its_disturbed_scenario():
    """Default ``plant_compare_on``: paper-1 when the build runs it, else ``compare_on`` when it
    runs that (a CONFIG's default build, paper-1-disturbed), else none; "" turns it off."""
    def on(table):
        return build_options({"build": table}, True).plant_compare_on
    assert on({"scenarios": ["paper-1", "paper-1-disturbed"]}) == "paper-1"
    assert on({"scenarios": ["paper-1-disturbed"]}) == "paper-1-disturbed"
    assert build_options({}, True).plant_compare_on == "paper-1-disturbed"
    assert on({"scenarios": ["paper-2.1"]}) == ""
    assert on({"scenarios": ["paper-1-disturbed"], "plant_compare_on": ""}) == ""


def test_build_of_a_design_the_rigid_body_cannot_fly_fails_loudly(tmp_path):
    """`vdva build` of optimal + rigid-body attitude on (shortened) scenario 1: exit 1, the failure
    with its cause in the output and in the report's verdict, which is not "every proof and
    check holds"; the design check itself passes (the check is per axis and linear)."""
    cfg = tmp_path / "c.toml"
    cfg.write_text('[controller]\nattitude_model = "rigid-body"\n[tuning]\nmethod = "optimal"\n'
                   '[scenarios.short]\nbase = "paper-1-disturbed"\nduration = 11.0\n'
                   'metrics_window = [10.0, 11.0]\n'
                   '[build]\nscenarios = ["short"]\ncomparisons = []\nrobust_runs = 0\n'
                   'plant_compare_on = "short"\n')
    out = tmp_path / "o"
    result = CliRunner().invoke(main, ["build", str(cfg), "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert "on the rigid-body plant" in result.output and "negative force" in result.output
    text = (out / "reports" / "README.md").read_text()
    verdict = text[text.index("## Verdict"):text.index("## The design")]
    assert "NOT READY" in verdict and "design checks: pass" in verdict
    assert "the rigid-body plant: **diverges**" in verdict
    assert "scenario short on the rigid-body plant" in verdict and "negative force" in verdict
