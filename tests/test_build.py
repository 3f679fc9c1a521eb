"""`vdva build` and `vdva report`: the main job end to end, reproducibility, interruption."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner
from codegen_support import require_tool

from vdva_design.analysis.checks import check_design
from vdva_design.cli import main
from vdva_design.design import AXES, paper_design
from vdva_design.report.text_format import number as _g

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ("derivations", "codegen", "reports")
TEXT_SUFFIXES = {".md", ".c", ".h", ".txt", ".toml", ".json", ".csv", ""}
#: The report's code metrics measured with the C tools (vdva_design.codegen.code_metrics): rows of its
#: "Generated code" table present only where the tools are, with values that depend on
#: their versions (GCC, newlib, glibc); and the note a build without them writes instead.
METRIC_FOLDER, METRIC_PAGE = "reports", "README.md"
METRIC_REPORT = f"{METRIC_FOLDER}/{METRIC_PAGE}"
METRIC_ROWS = ("| Cortex-M4F", "| stack frame of ", "| host instructions per step",
               "| emulated Cortex-M4F instructions", "| µs per step at ")
METRIC_NOTE = "- not measured: "
METRIC_TOOLS = ("gcc", "valgrind", "callgrind_annotate", "arm-none-eabi-gcc", "arm-none-eabi-size")
#: Relative tolerance of a code metric against the committed report: the figures of
#: Debian 12's toolchain are equal; newer compilers and C libraries shift them slightly.
METRIC_RTOL = 0.15


def _text_files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.suffix in TEXT_SUFFIXES}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The default build, its independent stages in two worker processes (VDVA_JOBS=2, as on
    any machine with two cores): the committed artifacts, built in one process, must equal it."""
    out = tmp_path_factory.mktemp("build") / "vdva-out"
    saved = os.environ.get("VDVA_JOBS")
    os.environ["VDVA_JOBS"] = "2"
    try:
        result = CliRunner().invoke(main, ["build", "--out", str(out)])
    finally:
        if saved is None:
            del os.environ["VDVA_JOBS"]
        else:
            os.environ["VDVA_JOBS"] = saved
    return result, out


def test_build_exit_0_and_summary(built):
    result, out = built
    assert result.exit_code == 0, result.output
    assert "every proof and check holds" in result.output
    for stage in ("[1/5]", "[2/5]", "[3/5]", "[4/5]", "[5/5]"):
        assert stage in result.output
    for folder in ("derivations", "codegen", "reports", "design", "simulations"):
        assert (out / folder).is_dir(), folder
    assert (out / "simulations" / "paper-1-disturbed" / "trajectory.csv").is_file()


def test_build_verdict_names_what_its_sections_show(built):
    """The top line, the console and the exit code carry every failure the sections show:
    paper-2's separation and the rigid body's divergence under a yaw torque beyond the rotors'
    authority, each as a declared expected failure with its reason (so the exit code is 0)."""
    result, out = built
    assert "expected failure" in result.output
    assert re.search(r"EXPECTED design `paper-2` .*time-scale separation .* — expected: the paper's "
                     r"Section 4\.2 gains", result.output)
    assert re.search(r"EXPECTED comparison `paper-1-disturbed` on the rigid-body plant: vdva stops .* "
                     r"expected: the yaw torque disturbance, 1 N·m from 16 s, is 6\.5 times the rotors' "
                     r"yaw authority", result.output)
    head = (out / "reports" / "README.md").read_text().split("| axis |")[0]   # the first screen
    assert "expected failure" in head and "time-scale separation" in head and "rigid-body" in head
    design = json.loads((out / "design" / "design.json").read_text())
    assert design["verdict"]["ok"] and design["verdict"]["failures"] == []


def test_report_figures_all_exist(built):
    _, out = built
    report = (out / "reports" / "README.md").read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    assert len(links) >= 3 + 5 * 4
    for link in links:
        assert (out / "reports" / link).is_file(), link
    for link in re.findall(r"\]\((\.\./[^)#]+)\)", report):
        assert (out / "reports" / link).resolve().exists(), link


