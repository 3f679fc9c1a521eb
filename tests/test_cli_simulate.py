"""``vdva simulate``: files written, their content, exit codes, nothing written on bad input."""

import csv
import json

import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.pipeline import scenario_run
from vdva_design.pipeline.scenario_run import metrics_json, needs_baseline, run_scenario
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.plots import FIGURES
from vdva_design.sim.simulate import TRAJECTORY_COLUMNS
from vdva_design.tuning.resolve import resolve_scenario


def _run(*args):
    return CliRunner().invoke(main, ["simulate", *args])


def test_list_shows_every_preset():
    res = _run("--list")
    assert res.exit_code == 0, res.output
    for name in ("paper-1", "paper-1-disturbed", "paper-2.1", "paper-2.2", "paper-2.3", "paper-2.4"):
        assert name in res.output
    assert "absorbers off" in res.output and "noise seed 23" in res.output


def test_writes_trajectory_metrics_and_figures(tmp_path):
    out = tmp_path / "run"
    res = _run("--scenario", "paper-1-disturbed", "--duration", "12", "--out", str(out))
    assert res.exit_code == 0, res.output
    # window [7, 12] s: only φ's disturbance (from 5 s) acts over all of it
    assert "phi    attenuation" in res.output and "z      attenuation" not in res.output
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == TRAJECTORY_COLUMNS
    assert rows[0][:7] == ["t", "x", "y", "z", "phi", "theta", "psi"]
    assert rows[0][13:17] == ["u", "tau_phi", "tau_theta", "tau_psi"]
    assert len(rows) == 1 + 12001
    assert float(rows[-1][0]) == pytest.approx(12.0)
    assert float(rows[1][6]) == 0.5 and float(rows[1][12]) == 0.5   # ψ(0) = ψ*(0) = 0.5
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["scenario"] == "paper-1-disturbed"
    assert metrics["window_s"] == [7.0, 12.0]
    assert metrics["axes"]["phi"]["disturbance_rad_s"] == [100.0]
    assert metrics["axes"]["phi"]["attenuation_db"] > 0.0        # τ_φd on since 5 s
    assert metrics["axes"]["z"]["disturbance_rad_s"] == [20.0]
    assert metrics["axes"]["z"]["attenuation_db"] is None        # f_z from 20 s: not in the window
    assert list(metrics["axes"]["z"]["attenuation_db_at_rad_s"]) == ["100"]
    assert metrics["run"]["backend"] in ("c", "vm")
    assert metrics["error"] is None and metrics["time_s"] is None
    assert metrics["baseline_error"] is None and metrics["absorbers_removed"] is False
    assert metrics["controller_status"] == []       # no limit acts in its first 12 s
    assert metrics["limits"]["reached"] == [] and metrics["limits"]["not_applied"] == []
    assert "compiled_cache_hit" not in metrics["run"]        # nothing cache-dependent
    _assert_documented(metrics)
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_noisy_run_and_its_figures_are_reproducible(tmp_path):
    import io

    from vdva_design.scenarios.parse import get_scenario
    from vdva_design.sim.plots import plot_attitude, plot_path_3d
    from vdva_design.sim.simulate import scenario_design, simulate

    s = get_scenario("paper-2.4", duration=1.0)
    pngs = []
    for _ in range(2):
        res = simulate(scenario_design(s), s)
        for fig in (plot_attitude(res), plot_path_3d(res)):
            buf = io.BytesIO()
            fig.savefig(buf, format="png", metadata={"Software": None})
            pngs.append(buf.getvalue())
    assert pngs[:2] == pngs[2:]


def test_sampled_mode_and_config_scenario(tmp_path):
    cfg = tmp_path / "mine.toml"
    cfg.write_text("""
name = "mine"
[controller]
rate = 500.0
[scenarios.hop]
description = "climb 2 m"
duration = 3.0
references.z = [{kind = "bezier", initial = 0.0, final = 2.0, t1 = 0.5, t2 = 2.5}]
disturbances = [{axis = "z", amplitude = 0.2, omega = 20.0, start = 0.0}]
""")
    listing = _run(str(cfg), "--list")
    assert "hop" in listing.output and "(CONFIG)" in listing.output
    out = tmp_path / "hop"
    res = _run(str(cfg), "--scenario", "hop", "--mode", "sampled", "--no-plots", "--out", str(out))
    # the paper's ψ gains fail their check at 500 Hz: the run completes and is written, exit 1
    assert res.exit_code == 1, res.output
    assert "error: design fails its checks:" in res.stderr and "psi: sampled loop unstable" in res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["design_passed"] is False
    assert metrics["mode"] == "sampled" and metrics["run"]["design"] == "mine"
    assert metrics["controller_status"] == []
    assert metrics["axes"]["z"]["attenuation_db"] > 0.0
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) == 1 + 1501                        # one row per 2 ms controller period
    assert not list(out.glob("*.png"))


