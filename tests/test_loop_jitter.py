"""Loop-timing jitter (vdva_design.sim.loop_jitter): the controller's period varies per step,
the plant integrates the true elapsed time.

Without jitter the jittered loop is the sampled simulator (same attenuation); zero-mean
jitter of 1.5 % leaves a fixed absorber most of its rejection, a loop that runs 1 % off its
nominal rate on average detunes it by that 1 %. A 3 s scenario with a z disturbance at the
paper's 20 rad/s absorber from t = 0, on the VM.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vdva_design.design import paper_design
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.loop_jitter import JITTER_CLIP, jitter_attenuation, jitter_periods, jitter_run
from vdva_design.sim.metrics import compute_metrics
from vdva_design.sim.simulate import simulate

SHORT = {"base": "paper-1", "duration": 3.0, "metrics_window": [1.5, 3.0],
         "disturbances": [{"axis": "z", "amplitude": 1.0, "omega": 20.0, "start": 0.0}]}


@pytest.fixture(scope="module")
def scenario():
    return get_scenario("short", {"scenarios": {"short": SHORT}})


def test_periods_are_seeded_clipped_and_checked():
    d = paper_design()
    T = 1.0 / d.controller.rate
    a = jitter_periods(d, 20_000, 0.015, seed=3)
    assert np.array_equal(a, jitter_periods(d, 20_000, 0.015, seed=3))
    assert not np.array_equal(a, jitter_periods(d, 20_000, 0.015, seed=4))
    assert math.isclose(np.std(a / T - 1.0), 0.015, rel_tol=0.03)
    assert np.max(np.abs(a / T - 1.0)) <= JITTER_CLIP * 0.015 + 1e-15
    assert math.isclose(np.mean(jitter_periods(d, 20_000, 0.0, 0, bias=0.01)), 1.01 * T)
    for bad in ({"sigma": -0.01}, {"sigma": 0.5}, {"sigma": 0.0, "bias": 0.4}):
        with pytest.raises(ValueError, match="must be in"):
            jitter_periods(d, 10, seed=0, **{"bias": 0.0, **bad})


def test_without_jitter_it_is_the_sampled_simulator(scenario):
    d = paper_design()
    on = simulate(d, scenario, "sampled", backend="vm")
    off = simulate(d, replace(scenario, absorbers=False), "sampled", backend="vm")
    expected = compute_metrics(on, baseline=off).attenuation("z")
    got = jitter_attenuation(d, scenario, 0.0)
    assert set(got) == {"z"} and abs(got["z"] - expected) < 0.5, (got, expected)
    run = jitter_run(d, scenario, 0.0)
    assert np.allclose(np.diff(run.t), 1.0 / d.controller.rate)
    assert run.t[-1] <= scenario.duration and run.pose_ref.shape == (run.t.size, 6)


def test_the_plant_runs_on_the_true_time(scenario):
    run = jitter_run(paper_design(), scenario, 0.015, seed=2)
    steps = np.diff(run.t) * paper_design().controller.rate
    assert np.std(steps - 1.0) > 0.01 and scenario.duration - 0.002 < run.t[-1] <= 3.0


def test_zero_mean_jitter_keeps_the_rejection_a_rate_bias_does_not(scenario):
    d = paper_design()
    clean = jitter_attenuation(d, scenario, 0.0)["z"]
    jittered = jitter_attenuation(d, scenario, 0.015, seed=1)["z"]
    biased = jitter_attenuation(d, scenario, 0.0, bias=0.01)["z"]
    assert clean - jittered < 5.0 and clean - biased > 15.0, (clean, jittered, biased)
