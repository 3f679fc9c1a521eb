"""Attenuation during a frequency change (issue 13): the demodulation and metrics.json."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from vdva_design.pipeline import scenario_run
from vdva_design.pipeline.scenario_run import metrics_json, run_scenario, write_run
from vdva_design.scenarios.moving import FrequencyStep, Ramp, phase_values
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.scenario import Disturbance
from vdva_design.sim.metrics import compute_metrics
from vdva_design.sim.moving_metrics import WINDOW_PERIODS, demodulated_amplitude, moving_metrics
from vdva_design.sim.simulate import scenario_design, simulate
from vdva_design.tuning.resolve import resolve_scenario


def test_demodulation_follows_the_phase_and_rejects_the_rest():
    """A chirp of slowly varying amplitude, a drift and an unrelated tone: E(t) is the chirp's."""
    rng = np.random.default_rng(13)
    t = np.arange(0.0, 30.0, 1e-3)
    profile = Ramp(2.0, 0.2, 0.3, bounce=True, stop=28.0)
    theta = phase_values(profile, 5.0, 0.0, t)
    amp = 0.02 * (1.0 + 0.3 * np.sin(0.2 * t))
    e = amp * np.sin(theta + 0.7) + 0.3 + 0.01 * t + 0.005 * np.sin(80.0 * t)
    e += 1e-4 * rng.standard_normal(t.size)
    got = demodulated_amplitude(t, e, theta, 3 * 2 * np.pi / 5.0)
    ok = np.isfinite(got)
    assert ok.sum() > 0.85 * t.size and not ok[:1000].any()      # NaN where the window is cut
    assert np.abs(got[ok] - amp[ok]).max() < 0.05 * 0.02          # within 5 % of the amplitude
    # a tone outside the range is rejected (the 80 rad/s one above); one at 1.6 Ω too
    far = demodulated_amplitude(t, 0.02 * np.sin(8.0 * t), theta, 3 * 2 * np.pi / 5.0)
    assert np.nanmedian(far) < 0.25 * 0.02



#: The flight's tones beside a rejected disturbance (paper-1-moving, rotor-driven absorbers),
#: as (ratio to the disturbance's phase, amplitude over the absorbers-off component's):
#: φ on either plant (the attitude loop tracking the x/y loop's command at 5, 15, 25 rad/s
#: against 100 rad/s) and ψ on the rigid body (φ·θ products at 10 and 20 rad/s against 30).
_FLIGHT_TONES = {"phi": (100.0, ((1 / 20, 1.0), (3 / 20, 0.15), (5 / 20, 0.26))),
                 "psi": (30.0, ((1 / 3, 0.38), (2 / 3, 0.14)))}


@pytest.mark.parametrize("axis", sorted(_FLIGHT_TONES))
def test_a_rejected_component_is_not_buried_by_the_rest_of_the_error(axis):
    """The disturbance's component 30 dB below its absorbers-off level, beside the tones the
    flight's error carries that move with the ramp at a fixed ratio to it: the attenuation
    read is not under-read past the acceptance (≥ 24 dB on ψ, within 2 dB on φ). A flat
    three-period window read 19 dB on φ and 15 dB on ψ here, as it read 14–20 dB on the flight
    for a disturbance rejected by 67 dB (the run minus the same run without it)."""
    omega, tones = _FLIGHT_TONES[axis]
    t = np.arange(0.0, 20.0, 1e-3)
    theta = phase_values(Ramp(2.0, 0.2, 0.3, bounce=True, stop=18.0), omega, 0.0, t)
    e = 10 ** (-30 / 20) * np.sin(theta + 0.4) + 0.01
    for k, (ratio, amp) in enumerate(tones):
        e += amp * np.sin(ratio * theta + k)
    got = demodulated_amplitude(t, e, theta, WINDOW_PERIODS * 2 * np.pi / omega)
    ok = np.isfinite(got)
    assert ok.sum() > 0.85 * t.size
    read = -20 * np.log10(got[ok])                      # dB against the off component's 1
    assert read.min() > (28.0 if axis == "phi" else 24.0)
    if axis == "phi":
        assert read.max() < 32.0

