"""The rotor speed as measured (issue 24): telemetry rate, delay, noise and dropouts in front of
rotor-driven absorbers, and the attenuation each leaves. On main the step was fed the exact
speed at every step, and no option said otherwise."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vdva_design.design import AXES, ConfigError, paper_design
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.plant import PlantSpec, SpeedSensor, plant_from_dict
from vdva_design.sim.moving_metrics import moving_metrics
from vdva_design.sim.simulate import simulate
from vdva_design.sim.speed_sensor import (
    SENSOR_STATE,
    sensed_controller,
    sensor_age,
    sensor_findings,
    sensor_function,
)
from vdva_design.tuning.tune import tune

T = 1e-3
W0 = 5.0


def _fed(sensor, speed):
    """The speed fed to the step at each sample of ``speed`` (rad/s, one per period T)."""
    fn, state, out = sensor_function(sensor, T, 5.0), np.zeros(len(SENSOR_STATE)), []
    for w in speed:
        fed, state = fn(state, w)
        out.append(float(fed))
    return np.array(out)


def _rotor(design):
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(
        replace(ab, source="rotor", harmonic=ab.omega / W0, omega_min=0.7 * ab.omega,
                omega_max=1.3 * ab.omega, stiffness_law="constant-ka")
        for ab in design.axes[a].absorbers)) for a in AXES})


def test_a_4_hz_telemetry_holds_each_sample_a_period():
    t = np.arange(0.0, 2.0, T)
    speed = 5.0 * (1.0 + 0.2 * t)                                  # a 20 %/s ramp
    fed = _fed(SpeedSensor(rate=4.0), speed)
    changes = np.flatnonzero(np.diff(fed)) + 1
    assert list(changes) == [250, 500, 750, 1000, 1250, 1500, 1750]
    assert fed[260] == pytest.approx(speed[250]) and fed[0] == pytest.approx(speed[0])
    late = _fed(SpeedSensor(rate=4.0, delay=0.05), speed)          # measured 50 steps before
    assert late[260] == pytest.approx(speed[200]) and late[0] == 5.0
    ahead = _fed(SpeedSensor(rate=4.0, delay=0.05, extrapolate=True), speed)
    assert np.abs(ahead[600:] - speed[600:]).max() < 1e-9            # a ramp is followed exactly
    assert np.abs(fed[600:] - speed[600:]).max() == pytest.approx(5.0 * 0.2 * 0.249, rel=1e-3)


def test_gaps_lose_the_samples_due_in_them_and_noise_is_seeded():
    t = np.arange(0.0, 20.0, T)
    speed = 5.0 * (1.0 + 0.01 * t)
    sensor = SpeedSensor(rate=4.0, dropout=0.1, dropout_interval=0.5)
    arrivals = np.flatnonzero(np.diff(_fed(sensor, speed))) + 1
    lost = 80 - 1 - arrivals.size                                  # 80 samples due after t = 0
    assert 0.1 * 80 < lost < 0.4 * 80                              # ≈ 0.1/0.25 per slot of 2 samples
    assert np.diff(arrivals).max() == 500                          # one lost: the last held 0.5 s
    noisy = SpeedSensor(rate=50.0, noise=0.01, seed=3)
    a, b = _fed(noisy, speed), _fed(noisy, speed)
    due = np.arange(20, speed.size, 20)                            # a sample every 20 steps
    rel = a[due] / speed[due] - 1.0
    assert np.array_equal(a, b) and 0.008 < rel.std() < 0.012
    assert np.abs(rel).max() <= 0.01 * math.sqrt(3.0) + 1e-12      # uniform, std 1 %
    assert sensor_age(sensor, T) == pytest.approx(0.5)


def test_the_plant_table_declares_the_sensor_and_the_loop_never_drops_it():
    p = plant_from_dict({"speed_sensor_rate": 4.0, "speed_sensor_dropout": 0.1})
    assert p.speed_sensor() == SpeedSensor(rate=4.0, dropout=0.1) and not PlantSpec().speed_sensor().active
    with pytest.raises(ConfigError, match=r"plant.speed_sensor_rate: must be in \(0, inf\)"):
        plant_from_dict({"speed_sensor_rate": 0.0})
    with pytest.raises(ConfigError, match=r"plant\.speed_sensor_delay: must be less than one telemetry"):
        sensed_controller(_rotor(paper_design()), SpeedSensor(rate=4.0, delay=0.3))
    design = _rotor(paper_design())
    s = replace(get_scenario("paper-1-disturbed"), duration=0.5, metrics_window=(0.0, 0.5), plant=p)
    auto = simulate(design, s, "sampled")         # the plant's sensor flown in front of the step
    run = simulate(design, s, "sampled", controller=sensed_controller(design, p.speed_sensor()))
    assert run.controller_state.shape[1] == len(sensed_controller(design, p.speed_sensor()).initial_state)
    np.testing.assert_array_equal(auto.state, run.state)
    with pytest.raises(ConfigError, match=r"mode: a rotor speed sensor .* runs in mode 'sampled'"):
        simulate(design, s, "c")


@pytest.mark.slow
def test_rotor_driven_absorbers_fed_at_4_hz_with_100_ms_gaps():
    """paper-1-moving (optimal tuning): the attenuation during the ramp, stated per axis; where
    its minimum is below 20 dB the sensor's findings say why (the speed's age at the ramp's
    rate). Measured: minimum 16.1–26.0 dB, median 24.4–32.8 dB (held); extrapolated, median
    41–66 dB, minimum 16.9–36.9 dB (each reversal)."""
    design = _rotor(tune(paper_design(), "optimal").design)
    s = get_scenario("paper-1-moving")
    base = simulate(design.without_absorbers(), s, "sampled")
    sensor = SpeedSensor(rate=4.0, dropout=0.1, dropout_interval=0.5)
    run = simulate(design, s, "sampled", controller=sensed_controller(design, sensor))
    moving = moving_metrics(run, base)
    median = {m.axis: float(np.nanmedian(m.attenuation_db)) for m in moving}
    low = {m.axis: float(np.nanmin(m.attenuation_db)) for m in moving}
    assert min(median.values()) >= 20.0
    lines = sensor_findings(sensor, T, moving, 20.0)
    assert {line.split(":")[0] for line in lines} == {a for a, v in low.items() if v < 20.0}
    assert all("4 Hz" in line and "0.5 s old" in line for line in lines)
