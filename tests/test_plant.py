"""The plant a scenario flies (issue 11): ideal vs rigid body, modes, delay, bias, τ_m onset, input."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from vdva_design.analysis.robustness import axis_robustness
from vdva_design.cli import main as cli
from vdva_design.design import ConfigError, paper_design
from vdva_design.model.discrete_controller import discrete_controller
from vdva_design.model.rotors import rotor_forces
from vdva_design.scenarios.parse import get_scenario, list_scenarios, scenario_from_dict
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Noise, Scenario, describe_scenario
from vdva_design.sim.simulate import scenario_design, simulate
from vdva_design.tuning.resolve import resolve

DESIGN = paper_design()
RIGID = PlantSpec("rigid-body")        # the design's own parameters, no lag, no drag
QUAD = "examples/quad-500g.toml"


@pytest.fixture(scope="module")
def quad():
    """quad-500g as every command resolves it (tuned by its [tuning] table)."""
    return resolve(QUAD)


def _hover(amplitude: float, duration: float = 3.0) -> Scenario:
    """Hold the origin from an offset start (x, y, z), ψ = 0."""
    return Scenario(name="hover", duration=duration,
                    initial_pose=(amplitude, -amplitude, 0.5 * amplitude, 0.0, 0.0, 0.0))


# --------------------------------------------------------------------------- (a) the convention

@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_rigid_body_with_the_designs_parameters_is_the_ideal_plant_at_hover(mode):
    """0.1 mm offset, ψ = 0: max |Δ| over the 12-vector ≤ 1e-6 (measured 2.8e-7, on ψ̇).

    The difference is the second-order model departure (Euler rates as body rates: ψ̈ gets
    φ̇θ̇), so ten times the offset gives about 100 times it (measured 2.9e-5, ratio 103); a
    wrong angle or moment convention would be first order (≥ 1e-4 here) or diverge.
    """
    small = np.abs(simulate(DESIGN, _hover(1e-4), mode).state
                   - simulate(DESIGN, _hover(1e-4), mode, plant=RIGID).state).max()
    large = np.abs(simulate(DESIGN, _hover(1e-3), mode).state
                   - simulate(DESIGN, _hover(1e-3), mode, plant=RIGID).state).max()
    assert small <= 1e-6
    assert 50.0 < large / small < 200.0


def test_rigid_body_result_fields():
    res = simulate(DESIGN, _hover(1e-4, 0.5), "sampled", plant=RIGID)
    assert res.plant == RIGID and res.plant_state.shape == (res.t.size, 17)
    assert np.allclose(res.plant_state[:, :3], res.state[:, :3], atol=0.0)
    ideal = simulate(DESIGN, _hover(1e-4, 0.5), "sampled")
    assert ideal.plant == PlantSpec() and np.array_equal(ideal.plant_state, ideal.state)


# --------------------------------------------------------------------------- (b) the paper's yaw

@pytest.mark.slow
def test_paper_scenario_1_on_the_rigid_body_differs_by_the_measured_amount():
    """Scenario 1 (ψ from 0.5 rad, sampled): two departures, measured.

    Before 18.8 s only the kinematics differ (Eq. 3's rotational rows treat Euler rates as
    body rates): measured max |Δy| 3.3e-5 m, |Δφ| 7.6e-5 rad (at 11 s), |Δθ| < 7e-4 rad.
    At t = 18.85 s the ψ reference switches segment, τ_ψ saturates at 5 N·m and Eq. 1 asks
    rotors 1, 3 for −76 N: the ideal plant applies it, the rigid body's rotors stop at
    ω = 0, so the thrust dips: |Δz| 7.8 mm, |Δż| 0.18 m/s, |Δψ̇| 0.098 rad/s.
    """
    s = get_scenario("paper-1")
    d = scenario_design(s)
    a, b = simulate(d, s, "sampled"), simulate(d, s, "sampled", plant=RIGID)
    delta = np.abs(a.state - b.state)
    assert np.isfinite(delta).all()
    before = a.t < 18.8
    kin = delta[before].max(axis=0)
    assert kin[:3].max() < 2e-4 and kin[3:6].max() < 2e-3      # m, rad
    assert kin[3:6].max() > 1e-6                               # a real departure
    v = d.vehicle
    forces = np.array(rotor_forces(*a.inputs.T, v.arm_length, v.drag_coefficient))
    assert forces[:, before].min() > 0.0 > forces.min()        # the ideal asks for F < 0
    whole = delta.max(axis=0)
    assert whole[2] < 0.02 and whole[3:6].max() < 2e-3         # z: m; angles: rad
    assert np.abs(a.state[-1] - b.state[-1]).max() < 1e-3      # both settle to the same hover


# --------------------------------------------------------------------------- (c) mode c

def test_mode_c_flies_the_rigid_body_as_sampled_mode_does(quad):
    """quad-500g, with lag, drag, mass error, delay, bias and noise: c vs sampled ≤ 1e-9."""
    s = replace(get_scenario("hover-disturbed", quad.raw, duration=1.0),
                noise=Noise(amplitude=1e-3, seed=3))
    plant = PlantSpec("rigid-body", mass_error=0.05, inertia_error=(0.1, -0.1, 0.05),
                      motor_time_constant=1e-3, linear_drag=(0.1, 0.1, 0.2), delay_samples=2,
                      bias=(0.0, 0.0, 0.0, 1e-3, -1e-3, 0.0))
    d = quad.design
    a, c = simulate(d, s, "sampled", plant=plant), simulate(d, s, "c", plant=plant)
    assert np.abs(a.state - c.state).max() <= 1e-9
    assert np.abs(a.plant_state - c.plant_state).max() <= 1e-9
    assert np.abs(a.inputs - c.inputs).max() <= 1e-9


# --------------------------------------------------------------------------- delay and bias

def test_delay_shifts_what_the_controller_sees_by_whole_periods():
    """Ideal plant, 3-period delay and a bias: the step's inputs at k are the controller's
    of y = state[max(k − 3, 0)] + bias (to 1e-12); continuous mode rejects a delay."""
    s = _hover(1e-3, 0.05)
    bias = (1e-4, 0.0, -1e-4, 1e-3, 0.0, 0.0)
    late = simulate(DESIGN, s, "sampled", plant=PlantSpec(delay_samples=3, bias=bias))
    ctrl = discrete_controller(DESIGN)
    offset = np.concatenate([bias, np.zeros(6)])
    for k in range(late.t.size):
        y = late.state[max(k - 3, 0)] + offset
        out = ctrl.signals(y, late.reference[k], late.controller_state[k], ctrl.parameters)[0]
        assert np.abs(np.asarray(out).ravel() - late.inputs[k]).max() < 1e-12, k
    base = simulate(DESIGN, s, "sampled")
    assert np.abs(base.inputs[5] - late.inputs[5]).max() > 1e-6
    with pytest.raises(ConfigError, match=r"plant\.delay_samples"):
        simulate(DESIGN, s, "continuous", plant=PlantSpec(delay_samples=1))


def test_one_period_delay_destabilises_the_papers_psi_as_predicted():
    """The paper's ψ has 0.46 ms of delay margin left after T/2 (linear analysis), so one
    period (1 ms) of measurement delay destabilises it: from a 1 mrad ψ offset on the ideal
    plant the loop grows into a limit cycle on the torque limit (|τ_ψ| = 5 N·m every 20 ms,
    |e_ψ| ≈ 2e-4 rad measured); without delay it settles (|τ_ψ| < 0.1 N·m after 0.5 s)."""
    assert axis_robustness(DESIGN, "psi").delay_margin_left < 1e-3
    s = Scenario(name="yaw", duration=1.0, initial_pose=(0.0, 0.0, 0.0, 0.0, 0.0, 1e-3))
    late = simulate(DESIGN, s, "sampled", plant=PlantSpec(delay_samples=1))
    now = simulate(DESIGN, s, "sampled")
    tail = late.t > 0.5
    limit = DESIGN.controller.max_torque[2]
    windows = np.abs(late.inputs[tail, 3]).reshape(-1, 20).max(axis=1)
    assert np.all(windows >= limit * (1 - 1e-12))
    assert np.abs(late.error("psi")[tail]).min() < 1e-4 < np.abs(late.error("psi")[tail]).max()
    assert np.abs(now.inputs[tail, 3]).max() < 0.1


# --------------------------------------------------------------------------- (d) motor lag onset

# The τ_m onset against the linear prediction, and the check and tuner at 5–50 ms:
# tests/test_motor_lag_flight.py.


# --------------------------------------------------------------------------- (e) selection, input

def test_config_plant_applies_to_every_scenario_unless_its_own():
    raw = {"plant": {"model": "rigid-body", "mass_error": 0.1},
           "scenarios": {"own": {"base": "paper-1", "plant": {"motor_time_constant": 0.01}},
                         "plain": {"base": "paper-1"}}}
    found = list_scenarios(raw)
    assert found["paper-1"].plant == PlantSpec("rigid-body", mass_error=0.1)
    assert found["plain"].plant == PlantSpec("rigid-body", mass_error=0.1)
    assert found["own"].plant == PlantSpec("rigid-body", mass_error=0.1, motor_time_constant=0.01)
    assert get_scenario("paper-1", raw).plant.model == "rigid-body"
    assert get_scenario("paper-1").plant is None
    assert "plant | rigid-body (mass_error = 0.1)" in describe_scenario(found["plain"])
    assert "plant" not in describe_scenario(get_scenario("paper-1"))


@pytest.mark.parametrize("table, field", [
    ({"model": "stiff"}, "scenarios.s.plant.model"),
    ({"mass_error": 2.0}, "scenarios.s.plant.mass_error"),
    ({"inertia_error": [0.1]}, "scenarios.s.plant.inertia_error"),
    ({"delay_samples": 1.5}, "scenarios.s.plant.delay_samples"),
    ({"wings": 2}, "scenarios.s.plant.wings"),
    ("rigid", "scenarios.s.plant"),
])
def test_bad_scenario_plant_table_names_the_field(table, field):
    with pytest.raises(ConfigError) as err:
        scenario_from_dict("s", {"base": "paper-1", "plant": table})
    assert err.value.field == field or err.value.field.startswith(field)


def test_bad_config_plant_table_is_a_config_error():
    with pytest.raises(ConfigError, match=r"plant\.motor_time_constant"):
        list_scenarios({"plant": {"motor_time_constant": -1.0}})


def test_cli_plant_option(tmp_path):
    runner = CliRunner()
    out = tmp_path / "rb"
    r = runner.invoke(cli, ["simulate", "--scenario", "paper-1", "--duration", "0.2", "--mode",
                            "sampled", "--plant", "rigid-body", "--no-plots", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "plant rigid-body" in r.output
    data = json.loads((out / "metrics.json").read_text())
    assert data["plant"]["model"] == "rigid-body" and data["plant"]["rotor_speed_max"] is None
    bad = tmp_path / "bad.toml"
    bad.write_text('[plant]\nmodel = "stiff"\n')
    r = runner.invoke(cli, ["simulate", str(bad), "--duration", "0.2", "--no-plots",
                            "--out", str(tmp_path / "no")])
    assert r.exit_code == 2 and "plant.model" in r.output
    assert not (tmp_path / "no").exists()
    r = runner.invoke(cli, ["simulate", "--plant", "stiff", "--out", str(tmp_path / "no")])
    assert r.exit_code == 2
    r = runner.invoke(cli, ["simulate", "--help"])
    assert "--plant" in r.output and "rigid-body" in r.output