def _step_scenario():
    base = replace(get_scenario("paper-1"), name="st", duration=20.0, metrics_window=(12.0, 20.0))
    moving = replace(base, disturbances=(
        Disturbance("x", 1.0, 5.0, 0.1, frequency=FrequencyStep(0.5, 5.5)),))
    fixed = replace(base, disturbances=(Disturbance("x", 1.0, 5.5, 0.1),))
    return moving, fixed


def test_after_a_step_the_attenuation_is_the_fixed_frequency_one():
    """Settled after a step 5 → 5.5 rad/s, the demodulated attenuation is the harmonic fit's of a
    disturbance fixed at 5.5 rad/s (two independent estimates of the same number)."""
    moving, fixed = _step_scenario()
    d = scenario_design(moving)
    m = moving_metrics(simulate(d, moving), simulate(d, replace(moving, absorbers=False)))
    assert [(x.axis, x.index) for x in m] == [("x", 0)]
    want = compute_metrics(simulate(d, fixed), baseline=simulate(d, replace(fixed, absorbers=False)))
    got = m[0].summary()
    assert got["attenuation_db_median"] == pytest.approx(want.attenuation("x"), abs=0.5)
    assert np.allclose(m[0].omega, 5.5) and m[0].t.min() >= 12.0 + 0.5 * m[0].window - 1e-9
    assert np.allclose(m[0].attenuation_db, 20 * np.log10(m[0].baseline_amplitude / m[0].amplitude))


def test_metrics_json_has_moving_only_for_moving_scenarios(tmp_path):
    moving, fixed = _step_scenario()
    moving, fixed = replace(moving, duration=12.5, metrics_window=(3.0, 12.5)), replace(
        fixed, duration=12.5, metrics_window=(3.0, 12.5))
    resolved = resolve_scenario(moving)
    out = run_scenario(resolved, moving, failures=[])
    data = metrics_json(out)
    (entry,) = data["moving"]
    assert entry["axis"] == "x" and entry["disturbance"] == 0
    assert entry["omega_range_rad_s"] == [5.0, 5.5] and entry["window_periods"] == WINDOW_PERIODS
    assert 0.0 <= entry["fraction_below_6_db"] <= 1.0 and entry["attenuation_db_min"] is not None
    series = entry["series"]
    # [3 + W/2, 12.5 − W/2] = [6.8, 8.7] s, W = 6 periods of 5 rad/s
    assert len(series["t_s"]) == len(series["attenuation_db"]) == 8
    assert np.allclose(np.diff(series["t_s"]), 0.25)
    for key in (*data, *entry):             # documented in the metrics.json schema
        assert f"``{key}``" in scenario_run.__doc__ or f"``{key}." in scenario_run.__doc__, key
    write_run(out, tmp_path / "m")
    assert json.loads((tmp_path / "m" / "metrics.json").read_text())["moving"][0]["axis"] == "x"
    assert "moving" not in metrics_json(run_scenario(resolved, fixed, failures=[]))


def test_cli_reports_the_change_not_the_nominal_frequency(tmp_path):
    from click.testing import CliRunner

    from vdva_design.cli import main

    cfg = tmp_path / "c.toml"
    cfg.write_text('preset = "paper"\n[scenarios.st]\nbase = "paper-1"\nduration = 12.0\n'
                   'metrics_window = [3.0, 12.0]\ndisturbances = [{axis = "x", amplitude = 1.0, '
                   'omega = 5.0, start = 0.1, frequency = {kind = "step", time = 0.5, final = 5.5}}, '
                   '{axis = "phi", amplitude = 0.3, omega = 100.0, start = 0.1}]\n')
    res = CliRunner().invoke(main, ["simulate", str(cfg), "-s", "st", "--no-plots",
                                    "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    assert "x      during the change (ω 5–5.5 rad/s)" in res.output
    assert "x      attenuation" not in res.output and "phi    attenuation" in res.output