def test_divergence_exits_1_with_the_time(tmp_path):
    cfg = tmp_path / "flip.toml"
    cfg.write_text("""
[scenarios.flip]
base = "paper-1"
duration = 4.0
disturbances = [{axis = "phi", amplitude = 5000.0, omega = 0.001, start = 2.0, phase = 1.5707963}]
""")
    out = tmp_path / "flip"
    res = _run(str(cfg), "--scenario", "flip", "--no-plots", "--out", str(out))
    assert res.exit_code == 1
    assert "simulation stopped at t = 2.0" in res.output and "tilt" in res.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "diverged" and 2.0 < metrics["time_s"] < 2.1
    assert metrics["error"].startswith("simulation stopped at t = 2.0")
    assert "window_s" not in metrics and "axes" not in metrics     # the metrics of a full run only
    assert metrics["design_passed"] is True and metrics["run"]["samples"] > 2000
    _assert_documented(metrics)


def _assert_documented(metrics: dict) -> None:
    """Every key of a metrics.json (and of its ``run``, ``axes.<a>``) is in the schema table."""
    doc = scenario_run.__doc__
    for key in metrics:
        assert f"``{key}``" in doc or f"``{key}." in doc, key
    for key in metrics["run"]:
        assert f"``run.{key}``" in doc, key
    for key in metrics.get("axes", {}).get("x", {}):
        assert f"``axes.<a>.{key}``" in doc, key


@pytest.mark.parametrize(("args", "toml", "message"), [
    (["--scenario", "paper-3"], None, "unknown scenario 'paper-3'"),
    (["--scenario", "paper-1", "--duration", "-1"], None, "--duration"),
    (["--scenario", "paper-1", "--duration", "1", "--step", "2"], None, "larger than the duration"),
    (["--scenario", "paper-1", "--duration", "nan"], None, "--duration"),
    (["--scenario", "bad"], '[scenarios.bad]\ndisturbances = [{axis = "x", amplitude = 1.0, '
     'omega = inf}]\n', "scenarios.bad.disturbances[0].omega: must be finite"),
    (["--scenario", "bad"], '[scenarios.bad]\nduration = -3.0\n', "scenarios.bad.duration"),
    (["--scenario", "bad"], '[scenarios.bad]\nstep = 100.0\n', "scenarios.bad.step"),
    (["--scenario", "bad"], '[scenarios.bad]\nreferences.x = [{kind = "cosine", amplitude = 1.0, '
     'omega = nan}]\n', "scenarios.bad.references.x[0].omega"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args, toml, message):
    out = tmp_path / "out"
    cfg = []
    if toml is not None:
        path = tmp_path / "bad.toml"
        path.write_text(toml)
        cfg = [str(path)]
    res = _run(*cfg, *args, "--out", str(out))
    assert res.exit_code == 2, res.output
    assert message in res.output
    assert res.output.startswith("error: ")
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == (["bad.toml"] if toml else [])


def test_every_panel_has_units_and_a_legend():
    from vdva_design.scenarios.parse import get_scenario
    from vdva_design.sim.simulate import scenario_design, simulate

    s = get_scenario("paper-2.3", duration=0.5)
    res = simulate(scenario_design(s), s)
    for name, func in FIGURES.items():
        fig = func(res)
        for ax in fig.axes:
            labels = [ax.get_xlabel(), ax.get_ylabel()]
            if hasattr(ax, "get_zlabel"):
                labels.append(ax.get_zlabel())
            assert all("(" in lab and lab.endswith(")") for lab in labels), (name, labels)
            assert ax.get_legend() is not None, name


def test_run_scenario_runs_the_baseline_only_where_the_rule_says():
    off = get_scenario("paper-2.2", duration=2.0)               # 2.3 with every absorber removed
    on = get_scenario("paper-2.3", duration=2.0)
    design = resolve_scenario(on).design
    assert needs_baseline(design, on) and not needs_baseline(design, off)
    assert not needs_baseline(design.without_absorbers(), on)
    run = run_scenario(resolve_scenario(off), off, failures=[])
    data = metrics_json(run)
    assert run.baseline is None and data["baseline"] is None and data["absorbers_removed"] is True
    assert "attenuation_db" not in data["axes"]["x"]
    run = run_scenario(resolve_scenario(on), on, baseline=False)
    assert run.baseline is None and run.metrics is not None and not run.metrics.has_baseline
    # checked here when the caller gives no verdict: paper-2's loops are only 4.2x apart
    assert not run.design_passed and any("time-scale separation" in f for f in run.design_failures)
    assert metrics_json(run)["design_failures"] == run.design_failures