def test_verdict_table_matches_design_check(built):
    _, out = built
    report = (out / "reports" / "README.md").read_text()
    chk = check_design(paper_design())
    table = [line for line in report.splitlines() if line.startswith("| ") and "stable (ρ" in line]
    rows = {name.strip(): line for line in table
            for name in line.split("|")[1].split(",")}          # identical x and y rows print once: "x, y"
    assert "| x, y |" in report
    names = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}
    for a in AXES:
        c = chk.axes[a]
        cells = [x.strip() for x in rows[names[a]].split("|")[1:-1]]
        assert cells[1] == ("yes" if c.hurwitz_numeric and c.hurwitz_symbolic else "**NO**")
        assert cells[2] == _g(c.decay_rate)
        assert cells[5] == f"{_g(c.margins.phase_margin)}°"
        assert cells[10].startswith("stable" if c.sampled_stable else "**UNSTABLE**")


def _without_metrics(text: bytes) -> bytes:
    """The report without its tool-measured rows and note (blank-line runs and the end closed up)."""
    lines = [line for line in text.decode().split("\n")
             if not line.startswith((*METRIC_ROWS, METRIC_NOTE))]
    return (re.sub(r"\n{3,}", "\n\n", "\n".join(lines)).rstrip("\n") + "\n").encode()


def _metric_rows(text: str) -> dict[str, list[float]]:
    """label → the numbers of each tool-measured row of the report's code table."""
    rows = {}
    for line in text.splitlines():
        if line.startswith(METRIC_ROWS):
            label, value = (c.strip() for c in line.strip("|").split("|"))
            rows[label] = [float(x.replace(",", "")) for x in re.findall(r"\d[\d,]*(?:\.\d+)?", value)]
    return rows


def test_committed_reference_artifacts_are_current(built):
    """derivations/, codegen/ and reports/ are what `vdva build --reference --out .` writes now,
    but for the tool-measured code metrics of the report (see the next test), so that this
    holds on a machine without the optional C tools too."""
    _, out = built
    for folder in REFERENCE:
        fresh, committed = _text_files(out / folder), _text_files(ROOT / folder)
        assert sorted(fresh) == sorted(committed), folder
        if folder == METRIC_FOLDER:
            for files in (fresh, committed):
                files[METRIC_PAGE] = _without_metrics(files[METRIC_PAGE])
        stale = [name for name in fresh if fresh[name] != committed[name]]
        assert not stale, f"{folder}: stale {stale}; regenerate with `vdva build --reference --out .`"
        pngs = sorted(p.relative_to(out / folder) for p in (out / folder).rglob("*.png"))
        assert pngs == sorted(p.relative_to(ROOT / folder) for p in (ROOT / folder).rglob("*.png"))


def test_mask_hides_only_the_metrics():
    """The drift test's mask removes the tool-measured rows and note, nothing else."""
    committed = (ROOT / METRIC_REPORT).read_bytes()
    masked = _without_metrics(committed)
    rows = _metric_rows(committed.decode())
    assert len(rows) == 10 and all(rows.values())  # the code table's 9 (M4F, stack, host, by build
    #                                                too, emulated, µs) and the law's C cost
    assert _metric_rows(masked.decode()) == {}
    measured = [line for line in committed.decode().split("\n") if line.startswith(METRIC_ROWS)]
    assert masked.count(b"\n") == committed.count(b"\n") - len(measured)
    edited = committed.replace(b"CasADi operations per step |", b"CasADi operations per step | 1")
    assert _without_metrics(edited) != masked


@pytest.mark.tools
def test_committed_code_metrics_are_current(built):
    """With the C tools, the report measures the code metrics the committed report shows,
    each figure within METRIC_RTOL of it (the same rows, the same values on Debian 12)."""
    for tool in METRIC_TOOLS:
        require_tool(tool)
    _, out = built
    fresh_text = (out / METRIC_REPORT).read_text()
    assert METRIC_NOTE not in fresh_text
    fresh, committed = _metric_rows(fresh_text), _metric_rows((ROOT / METRIC_REPORT).read_text())
    assert sorted(fresh) == sorted(committed) and len(fresh) == 10
    for label, values in fresh.items():
        assert len(values) == len(committed[label]), label
        for got, want in zip(values, committed[label], strict=True):
            assert abs(got - want) <= METRIC_RTOL * max(abs(want), 1.0), (label, got, want)


