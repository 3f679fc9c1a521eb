"""Disturbances whose frequency moves (issue 13): exact phase, validation, every mode and plant."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.design import ConfigError
from vdva_design.scenarios.moving import (
    FrequencyStep,
    Ramp,
    Sweep,
    frequency_bounds,
    frequency_segments,
    frequency_values,
    phase_values,
)
from vdva_design.scenarios.parse import get_scenario, scenario_from_dict
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Disturbance, Scenario, disturbance_values
from vdva_design.sim import closed_loop as closedloop
from vdva_design.sim.closed_loop import loop_key
from vdva_design.sim.disturbance_signals import disturbance_parameters
from vdva_design.sim.simulate import scenario_design, simulate

PROFILES = {
    "ramp-hold": Ramp(start=1.0, rate=0.2, range=0.3),
    "ramp-down": Ramp(start=1.0, rate=-0.5, range=0.25, stop=1.3),
    "ramp-bounce": Ramp(start=0.5, rate=0.2, range=0.3, bounce=True, stop=9.0),
    "step": FrequencyStep(time=2.0, final=7.0),
    "sweep": Sweep(start=1.0, stop=4.0, final=2.0),
}
OMEGA, PHASE = 5.0, 0.4


@pytest.mark.parametrize("name", PROFILES)
def test_phase_is_the_exact_integral_of_the_frequency(name):
    profile = PROFILES[name]
    t = np.linspace(0.0, 10.0, 200_001)
    theta = phase_values(profile, OMEGA, PHASE, t)
    # before the profile: the fixed signal, in absolute time
    before = t < frequency_segments(profile, OMEGA, PHASE)[0, 0]
    assert np.allclose(theta[before], OMEGA * t[before] + PHASE, rtol=0, atol=1e-12)
    # θ(t) − θ(0) = ∫ ω: the midpoint rule is exact on linear pieces, O(dt²) at a kink, and
    # a jump of ω (the step) falls on a grid point
    mid = 0.5 * (t[1:] + t[:-1])
    integral = np.concatenate([[0.0], np.cumsum(frequency_values(profile, OMEGA, mid) * np.diff(t))])
    assert np.abs(theta - theta[0] - integral).max() < 1e-6
    # continuous at every breakpoint (also where ω jumps), and dθ/dt = ω
    for tk in frequency_segments(profile, OMEGA, PHASE)[:, 0]:
        left, right = phase_values(profile, OMEGA, PHASE, [tk - 1e-9, tk])
        assert abs(right - left) < 1e-7
    assert np.allclose(np.diff(theta) / np.diff(t), frequency_values(profile, OMEGA, mid),
                       rtol=0, atol=2e-4)


def test_bounce_is_a_triangle_between_the_bounds_at_the_rate():
    profile = PROFILES["ramp-bounce"]
    t = np.linspace(0.0, 10.0, 100_001)
    w = frequency_values(profile, OMEGA, t)
    assert frequency_bounds(profile, OMEGA) == pytest.approx((0.7 * OMEGA, 1.3 * OMEGA))
    assert w.min() == pytest.approx(0.7 * OMEGA, abs=1e-9)
    assert w.max() == pytest.approx(1.3 * OMEGA, abs=1e-9)
    slope = np.diff(w) / np.diff(t)
    moving = (t[1:] > 0.5) & (t[1:] < 9.0)
    steady = np.abs(np.abs(slope[moving]) - 0.2 * OMEGA) < 1e-6
    assert steady.mean() > 0.999                     # |dω/dt| = 20 %/s of Ω between reversals
    assert np.all(slope[t[1:] > 9.0 + 1e-4] == 0.0)  # held after stop
    # up first: +30 % after 1.5 s, −30 % 3 s later
    assert frequency_values(profile, OMEGA, [2.0, 5.0]) == pytest.approx([6.5, 3.5])


@pytest.mark.parametrize(("table", "field", "text"), [
    ({"kind": "ramp", "start": 1, "rate": 0.0, "range": 0.3}, "frequency.rate", "[-10, 10]"),
    ({"kind": "ramp", "start": 1, "rate": 12, "range": 0.3}, "frequency.rate", "[-10, 10]"),
    ({"kind": "ramp", "start": 1, "rate": 0.2, "range": 1.2}, "frequency.range", "(0, 0.9]"),
    ({"kind": "ramp", "start": 1, "rate": 0.2, "range": 0.3, "bounce": True}, "frequency.stop",
     "required"),
    ({"kind": "ramp", "start": 1, "rate": 0.2, "range": 0.3, "stop": 0.5}, "frequency.stop",
     "(start = 1, ∞)"),
    ({"kind": "ramp", "start": 0, "rate": 10, "range": 0.01, "bounce": True, "stop": 30},
     "frequency.stop", "at most 256"),
    ({"kind": "ramp", "rate": 0.2, "range": 0.3}, "frequency.start", "required"),
    ({"kind": "ramp", "start": 1, "rate": 0.2, "range": 0.3, "rang": 1}, "frequency.rang",
     "unknown key"),
    ({"kind": "step", "time": 1.0, "final": -2.0}, "frequency.final", "(0, 3141.59)"),
    ({"kind": "sweep", "start": 2.0, "stop": 1.0, "final": 3.0}, "frequency.stop", "(start = 2"),
    ({"kind": "sweep", "start": 1.0, "stop": 2.0, "final": 4000.0}, "frequency.final",
     "(0, 3141.59)"),
    ({"kind": "chirp"}, "frequency.kind", "ramp, step, sweep"),
])
def test_bad_profiles_name_the_field_and_the_allowed_range(table, field, text):
    raw = {"base": "paper-1", "disturbances": [
        {"axis": "x", "amplitude": 1.0, "omega": 5.0, "frequency": table}]}
    with pytest.raises(ConfigError) as info:
        scenario_from_dict("m", raw)
    assert info.value.field == f"scenarios.m.disturbances[0].{field}"
    assert text in info.value.message


def test_a_moving_frequency_needs_a_positive_omega():
    raw = {"disturbances": [{"axis": "x", "amplitude": 1.0, "omega": 0.0,
                             "frequency": {"kind": "step", "time": 1.0, "final": 2.0}}]}
    with pytest.raises(ConfigError, match=r"disturbances\[0\]\.omega: must be > 0"):
        scenario_from_dict("m", raw)


def test_config_table_and_cli_exit_2_writing_nothing(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text('preset = "paper"\n[scenarios.drift]\nbase = "paper-1-disturbed"\n'
                    'disturbances = [{axis = "x", amplitude = 1.0, omega = 5.0, start = 20.0, '
                    'frequency = {kind = "ramp", start = 25.0, rate = 0.2, range = 0.3, '
                    'bounce = true, stop = 40.0}}]\n')
    import tomllib
    s = get_scenario("drift", tomllib.loads(good.read_text()))
    assert s.disturbances[0].frequency == Ramp(25.0, 0.2, 0.3, True, 40.0)
    bad = tmp_path / "bad.toml"
    bad.write_text(good.read_text().replace("range = 0.3", "range = 0.95"))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["simulate", str(bad), "-s", "drift", "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert "scenarios.drift.disturbances[0].frequency.range" in res.output and "(0, 0.9]" in res.output
    assert not out.exists()


def test_the_preset_ramps_the_paper_hover():
    s = get_scenario("paper-1-moving")
    base = get_scenario("paper-1-disturbed")
    assert [replace(d, frequency=None) for d in s.disturbances] == list(base.disturbances)
    for d in s.disturbances:
        assert d.frequency == Ramp(25.0, 0.2, 0.3, bounce=True, stop=45.0)
        assert frequency_bounds(d.frequency, d.omega) == pytest.approx((0.7 * d.omega, 1.3 * d.omega))
    assert s.window() == (25.0, 45.0) and s.duration == 45.0


def _short(profile_a, profile_b=None):
    dist = (Disturbance("x", 1.0, 5.0, start=0.1, frequency=profile_a),
            Disturbance("phi", 0.3, 100.0, start=0.05, phase=0.2, frequency=profile_b),
            Disturbance("z", 0.5, 20.0, start=0.1))               # a fixed one beside them
    return replace(get_scenario("paper-1"), name="short", duration=1.2, disturbances=dist,
                   metrics_window=(0.6, 1.2))


@pytest.mark.parametrize(("mode", "plant"), [("continuous", None), ("sampled", None), ("c", None),
                                             ("continuous", "rigid-body"),
                                             ("sampled", "rigid-body"), ("c", "rigid-body")])
def test_every_mode_and_plant_flies_the_exact_signal(mode, plant):
    s = _short(Sweep(0.2, 1.0, 8.0), Ramp(0.3, 2.0, 0.3, bounce=True, stop=1.1))
    if plant is not None:
        s = replace(s, plant=PlantSpec(plant))
    res = simulate(scenario_design(s), s, mode)
    want = disturbance_values(s, res.t).T
    assert np.abs(res.disturbance - want).max() <= 1e-12
    assert np.abs(want[:, 0]).max() > 0.9 and np.isfinite(res.state).all()


def test_one_compiled_loop_serves_every_profile_of_a_structure(monkeypatch):
    monkeypatch.setattr(closedloop, "_MEMO", {})
    a = _short(Ramp(0.2, 0.5, 0.3), Sweep(0.3, 1.0, 90.0))
    b = _short(Ramp(0.4, -1.0, 0.2), Sweep(0.2, 0.9, 120.0))
    d = scenario_design(a)
    assert loop_key(d, a) == loop_key(d, b)           # the same segment counts
    assert disturbance_parameters(a) != disturbance_parameters(b)
    ra, rb = simulate(d, a, "sampled"), simulate(d, b, "sampled")
    assert len(closedloop._MEMO) == 1
    for res, s in ((ra, a), (rb, b)):
        assert np.abs(res.disturbance - disturbance_values(s, res.t).T).max() <= 1e-12
    c = _short(FrequencyStep(0.5, 6.0), Sweep(0.3, 1.0, 90.0))
    assert loop_key(d, a) != loop_key(d, c)           # 2 segments, not 3


def test_before_the_profile_the_run_is_the_fixed_one():
    """Until its profile begins a moving disturbance is sin(Ω t + φ): the same run to rounding."""
    fixed = replace(get_scenario("paper-1"), name="f", duration=1.0, disturbances=(
        Disturbance("x", 1.0, 5.0, start=0.1, phase=0.3), Disturbance("psi", 0.5, 30.0, 0.1)))
    moving = replace(fixed, name="m", disturbances=tuple(
        replace(dd, frequency=FrequencyStep(5.0, 2.0 * dd.omega)) for dd in fixed.disturbances))
    d = scenario_design(fixed)
    for mode in ("continuous", "sampled"):
        a, b = simulate(d, fixed, mode), simulate(d, moving, mode)
        assert np.abs(a.disturbance - b.disturbance).max() < 1e-12
        assert np.abs(a.state - b.state).max() < 1e-9


def test_scenario_fields_keep_fixed_disturbances_unchanged():
    s = Scenario("s", disturbances=(Disturbance("x", 1.0, 5.0, 0.0, 0.2),))
    assert disturbance_parameters(s, (0.5,)) == [1.0, 5.0, 0.2, 0.0, np.cos(2.5), np.sin(2.5)]


def test_the_readme_example_is_a_valid_moving_scenario():
    import re
    import tomllib
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = next(b for b in re.findall(r"```toml\n(.*?)```", readme, re.S) if "[scenarios.drift]" in b)
    s = get_scenario("drift", tomllib.loads(block))
    assert s.disturbances[0].frequency == Ramp(25.0, 0.2, 0.3, bounce=True, stop=40.0)
