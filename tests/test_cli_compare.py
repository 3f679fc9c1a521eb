"""``vdva compare`` (issue 14, the linear part): files, numbers that hold, bad input."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from vdva_design.analysis.baseline_designs import BASELINES, FAIRNESS
from vdva_design.cli import main
from vdva_design.design import AXES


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


@pytest.mark.parametrize(("args", "field"), [(["-c", "pid,lqr"], "--controllers"),
                                             (["--axes", "x,w"], "--axes")])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, field):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", *args, "--out", str(out)])
    assert res.exit_code == 2 and f"error: {field}:" in res.output and not out.exists()
