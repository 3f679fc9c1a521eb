"""``vdva design``: output formats, exit codes, bad input."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.config import load_design, resolve_design
from vdva_design.design import AXES, paper_design


def _run(*args):
    return CliRunner().invoke(main, ["design", *args], catch_exceptions=False)


@pytest.fixture(scope="module")
def optimal_json():
    result = _run("--method", "optimal", "--format", "json")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _eq17_roots(M, a):
    (ab,) = a["absorbers"]
    ka, ma = ab["stiffness"], ab["mass"]
    b0, b1 = a["beta0"], a["beta1"]
    return np.roots([1.0, b1 / M, (b0 + ka) / M + ka / ma, b1 * ka / (M * ma), b0 * ka / (M * ma)])


def test_paper_json_gains_and_poles():
    result = _run("--method", "paper", "--format", "json")
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    paper = paper_design()
    assert out["tuning"]["method"] == "paper" and out["passed"] is True
    for axis in AXES:
        a = out["axes"][axis]
        loop = paper.axes[axis]
        assert (a["beta0"], a["beta1"]) == (loop.beta0, loop.beta1)
        assert a["absorbers"] == [{"omega": ab.omega, "mass": ab.mass, "stiffness": ab.stiffness}
                                  for ab in loop.absorbers]
        poles = np.array([complex(re, im) for re, im in a["poles"]])
        M = paper.vehicle.axis_inertia(axis)
        np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(_eq17_roots(M, a)),
                                   rtol=1e-9)


def test_optimal_json_reaches_ceiling(optimal_json):
    out = optimal_json
    assert out["passed"] is True and out["failures"] == []
    paper = json.loads(_run("--format", "json").stdout)         # default method: paper
    for axis in AXES:
        a = out["axes"][axis]
        assert a["decay_rate"] >= 0.99 * a["ceiling"]
        assert a["tuning"]["certified"] is True and a["tuning"]["binding"] == []
    assert min(out["axes"]["x"]["decay_rate"], out["axes"]["y"]["decay_rate"]) >= 1.7
    assert out["axes"]["psi"]["decay_rate"] >= 10 * paper["axes"]["psi"]["decay_rate"]
    assert out["axes"]["x"]["effort"] < paper["axes"]["x"]["effort"]


def test_toml_output_is_a_config(tmp_path):
    folder = tmp_path / "tuned"
    result = _run("--method", "optimal", "--out", str(folder))
    assert result.exit_code == 0 and result.stdout == ""
    assert sorted(p.name for p in folder.iterdir()) == ["design.json", "design.toml"]   # the build's
    out = folder / "design.toml"
    text = out.read_text()
    assert text.startswith("# vdva design: method optimal; every check holds")
    assert "# bounds x: beta1_max = 615.752" in text          # the default: M·2π·rate/10
    design = load_design(out)
    again, _raw = resolve_design(str(out))
    assert design == again and design.tuning == "optimal"
    assert design.axes["x"].beta1 == pytest.approx(4 * 0.98 * 5.0)
    # reading it back and re-tuning gives the same design
    rerun = json.loads(_run(str(out), "--format", "json").stdout)
    assert rerun["axes"]["x"]["beta0"] == pytest.approx(design.axes["x"].beta0, rel=1e-12)


def test_toml_output_keeps_other_tables(tmp_path):
    cfg = tmp_path / "in.toml"
    cfg.write_text("[tuning]\nmethod = \"optimal\"\n[tuning.bounds.psi]\nbeta0_min = 1600.0\n"
                   "[build]\nanything = 1\n")
    out = tmp_path / "out"
    assert _run(str(cfg), "-o", str(out)).exit_code == 0
    data = tomllib.loads((out / "design.toml").read_text())
    assert data["build"] == {"anything": 1}
    assert data["tuning"]["bounds"]["psi"] == {"beta0_min": 1600.0}
    assert data["axes"]["psi"]["beta0"] == pytest.approx(1600.0)


def test_out_file_is_deprecated_but_still_written(tmp_path):
    """``--out FILE.json`` (the option's former meaning): that one file in ``--format``, a note."""
    out = tmp_path / "d.json"
    result = _run("--format", "json", "--out", str(out))
    assert result.exit_code == 0 and result.stdout == ""
    assert "deprecated" in result.stderr and "--out DIR" in result.stderr
    assert json.loads(out.read_text())["passed"] is True
    assert list(tmp_path.iterdir()) == [out]


def test_user_bounds_looser_than_the_sampling_allows(tmp_path):
    # β1 ≤ 100 overrides the default ceiling J·2π·rate/10 = 15.6; unconstrained, the optimum
    # would put a pole near −β1/J ≈ −4000 1/s, beyond what a 1 kHz controller can sample.
    # The search holds the sampled loop to a quarter of its continuous decay rate instead.
    cfg = tmp_path / "in.toml"
    cfg.write_text("[tuning]\nmethod = \"optimal\"\n[tuning.bounds.psi]\nbeta0_min = 1600.0\n"
                   "beta1_max = 100.0\n")
    result = _run(str(cfg), "--format", "json")
    out = json.loads(result.stdout)
    assert result.exit_code == 0 and out["passed"] is True
    psi = out["axes"]["psi"]
    kept = -math.log(psi["sampled"]["spectral_radius"]) * 1000.0       # 1/s, at the 1 kHz rate
    assert kept == pytest.approx(0.25 * psi["decay_rate"], rel=1e-3)     # the bound binds
    assert "sampled_stability" in psi["tuning"]["binding"]
    assert psi["decay_rate"] == pytest.approx(3.491, abs=2e-3)


def test_place_from_config(tmp_path):
    # reachable on x: (s² + 2s + 9)(s² + 11/8 s + 36) with Ω = 5; unreachable on y
    poles_x = np.concatenate([np.roots([1, 2, 9]), np.roots([1, 11 / 8, 36])])
    rows = ", ".join(f"[{float(p.real)!r}, {float(p.imag)!r}]" for p in poles_x)
    cfg = tmp_path / "place.toml"
    cfg.write_text("[tuning]\nmethod = \"place\"\n"
                   f"[tuning.place.x]\npoles = [{rows}]\n"
                   "[tuning.place.y]\npoles = [-1.0, -2.0, -3.0, -4.0]\n")
    result = _run(str(cfg), "--format", "json")
    out = json.loads(result.stdout)
    x, y = out["axes"]["x"], out["axes"]["y"]
    got = np.sort_complex(np.array([complex(*p) for p in x["poles"]]))
    np.testing.assert_allclose(got, np.sort_complex(poles_x), atol=1e-9)
    assert x["tuning"]["reachable"] is True and x["tuning"]["residual"] < 1e-12
    assert y["tuning"]["reachable"] is False and y["tuning"]["residual"] > 1e-3
    assert "note: y:" in result.stderr and "not reachable" in result.stderr
    assert result.exit_code in (0, 1)
    assert result.exit_code == (0 if out["passed"] else 1)


def test_failing_design_is_printed_and_exits_1(tmp_path):
    cfg = tmp_path / "slow.toml"
    cfg.write_text("[controller]\nrate = 40.0\nfilter_omega = 100.0\n")
    out = tmp_path / "slow-out"
    result = _run(str(cfg), "--out", str(out))
    assert result.exit_code == 1
    assert json.loads((out / "design.json").read_text())["passed"] is False
    text = (out / "design.toml").read_text()
    assert "NOT READY" in text and "# FAIL design check: theta: sampled loop unstable" in text
    js = json.loads(_run(str(cfg), "--format", "json").stdout)
    assert js["passed"] is False and js["axes"]["theta"]["sampled"]["stable"] is False


@pytest.mark.parametrize(("args", "toml", "field"), [
    (["--method", "fastest"], None, "method"),
    (["--format", "xml"], None, "--format"),
    ([], "[tuning]\nmethod = \"optimal\"\n[tuning.bounds]\nbeta1_max = 0.0\n",
     "tuning.bounds.beta1_max"),
    ([], "[tuning]\nmethod = \"optimal\"\n[tuning.bounds.psi]\nbeta0_min = -3\n",
     "tuning.bounds.psi.beta0_min"),
    ([], "[tuning]\nmethod = \"place\"\n[tuning.place.x]\npoles = [-1.0, -2.0, 3.0, -4.0]\n",
     "tuning.place.x.poles[2]"),
    ([], "[axes.phi]\nbeta0 = 900.0\nbeta1 = 6.0\n"
         "[[axes.phi.absorbers]]\nomega = 4000.0\nmass = 0.006\n",
     "axes.phi.absorbers[0].omega"),
    ([], "[tuning]\nmetod = \"optimal\"\n", "tuning.metod"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, toml, field):
    out = tmp_path / "out"
    cli_args = [*args, "--out", str(out)]
    if toml is not None:
        cfg = tmp_path / "bad.toml"
        cfg.write_text(toml)
        cli_args.insert(0, str(cfg))
    result = _run(*cli_args)
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}: ")
    assert not out.exists() and list(tmp_path.iterdir()) == ([cfg] if toml else [])
