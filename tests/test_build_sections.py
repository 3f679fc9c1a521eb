"""`vdva build` and `vdva report` on small configs: each section a config turns on or off.

Each test builds its own config (one scenario, only the section under test), so they are
apart from :mod:`test_build`'s default build and run beside it under a parallel runner.
"""

import json
import re

import numpy as np
import pytest
from click.testing import CliRunner
from pyulog import ULog

from vdva_design.cli import main
from vdva_design.sim.ulog_run import FLIP

#: A four-second disturbed scenario: what each section needs, at a tenth of paper-1-disturbed's
#: cost (its 40 s, and the baselines flown on it, are the default build's, in test_build).
SHORT = ('[scenarios.short]\nbase = "paper-1"\nduration = 4.0\nmetrics_window = [2.0, 4.0]\n'
         'disturbances = [{ axis = "z", amplitude = 1.0, omega = 20.0, start = 0.5 },\n'
         '                { axis = "phi", amplitude = 0.3, omega = 100.0, start = 0.5 }]\n')


def _run(tmp_path, command: str, config: str, out: str):
    """``vdva COMMAND CONFIG --out tmp_path/out`` of the CONFIG text ``config``; (result, out)."""
    cfg = tmp_path / f"{out}.toml"
    cfg.write_text(config)
    result = CliRunner().invoke(main, [command, str(cfg), "--out", str(tmp_path / out)])
    assert result.exit_code == 0, result.output
    return result, tmp_path / out


def test_report_command_writes_report_with_its_derivations(tmp_path):
    # the comparisons are a [build] option: only the sampled one, on this scenario
    _, out = _run(tmp_path, "report", SHORT + '[build]\nscenarios = ["short"]\n'
                  'comparisons = ["sampled"]\ncompare_on = "short"\nrobust_runs = 0\n', "rep")
    text = (out / "README.md").read_text()
    assert text.startswith("# Stability report")
    assert "(../derivations/README.md)" in text and not (out / "derivations").exists()
    for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
        assert (out / link).is_file(), link
    assert not (out / "codegen").exists()
    assert "| controller | sampled at 1000 Hz |" in text
    assert "feed-forward (Eq. 13) |" not in text


def test_build_report_carries_the_monte_carlo_study(tmp_path):
    """The build's study: its table names the plant and every distribution, its figure and
    robust/ files exist; ``robust_runs = 0`` leaves it out."""
    _, out = _run(tmp_path, "build", SHORT + '[build]\nscenarios = ["short"]\ncomparisons = []\n'
                  'robust_runs = 3\n[robust]\nseed = 5\n', "o")
    text = (out / "reports" / "README.md").read_text()
    section = text[text.index("## Monte Carlo robustness"):]
    assert "3 runs, seed 5" in section and "plant ideal" in section
    assert "disturbance_omega_error uniform" in section
    assert (out / "reports" / "figures" / "robust.png").is_file()
    data = json.loads((out / "robust" / "robust.json").read_text())
    assert len(data["runs"]) == 3
    _, none = _run(tmp_path, "build", SHORT + '[build]\nscenarios = ["short"]\ncomparisons = []\n'
                   'robust_runs = 0\n', "p")
    assert "Monte Carlo" not in (none / "reports" / "README.md").read_text()
    assert not (none / "robust").exists()


def test_build_report_compares_the_papers_model_with_a_rigid_body(tmp_path):
    """The yaw manoeuvre (paper-1) flown on Eq. 3 and on the rigid body: the report measures
    the departure per axis and names its causes; without paper-1 there is no section."""
    _, out = _run(tmp_path, "build", '[build]\nscenarios = ["paper-1"]\ncomparisons = []\n'
                  'robust_runs = 0\n', "o")
    text = (out / "reports" / "README.md").read_text()
    section = text[text.index("## The paper's model against a rigid body"):]
    row = section.split("\n")[6]
    diffs = [float(v) for v in row.strip("|").split("|")]
    assert len(diffs) == 6 and all(0.0 < d < 0.05 for d in diffs)       # small, not zero
    assert "Euler rates as body rates" in section and "rotor gives no less than 0" in section
    _, none = _run(tmp_path, "build", SHORT + '[build]\nscenarios = ["short"]\ncomparisons = []\n'
                   'robust_runs = 0\nplant_compare_on = ""\n', "p")
    assert "against a rigid body" not in (none / "reports" / "README.md").read_text()


@pytest.mark.slow
def test_build_writes_each_run_as_a_ulog_at_the_rate_asked(tmp_path):
    """``[build] ulog_rate = 250``: every scenario's run also as ``run.ulg`` (PX4's topics, as
    ``vdva simulate --ulog``), logged every 4th row of the 1 kHz run, reading back with pyulog
    to 1e-6 of ``trajectory.csv`` at those rows; without the key no ULog is written."""
    base = ('[scenarios.short]\nbase = "paper-1-disturbed"\nduration = 2.0\nmetrics_window = [1.0, 2.0]\n'
            '[build]\nscenarios = ["short"]\ncomparisons = []\nrobust_runs = 0\nplant_compare_on = ""\n')
    _, out = _run(tmp_path, "build", base + "ulog_rate = 250.0\n", "u")
    run = out / "simulations" / "short"
    csv = np.genfromtxt(run / "trajectory.csv", delimiter=",", names=True)[::4]
    pos = ULog(str(run / "run.ulg")).get_dataset("vehicle_local_position").data
    assert np.allclose(pos["timestamp"] * 1e-6, csv["t"], rtol=0, atol=1e-6)
    for k, axis in enumerate(("x", "y", "z")):
        assert np.allclose(pos[axis] * FLIP[k], csv[axis], rtol=1e-6, atol=1e-6), axis
    _, plain = _run(tmp_path, "build", base, "p")
    assert not (plain / "simulations" / "short" / "run.ulg").exists()
