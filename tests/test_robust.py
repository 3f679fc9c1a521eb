"""Monte Carlo robustness (issue 11): the [robust] table, the seeding, the study in a loop, a
process pool and a local Dask cluster (identical JSON), the CLI.

The end-to-end studies fly a 1.5 s scenario whose disturbances act from t = 0 on the VM
backend (no C compile per run); the same seed and scenario throughout, so the closed loops
memoised by the first study serve the others in this process.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.design import AXES, ConfigError
from vdva_design.pipeline.robust import prepare_study, robust_study
from vdva_design.pipeline.robust_results import robust_json_text, robust_markdown, write_robust
from vdva_design.pipeline.robust_spec import (
    PARAMETERS,
    default_distributions,
    robust_spec_from_dict,
    sample_run,
)
from vdva_design.pipeline.robust_study import _run_inputs, run_indices, run_nominal
from vdva_design.sim import closed_loop as closedloop
from vdva_design.tuning.resolve import resolve

QUICK = {"base": "paper-1", "duration": 1.5, "metrics_window": [0.5, 1.5],
         "disturbances": [{"axis": "z", "amplitude": 1.0, "omega": 20.0, "start": 0.0},
                          {"axis": "psi", "amplitude": 0.2, "omega": 30.0, "start": 0.0},
                          {"axis": "phi", "amplitude": 0.05, "omega": 30.0, "start": 0.0}]}
TABLE = {"runs": 6, "seed": 11, "scenario": "quick",
         "disturbance_omega_error": {"dist": "uniform", "low": -0.05, "high": 0.05},
         "disturbance_amplitude_error": {"dist": "normal", "mean": 0.0, "std": 0.1}}


@pytest.fixture(scope="module")
def resolved():
    return replace(resolve(None), raw={"scenarios": {"quick": QUICK}, "robust": TABLE})


@pytest.fixture(scope="module")
def serial(resolved):
    return robust_study(resolved, executor="serial", backend="vm")


# --------------------------------------------------------------------------- the table

@pytest.mark.parametrize(("table", "field"), [
    ({"runs": 0}, "robust.runs"),
    ({"seed": -1}, "robust.seed"),
    ({"mode": "fast"}, "robust.mode"),
    ({"plant": "stiff"}, "robust.plant"),
    ({"attenuation": "dB"}, "robust.attenuation"),
    ({"bound_angle": 0.0}, "robust.bound_angle"),
    ({"masss_error": 0.1}, "robust.masss_error"),
    ({"mass_error": 0.1}, "robust.mass_error"),                       # needs the rigid body
    ({"disturbance_omega_error": {"dist": "gamma"}}, "robust.disturbance_omega_error.dist"),
    ({"disturbance_omega_error": {"dist": "uniform", "low": -0.1}},
     "robust.disturbance_omega_error.high"),
    ({"disturbance_omega_error": {"dist": "uniform", "low": -0.95, "high": 0.1}},
     "robust.disturbance_omega_error.low"),
    ({"disturbance_amplitude_error": {"dist": "normal", "mean": 0.0, "std": -1.0}},
     "robust.disturbance_amplitude_error.std"),
    ({"delay_samples": {"dist": "uniform", "low": 0, "high": 2}}, "robust.delay_samples.dist"),
    ({"delay_samples": {"dist": "integers", "low": 0, "high": 2.5}}, "robust.delay_samples.high"),
    ({"disturbance_omega_error": {"dist": "integers", "low": 0, "high": 1}},
     "robust.disturbance_omega_error.dist"),
])
def test_bad_tables_name_the_field(table, field):
    with pytest.raises(ConfigError) as err:
        robust_spec_from_dict(table)
    assert err.value.field == field


def test_rigid_body_parameters_need_the_rigid_body_plant():
    spec = robust_spec_from_dict({"mass_error": {"dist": "uniform", "low": -0.1, "high": 0.1},
                                  "delay_samples": {"dist": "integers", "low": 0, "high": 2}},
                                 plant_model="rigid-body")
    assert list(spec.distributions) == ["mass_error", "delay_samples"]
    assert robust_spec_from_dict({"delay_samples": 1}).distributions["delay_samples"].value == 1


def test_defaults():
    spec = robust_spec_from_dict(None)
    assert (spec.runs, spec.seed, spec.scenario, spec.plant) == (100, 0, "paper-1-disturbed", "ideal")
    assert set(spec.distributions) == {"disturbance_omega_error", "disturbance_amplitude_error"}
    rigid = default_distributions("rigid-body")
    assert {"mass_error", "inertia_error", "delay_samples"} <= set(rigid)
    assert "motor_time_constant" not in rigid          # the vehicle's stated τ_m, not drawn
    # naming one distribution replaces the default set
    only = robust_spec_from_dict({"disturbance_amplitude_error": 0.1})
    assert list(only.distributions) == ["disturbance_amplitude_error"]


# --------------------------------------------------------------------------- the seeding

def test_run_k_depends_on_seed_k_and_parameter_only():
    everything = {p.name: ({"dist": "integers", "low": 0, "high": 2} if p.integer else
                           {"dist": "uniform", "low": p.low / 2, "high": p.high / 2})
                  for p in PARAMETERS}
    full = robust_spec_from_dict({**everything, "runs": 1000, "seed": 5}, plant_model="rigid-body")
    small = robust_spec_from_dict({"runs": 3, "seed": 5,
                                   "mass_error": everything["mass_error"]}, plant_model="rigid-body")
    draws = [sample_run(full, k, n_frequencies=4, n_disturbances=6) for k in range(200)]
    for k in range(3):   # fewer runs, fewer parameters: the same mass errors
        assert sample_run(small, k, n_frequencies=4, n_disturbances=6) == {
            "mass_error": draws[k]["mass_error"]}
    assert len({d["mass_error"] for d in draws}) == 200
    assert {d["delay_samples"] for d in draws} == {0, 1, 2}          # both ends included
    assert all(len(d["inertia_error"]) == 3 and len(d["disturbance_omega_error"]) == 4
               and len(d["disturbance_amplitude_error"]) == 6 for d in draws)
    assert all(-0.45 <= d["mass_error"] <= 0.45 for d in draws)
    other = robust_spec_from_dict({**everything, "seed": 6}, plant_model="rigid-body")
    assert sample_run(other, 0, n_frequencies=4, n_disturbances=6) != draws[0]


def test_a_nominal_frequency_shares_its_draw(resolved):
    ctx, _ = prepare_study(resolved, backend="vm")
    params = sample_run(ctx.spec, 3, n_frequencies=2, n_disturbances=3)
    scenario, plant = _run_inputs(ctx, params)
    z, psi, phi = scenario.disturbances
    e20, e30 = params["disturbance_omega_error"]
    assert math.isclose(z.omega, 20.0 * (1 + e20), rel_tol=1e-15)
    assert psi.omega == phi.omega and math.isclose(psi.omega, 30.0 * (1 + e30), rel_tol=1e-15)
    assert math.isclose(z.amplitude, 1.0 * (1 + params["disturbance_amplitude_error"][0]),
                        rel_tol=1e-15)
    assert plant.model == "ideal"


# --------------------------------------------------------------------------- the study

def test_study_summary(serial):
    assert len(serial.records) == 6 and [r.index for r in serial.records] == list(range(6))
    assert serial.bounded_fraction == 1.0
    for a in AXES:
        s = serial.axes[a]
        assert s.fraction_bounded == 1.0
        assert s.rms[0] <= s.rms[1] <= s.rms[2]
    for a in ("z", "phi", "psi"):
        p = serial.axes[a].attenuation_db
        assert p[0] <= p[1] <= p[2]
    # z's absorber is at 20 rad/s: > 10 dB even 5 % off tune, 1 s after the start
    assert serial.axes["z"].attenuation_db[0] > 10.0
    # φ's absorber is at 100 rad/s, its disturbance at 30: no attenuation to speak of
    assert max(map(abs, serial.axes["phi"].attenuation_db)) < 1.0
    assert serial.axes["x"].attenuation_db is None
    text = robust_markdown(serial)
    assert "| z | 20 | 100.0% |" in text


def test_tight_bound_makes_runs_unbounded(resolved):
    res = robust_study(resolved, {**TABLE, "bound_position": 1e-6}, executor="serial",
                       backend="vm")
    assert res.axes["z"].fraction_bounded == 0.0 and res.axes["z"].rms is None
    assert res.axes["psi"].fraction_bounded == 1.0 and res.bounded_fraction == 0.0


def test_processes_and_chunks_give_identical_json(resolved, serial):
    pooled = robust_study(resolved, executor="processes", workers=2, chunk=2, backend="vm")
    threads = robust_study(resolved, executor="threads", workers=2, chunk=4, backend="vm")
    assert robust_json_text(pooled) == robust_json_text(serial) == robust_json_text(threads)


def test_linear_attenuation_matches_the_simulated_baseline(resolved):
    """Nominal runs: the linear absorbers-off baseline within 0.5 dB of the simulated one."""
    table = {"runs": 1, "seed": 0, "scenario": "quick", "disturbance_amplitude_error": 0.0}
    lin = robust_study(resolved, table, executor="serial", backend="vm")
    sim = robust_study(resolved, {**table, "attenuation": "simulated"}, executor="serial",
                       backend="vm")
    for a in ("z", "psi"):
        assert abs(lin.axes[a].attenuation_db[1] - sim.axes[a].attenuation_db[1]) < 0.5


@pytest.mark.parametrize("attenuation", ["linear", "simulated"])
def test_no_attenuation_for_a_disturbance_absent_from_part_of_the_window(resolved, attenuation):
    """z starts before the window, ψ inside it, φ after it: only z has an attenuation."""
    late = {**QUICK, "disturbances": [{**QUICK["disturbances"][0], "start": 0.5},
                                      {**QUICK["disturbances"][1], "start": 1.0},
                                      {**QUICK["disturbances"][2], "start": 2.0}]}
    res = robust_study(replace(resolved, raw={"scenarios": {"late": late}}),
                       {"runs": 2, "seed": 0, "scenario": "late", "attenuation": attenuation},
                       executor="serial", backend="vm")
    assert res.axes["z"].attenuation_db[0] > 10.0
    assert res.axes["psi"].attenuation_db is None and res.axes["phi"].attenuation_db is None
    assert "| psi | 30 | 100.0% |" in robust_markdown(res)
    rows = [r for r in robust_markdown(res).splitlines() if r.startswith("| ") and "%" in r]
    assert [r.split(" | ")[0][2:] for r in rows if r.endswith("| — |")] == \
        ["x", "y", "phi", "theta", "psi"]       # no disturbance (x, y, θ) or a late one


def test_json_schema_and_files(serial, tmp_path):
    paths = write_robust(serial, tmp_path)
    assert sorted(p.name for p in paths) == ["robust.json", "robust.md", "robust.png"]
    data = json.loads((tmp_path / "robust.json").read_text())
    assert data["schema"] == "vdva-robust/1" and data["percentile_method"] == "linear"
    assert list(data) == sorted(data)
    assert data["axes"]["z"]["disturbance_rad_s"] == [20.0]
    assert set(data["axes"]["z"]["attenuation_db"]) == {"p5", "p50", "p95"}
    assert len(data["runs"]) == 6 and data["runs"][2]["index"] == 2
    assert (tmp_path / "robust.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_local_dask_cluster_gives_identical_json(resolved, serial):
    """The scale-out path: a local cluster of two worker processes, the same bytes."""
    pytest.importorskip("distributed")
    res = robust_study(resolved, scheduler="local:2", chunk=2, backend="vm")
    assert robust_json_text(res) == robust_json_text(serial)


# --------------------------------------------------------------------------- the plant

def test_rigid_body_study_is_identical_in_a_pool(resolved):
    # the paper's gains (θ: 2500 N·m/rad at 1 kHz) tolerate well under 1 ms of motor lag and
    # no delay: τ_m of 5–30 ms diverges in every run, one period of delay in these
    table = {"runs": 4, "seed": 2, "scenario": "quick", "plant": "rigid-body",
             "mass_error": {"dist": "uniform", "low": -0.05, "high": 0.05},
             "inertia_error": {"dist": "uniform", "low": -0.05, "high": 0.05},
             "motor_time_constant": {"dist": "uniform", "low": 0.0, "high": 0.0005},
             "delay_samples": {"dist": "integers", "low": 0, "high": 1}}
    one = robust_study(resolved, table, executor="serial", backend="vm")
    assert one.context.spec.mode == "sampled"     # the default with a rigid body and a delay
    two = robust_study(resolved, table, executor="processes", workers=2, chunk=1, backend="vm")
    assert robust_json_text(one) == robust_json_text(two)
    delays = [r.parameters["delay_samples"] for r in one.records]
    assert delays == [1, 1, 1, 0]
    assert one.records[3].axes["z"].bounded and one.records[3].axes["z"].peak < 0.1
    assert all(r.error is not None and "tilt" in r.error for r in one.records[:3])
    ctx, _ = prepare_study(resolved, table)
    _, plant = _run_inputs(ctx, one.records[1].parameters)
    assert plant.model == "rigid-body" and plant.mass_error == one.records[1].parameters["mass_error"]


# --------------------------------------------------------------------------- the command

def _config(tmp_path, robust: dict) -> str:
    lines = ['[scenarios.quick]', 'base = "paper-1"', 'duration = 1.5', 'metrics_window = [0.5, 1.5]',
             'disturbances = [{axis = "z", amplitude = 1.0, omega = 20.0, start = 0.0}]',
             "[robust]"] + [f"{k} = {json.dumps(v)}" for k, v in robust.items()]
    path = tmp_path / "study.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_cli_writes_the_study(tmp_path):
    cfg = _config(tmp_path, {"scenario": "quick", "seed": 4})
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["robust", cfg, "--runs", "3", "--out", str(out), "--quiet",
                                    "--executor", "serial", "--backend", "vm"])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["robust.json", "robust.md", "robust.png"]
    assert "100.0% of 3 runs bounded" in res.output
    assert json.loads((out / "robust.json").read_text())["spec"]["seed"] == 4


@pytest.mark.parametrize("args", [["--runs", "0"], ["--scenario", "nope"], ["--workers", "0"],
                                  ["--scheduler", "local:zero"]])
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, args):
    cfg = _config(tmp_path, {"scenario": "quick"})
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["robust", cfg, "--out", str(out), "--quiet", *args])
    assert res.exit_code == 2, res.output
    assert "error: " in res.output and not out.exists()


def test_continuous_mode_with_a_delay_is_a_config_error(resolved):
    with pytest.raises(ConfigError) as err:
        prepare_study(resolved, {"mode": "continuous", "plant": "rigid-body",
                                 "delay_samples": {"dist": "integers", "low": 0, "high": 2}})
    assert err.value.field == "robust.mode" and "robust.delay_samples" in str(err.value)
    ctx, _ = prepare_study(resolved, {"delay_samples": 1})              # no mode: sampled
    assert ctx.spec.mode == "sampled"
    ctx, _ = prepare_study(resolved, {"mode": "continuous", "delay_samples": 0})
    assert ctx.spec.mode == "continuous"
    assert prepare_study(resolved, {"runs": 2})[0].spec.mode == "continuous"   # ideal, no delay


def test_drawn_runs_share_one_loop(resolved, monkeypatch):
    """Runs that differ in Ω, A and the true vehicle fly one loop (the numbers are runtime p)."""
    monkeypatch.setattr(closedloop, "_MEMO", {})
    table = {**TABLE, "runs": 3, "plant": "rigid-body",
             "mass_error": {"dist": "uniform", "low": -0.1, "high": 0.1},
             "motor_time_constant": {"dist": "uniform", "low": 0.0001, "high": 0.0005}}
    ctx, _ = prepare_study(resolved, table, backend="vm")
    records = run_indices(ctx, executor="serial")
    assert len(closedloop._MEMO) == 1 and len(records) == 3
    # the nominal run the summary adds flies the [plant] table's τ_m (none): a loop of its own
    assert run_nominal(ctx).axes["z"].attenuation_db is not None