@pytest.mark.slow
def test_build_twice_is_byte_identical(built, tmp_path):
    _, out = built
    again = tmp_path / "again"
    result = CliRunner().invoke(main, ["build", "--out", str(again)])
    assert result.exit_code == 0, result.output
    assert _text_files(out) == _text_files(again)


def test_bad_config_exit_2_nothing_written(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[axes.z]\nbeta0 = -100.0\nbeta1 = 10.0\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["build", str(cfg), "--out", str(out)])
    assert result.exit_code == 2
    assert "axes.z.beta0" in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_unknown_build_scenario_exit_2(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[build]\nscenarios = ["no-such-scenario"]\n')
    result = CliRunner().invoke(main, ["build", str(cfg), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "no-such-scenario" in result.output
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_sigint_leaves_nothing_half_written_then_build_completes(tmp_path):
    out = tmp_path / "vdva-out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "vdva_design", "build", "--out", str(out)],
                            cwd=tmp_path, stderr=subprocess.PIPE, text=True, env=env)
    # interrupt in the middle of the simulations
    for line in proc.stderr:
        if line.startswith("[4/5]"):
            break
    time.sleep(0.2)
    assert proc.poll() is None, "the build ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode != 0
    assert not out.exists() or not any(out.rglob("*"))
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    result = CliRunner().invoke(main, ["build", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "reports" / "README.md").is_file()


def test_simulate_writes_what_the_build_writes(built, tmp_path):
    """One scenario run, one writer: `vdva simulate` and `vdva build` write the same
    metrics.json (one schema) and trajectory.csv, byte for byte."""
    _, out = built
    sim = tmp_path / "sim"
    res = CliRunner().invoke(main, ["simulate", "--scenario", "paper-1-disturbed", "--no-plots",
                                    "--out", str(sim)])
    assert res.exit_code == 0, res.output
    for name in ("metrics.json", "trajectory.csv"):
        assert (sim / name).read_bytes() == (out / "simulations" / "paper-1-disturbed" / name).read_bytes()


@pytest.mark.parametrize(("build", "message"), [
    ('comparisons = ["sampled", "hover"]', "build.comparisons: unknown comparison 'hover'"),
    ('comparisons = "sampled"', "build.comparisons: must be a list"),
    ('comparisons = ["sampled", "sampled"]', "build.comparisons: names a comparison twice"),
    ('scenarios = ["paper-1"]\ncompare_on = "paper-1-disturbed"', "build.compare_on: 'paper-1-disturbed'"),
    ('scenarios = ["paper-1"]\ncompare_on = "paper-1"', "build.compare_on: scenario 'paper-1' has no"),
    ('compare_on = 3', "build.compare_on: must be a scenario name"),
    ('robust_runs = -1', "build.robust_runs: must be an integer in [0, 10000]"),
    ('robust_runs = 2.5', "build.robust_runs: must be an integer in [0, 10000]"),
    ('scenarios = ["paper-1-disturbed"]\nplant_compare_on = "paper-1"',
     "build.plant_compare_on: 'paper-1' is not among"),
    ('plant_compare_on = 1', "build.plant_compare_on: must be a scenario name"),
])
def test_bad_build_options_exit_2_nothing_written(tmp_path, build, message):
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[build]\n{build}\n")
    result = CliRunner().invoke(main, ["build", str(cfg), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("jobs", ["two", "-1", "65"])
def test_bad_jobs_exit_2_nothing_written(tmp_path, monkeypatch, jobs):
    """The build's worker processes (``VDVA_JOBS``): a bad value is named, exit 2, nothing written."""
    monkeypatch.setenv("VDVA_JOBS", jobs)
    result = CliRunner().invoke(main, ["build", "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert "VDVA_JOBS: must be an integer in 0..64" in result.output
    assert not (tmp_path / "o").exists()
