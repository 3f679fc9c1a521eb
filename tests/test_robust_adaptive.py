"""(slow) The Monte Carlo acceptance on the rigid body: fixed, estimated and rotor-driven
absorbers of the 0.5 kg vehicle with τ_m = 10 ms under the default spread (Ω ± 5 %, A ± 20 %,
mass and inertia ± 10 %, delay 0–1 periods).

The property: on every tuned axis the attenuation's 5th percentile is at least 30 dB, or
``robust.md`` says why not, and what it says is true: the draws it names, removed from the
run at the 5th percentile (every other draw kept), bring that run back to the target; and
the runs that were not bounded, flown again with the driver it names at its nominal, stay
bounded. The rotor-driven absorbers fed a measured speed (50 Hz, 10 ms late, 1 % noise)
meet the target on every axis; the estimated ones on x and φ.

One design for the three: the gains and absorber masses ``method = "optimal"`` gives the
fixed absorbers on this vehicle (``examples/quad-500g.toml`` with τ_m = 10 ms), stated, so
only the absorbers' frequency source differs. 24 runs, seed 1, per study.
"""

from __future__ import annotations

import pytest

from vdva_design.pipeline.robust import robust_study
from vdva_design.pipeline.robust_drivers import divergence_driver
from vdva_design.pipeline.robust_results import robust_markdown
from vdva_design.pipeline.robust_study import run_parameters
from vdva_design.tuning.resolve import resolve

pytestmark = pytest.mark.slow

TARGET = 30.0
RUNS = 24

#: (β0, β1, absorber mass or None): the optimal tuning of the fixed absorbers on this vehicle.
_GAINS = {"x": (12.5, 10.0, 2.0), "y": (4.591359045023897, 3.030300000007886, None),
          "z": (72.0, 24.0, 2.0), "phi": (8.510136368359998, 0.4280871105617864,
                                          0.0032121545636116283),
          "theta": (2.1120251607109926, 0.13939380000036275, None),
          "psi": (3.673087236019118, 0.24242400000063088, None)}


_REST = """
[vehicle]
mass = 0.5
inertia = [2.3e-3, 2.3e-3, 4.0e-3]
arm_length = 0.17
drag_coefficient = 0.012
motor_time_constant = 0.01
[controller]
rate = 1000.0
max_thrust = 12.0
max_torque = [0.5, 0.5, 0.2]
[tuning]
method = "paper"
[scenarios.hover-disturbed]
base = "paper-1"
disturbances = [
    {{ axis = "x", amplitude = 0.3, omega = 5.0, start = 20.0 }},
    {{ axis = "z", amplitude = 0.3, omega = 12.0, start = 20.0 }},
    {{ axis = "phi", amplitude = 0.02, omega = 60.0, start = 5.0 }},
]
[plant]
model = "rigid-body"
{sensor}
[robust]
runs = {runs}
seed = 1
scenario = "hover-disturbed"
attenuation_target = {target}
"""

#: Ω of each tuned axis, its declared ±10 % range and its harmonic of one rotor speed.
_TUNED = {"x": (5.0, 1.0), "z": (12.0, 2.4), "phi": (60.0, 12.0)}


def _config(tmp_path, source: str, sensor: str = ""):
    extra = {}
    for axis, (omega, harmonic) in _TUNED.items():
        extra[axis] = "" if source == "fixed" else (
            f', source = "{source}", omega_min = {0.9 * omega:g}, omega_max = {1.1 * omega:g}, '
            'stiffness_law = "constant-ka"' + (f", harmonic = {harmonic:g}" if source == "rotor"
                                               else ""))
    path = tmp_path / f"{source}.toml"
    axes = "".join(
        f"[axes.{a}]\nbeta0 = {b0!r}\nbeta1 = {b1!r}\nabsorbers = ["
        + ("" if m is None else f"{{ omega = {_TUNED[a][0]!r}, mass = {m!r}{extra[a]} }}") + "]\n"
        for a, (b0, b1, m) in _GAINS.items())
    path.write_text(f'name = "quad-500g-{source}"\n' + axes
                    + _REST.format(sensor=sensor, runs=RUNS, target=TARGET), encoding="utf-8")
    return resolve(path)


def _check_the_why(result):
    """Every verdict below the target names draws that, removed, restore its run; every run
    not bounded, its divergence driver at nominal, is bounded."""
    ctx = result.context
    text = robust_markdown(result)
    verdicts = result.verdicts()
    assert {v.axis for v in verdicts} == set(_TUNED)
    for v in verdicts:
        assert f"- {v.axis}: 5th percentile {v.p5:.1f} dB" in text
        if v.met:
            continue
        assert f"below the {TARGET:g} dB target" in v.line() and v.line() in text
        at = v.attribution
        culprits = at.culprits(TARGET)
        assert culprits, v.line()
        run = next(r for r in result.records if r.index == at.index)
        kept = {k: val for k, val in run.parameters.items() if k not in culprits}
        again = run_parameters(ctx, kept, run.index).axes[v.axis]
        assert again.bounded and again.attenuation_db >= TARGET, (v.axis, culprits, again)
    lost = [r for r in result.records if not r.bounded]
    if lost:
        assert f"- Not bounded on every axis: {len(lost)} of {RUNS} runs" in text
        driver = divergence_driver(ctx, result.records)
        assert driver is not None and f"They go with {driver.parameter} " in text
        if driver.parameter in lost[0].parameters:        # a plain draw: fly it at nominal
            for r in lost:
                again = run_parameters(ctx, {**r.parameters, driver.parameter: 0}, r.index)
                assert again.bounded, (r.index, driver.parameter)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("robust-adaptive")


def test_fixed_absorbers_say_why_not(tmp):
    result = robust_study(_config(tmp, "fixed"), executor="auto")
    _check_the_why(result)
    for v in result.verdicts():            # ±5 % off tune: ≈ 20 dB, and the study says so
        assert not v.met and "disturbance_omega_error" in v.attribution.culprits(TARGET)


def test_estimated_absorbers_meet_the_target_or_say_why(tmp):
    result = robust_study(_config(tmp, "estimate"), executor="auto")
    _check_the_why(result)
    verdicts = {v.axis: v for v in result.verdicts()}
    assert verdicts["x"].met and verdicts["phi"].met


def test_rotor_driven_absorbers_on_a_measured_speed_meet_the_target(tmp):
    sensor = "speed_sensor_rate = 50.0\nspeed_sensor_delay = 0.01\nspeed_sensor_noise = 0.01"
    resolved = _config(tmp, "rotor", sensor)
    result = robust_study(resolved, executor="auto")
    assert result.context.spec.omega_error == "common"        # one rotor speed
    _check_the_why(result)
    assert all(v.met for v in result.verdicts()), [v.line() for v in result.verdicts()]
    assert result.context.plant.speed_sensor().active
