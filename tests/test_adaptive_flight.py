"""Moving absorbers in the sampled loop (issue 13): the prescribed rotor speed, the ramp's attenuation."""

from __future__ import annotations

import json
import subprocess
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from click.testing import CliRunner
from codegen_support import require_tool

from vdva_design.cli import main
from vdva_design.design import AXES, ConfigError, paper_design
from vdva_design.scenarios.moving import frequency_values
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.disturbance_signals import _Disturbances, disturbance_parameters
from vdva_design.sim.loop_controller import prescribed_rotor_speed
from vdva_design.sim.moving_metrics import BELOW_DB, moving_metrics
from vdva_design.sim.simulate import simulate
from vdva_design.tuning.tune import tune

#: The nominal rotor speed of the tests, rad/s: each absorber's harmonic is Ω / W0.
W0 = 5.0


def rotor_driven(design, law="constant-ka", span=0.3):
    """``design`` with every absorber following the rotor speed over Ω(1 ± span)."""
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(
        replace(ab, source="rotor", harmonic=ab.omega / W0, omega_min=(1 - span) * ab.omega,
                omega_max=(1 + span) * ab.omega, stiffness_law=law)
        for ab in design.axes[a].absorbers)) for a in AXES})


def test_the_loop_prescribes_the_disturbance_frequency_over_the_harmonic():
    scenario = get_scenario("paper-1-moving")
    design = rotor_driven(paper_design())
    t = ca.SX.sym("t")
    dist = _Disturbances(scenario, t, ca.DM(disturbance_parameters(scenario)))
    w = ca.Function("w", [t], [prescribed_rotor_speed(design, dist)])
    times = np.linspace(0.0, 45.0, 451)
    want = frequency_values(scenario.disturbances[0].frequency, 5.0, times) / 1.0   # x: k = 1
    got = np.array([float(w(v)) for v in times])
    assert np.allclose(got, want, rtol=1e-14) and got.max() > 6.4 and got.min() < 3.6
    # ψ's absorber (k = 6) then follows ψ's own disturbance, 30 rad/s on the same profile
    psi = frequency_values(scenario.disturbances[5].frequency, 30.0, times)
    assert np.allclose(6.0 * got, psi, rtol=1e-13)


def test_moving_absorbers_do_not_fly_in_continuous_mode():
    with pytest.raises(ConfigError, match="mode: a design with moving absorbers"):
        simulate(rotor_driven(paper_design()), get_scenario("paper-1-moving"), "continuous")


def test_c_mode_flies_the_generated_step_with_the_rotor_speed():
    """The generated C (double) with the prescribed rotor speed equals sampled mode to 1e-9
    through the ramp (26–29 s: the frequency moves and reverses at +30 %)."""
    require_tool("gcc")
    design = rotor_driven(tune(paper_design(), "optimal").design)
    scenario = replace(get_scenario("paper-1-moving"), duration=29.0, metrics_window=(25.0, 29.0))
    samp, c = simulate(design, scenario, "sampled"), simulate(design, scenario, "c")
    assert c.mode == "c" and c.t.shape == samp.t.shape
    assert np.abs(c.state - samp.state).max() <= 1e-9
    assert np.abs(c.controller_state - samp.controller_state).max() <= 1e-9
    assert np.array_equal(c.status, samp.status)


@pytest.fixture(scope="module")
def ramp_runs():
    """The optimal design on ``paper-1-moving`` (±20 %/s over ±30 %): absorbers off, fixed,
    rotor-driven (constant k_a, the matched law for the ramp's constant amplitude)."""
    design = tune(paper_design(), "optimal").design
    scenario = get_scenario("paper-1-moving")
    runs = {name: simulate(d, scenario, "sampled") for name, d in (
        ("off", design.without_absorbers()), ("fixed", design), ("rotor", rotor_driven(design)))}
    return {name: moving_metrics(runs[name], runs["off"]) for name in ("fixed", "rotor")}


def test_the_rotor_driven_absorber_keeps_20_db_where_the_fixed_one_loses_it(ramp_runs):
    fixed, rotor = ramp_runs["fixed"], ramp_runs["rotor"]
    assert [m.axis for m in rotor] == list(AXES)
    lost_somewhere = 0
    for f, r in zip(fixed, rotor, strict=True):
        assert np.array_equal(f.t, r.t)
        lost = f.attenuation_db < BELOW_DB
        lost_somewhere += int(lost.any())
        if lost.any():                  # the acceptance: ≥ 20 dB where fixed < 6 dB
            assert r.attenuation_db[lost].min() >= 20.0, r.axis
        # the lock is immediate: from the first instant of the window, never below 6 dB
        assert r.attenuation_db.min() > 15.0 and np.median(r.attenuation_db) > 25.0, r.axis
    assert lost_somewhere >= 4          # z, φ, θ, ψ: the fixed absorbers do lose it


def test_status_reports_no_rotor_speed_fault_in_flight():
    result = simulate(rotor_driven(paper_design()), get_scenario("paper-1"), "sampled")
    assert not np.any(result.status >> 11 & 1)


@pytest.mark.slow
def test_vdva_build_runs_a_rotor_driven_design(tmp_path):
    """``vdva build`` on a CONFIG whose absorbers follow the rotor speed: every stage runs (the
    scenarios in sampled mode, the generated C with its rotor_speed argument, the check's
    moving ranges), and the C folder's own test passes."""
    lines = ['name = "rotor-driven"', "[tuning]", 'method = "optimal"',
             "[build]", 'scenarios = ["paper-1-moving"]', "robust_runs = 4",
             'compare_on = "paper-1-moving"']
    for a, w in {"x": 5.0, "y": 5.0, "z": 20.0, "phi": 100.0, "theta": 80.0, "psi": 30.0}.items():
        lines += [f"[axes.{a}]", f"[[axes.{a}.absorbers]]", f"omega = {w}", 'source = "rotor"',
                  f"harmonic = {w / W0}", f"omega_min = {0.7 * w}", f"omega_max = {1.3 * w}",
                  'stiffness_law = "constant-ka"']
    cfg = tmp_path / "rotor.toml"
    cfg.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["build", str(cfg), "--out", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "simulations" / "paper-1-moving" / "metrics.json").read_text())
    assert metrics["mode"] == "sampled"
    assert min(m["attenuation_db_min"] for m in metrics["moving"]) > 15.0
    assert "rotor_speed" in (out / "codegen" / "vdva.h").read_text()
    design = json.loads((out / "design" / "design.json").read_text())
    assert design["axes"]["psi"]["moving_range"]["frozen_hurwitz_proved"] is True
    check = subprocess.run(["make", "-s", "-C", str(out / "codegen"), "check"], capture_output=True,
                           text=True, check=False)
    assert check.returncode == 0 and ", 0 failures" in check.stdout
