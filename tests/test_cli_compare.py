"""``vdva compare`` (issue 14, the linear part): files, numbers that hold, bad input."""

from __future__ import annotations

import json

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
                                             (["--axes", "x,w"], "--axes")])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, field):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", *args, "--out", str(out)])
    assert res.exit_code == 2 and f"error: {field}:" in res.output and not out.exists()
