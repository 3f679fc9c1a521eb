"""``vdva compare`` (issue 14, the linear part): files, numbers that hold, bad input."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from click.testing import CliRunner

from vdva_design.analysis.baseline_compare import error_responses, linear_comparison
from vdva_design.analysis.baseline_designs import BASELINES, FAIRNESS
from vdva_design.cli import main
from vdva_design.design import AXES, paper_design


def test_compare_writes_markdown_and_json(tmp_path):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "compare.json").read_text())
    assert doc["fairness"] == FAIRNESS and "Fairness rule" in (out / "compare.md").read_text()
    rows = doc["results"]
    assert {r["axis"] for r in rows} == set(AXES)          # the paper: one absorber per axis
    assert [r["controller"] for r in rows if r["axis"] == "x"] == ["vdva", "vdva-pd", *BASELINES]
    for a in AXES:
        by = {r["controller"]: r for r in rows if r["axis"] == a}
        assert by["vdva"]["stable"] and by["vdva"]["zero_at_omega"]   # the internal model at Ω
        assert by["vdva"]["attenuation_db"] is None                    # −∞: written as null
        assert not by["pid"]["zero_at_omega"] and by["pid"]["stable"]
        assert by["pid"]["crossover_rad_s"] == pytest.approx(by["vdva-pd"]["crossover_rad_s"],
                                                             rel=0.02)   # the fairness rule
    assert "| vdva | yes |" in res.output
    assert (out / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # one rule applied to vdva too, the headline, the equivalence and the flight stacks' banks
    x = {r["controller"]: r for r in rows if r["axis"] == "x"}
    assert x["vdva"]["within_rule"] is False and x["vdva"]["rule_broken"].startswith("M_s 7.14")
    assert x["pid"]["within_rule"] is True
    assert "## Where vdva wins, ties and loses" in res.output and "phase-compensated" in res.output
    totals = doc["headline"]["totals"]
    assert sum(totals.values()) == len(doc["headline"]["verdicts"]) and totals["loses"] > 0
    stacks = {(b["stack"], b["axis"]) for b in doc["flight_stack_banks"]}
    assert stacks == {(s, a) for s in ("px4", "ardupilot", "betaflight") for a in AXES}
    for stack in ("| px4 |", "| ardupilot |", "| betaflight |"):
        assert stack in res.output
    assert {a["axis"] for a in doc["adaptive_pr"]} == set(AXES)


def test_error_responses_are_the_tables_gains():
    """The figure's curves at Ω are the table's |E/F(jΩ)| (one computation, two views)."""
    design = paper_design()
    for a in ("x", "phi"):
        omega = design.axes[a].absorbers[0].omega
        curves = error_responses(design, a, np.array([omega, 2.0 * omega]))
        for r in linear_comparison(design, a):
            assert curves[r.name][0] == pytest.approx(r.gain, rel=1e-9, abs=1e-15), (a, r.name)
        assert curves["vdva"][1] > 0.0 and curves["pid"][0] > 0.0


@pytest.mark.parametrize(("args", "field"), [(["-c", "pid,lqr"], "--controllers"),
                                             (["--axes", "x,w"], "--axes"),
                                             (["-s", "paper-1-disturbed", "-s", "hover"], "--scenario")])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, field):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", *args, "--out", str(out)])
    assert res.exit_code == 2 and f"error: {field}:" in res.output and not out.exists()
    if field == "--scenario":                       # the allowed names are listed
        assert "'hover'" in res.output and "paper-1-disturbed" in res.output.split("allowed:")[1]


def test_compare_scenario_adds_the_simulated_comparison(tmp_path):
    """``--scenario`` on a CONFIG's short scenario: both plants in compare.md and compare.json."""
    config = tmp_path / "short.toml"
    config.write_text('[scenarios.short]\nbase = "paper-1-disturbed"\nduration = 17.0\n'
                      "metrics_window = [15.0, 16.0]\n")
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", str(config), "-c", "pid,pid-notch", "--axes", "x",
                                    "--no-plots", "-s", "short", "--out", str(out)])
    assert res.exit_code == 0, res.output
    text = (out / "compare.md").read_text()
    assert "## Simulated: `short`" in text and "Plant `ideal`" in text and "Plant `rigid-body`" in text
    assert "## Simulated: `short` with the yaw torque disturbance scaled to 0.0513 N·m" in text
    sims = json.loads((out / "compare.json").read_text())["simulated"]
    assert [d["scenario"] for d in sims] == ["short", "short"]
    assert "yaw torque disturbance scaled to 0.0513 N·m" in sims[1]["description"]
    runs = {(r["controller"], r["plant"]): r for r in sims[0]["runs"]}
    assert set(runs) == {(c, p) for c in ("vdva", "vdva-pd", "pid", "pid-notch")
                         for p in ("ideal", "rigid-body")}
    assert runs[("pid", "ideal")]["completed"] and runs[("pid", "ideal")]["against_vdva_db"]["phi"] > 20
    assert not runs[("vdva", "rigid-body")]["completed"]           # beyond the yaw authority
    assert sims[0]["linear_stable"]["pid-notch/phi"] is True      # retuned to be stable


@pytest.mark.slow        # about 10 s: four flights of the 60 s ramp
def test_compare_on_a_moving_scenario_adds_fixed_adaptive_and_notch(tmp_path):
    """``--scenario`` on a moving scenario also flies the design's absorbers fixed, rotor-driven
    and estimated and the dynamic notch (issue 13): a section and the JSON key ``adaptive``."""
    config = tmp_path / "ramp.toml"
    config.write_text('[scenarios.ramp]\nbase = "paper-1-moving"\nduration = 27.0\n'
                      "metrics_window = [25.5, 27.0]\n")
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", str(config), "-c", "pid", "--axes", "z",
                                    "--no-plots", "-s", "ramp", "--out", str(out)])
    # the paper's fixed absorbers, the yaw torque scaled within the rotors' authority, still lose
    # the rigid body once the frequencies ramp (from 25 s): the verdict says so, everything is written
    assert res.exit_code == 1, res.output
    assert re.search(r"FAIL comparison `ramp` on the rigid-body plant: vdva stops at 2[5-7]\.", res.output)
    assert "EXPECTED comparison `ramp` on the rigid-body plant" in res.output   # the 1 N·m yaw torque
    text = (out / "compare.md").read_text()
    assert "## Fixed, adaptive and a sensor-side notch on `ramp`\n" in text
    assert "| estimated absorbers (SOGI-FLL) |" in text and "| PD + dynamic notch |" in text
    adaptive = json.loads((out / "compare.json").read_text())["adaptive"]
    assert [d["scenario"] for d in adaptive] == ["ramp"]
    flown = set(adaptive[0]["attenuation"]) | set(adaptive[0]["errors"])   # a diverged run: why
    assert flown == {"estimate", "fixed", "pd-notch", "rotor"}
    assert {"fixed", "rotor", "estimate"} <= set(adaptive[0]["attenuation"])
