"""The estimator adapts only on evidence of a tone (issue 24): a burst a few cycles long and
below the gate amplitude leaves ω' where it was; a tone above the gate, or lasting, is followed.

On main the paper-1-moving hover manoeuvre put a 0.0107 N burst at about 4 rad/s into x's
observer at 7 s and the estimate went to its −30 % clamp, where it stayed until the
disturbance started at 20 s."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vdva_design.design import AXES, paper_design
from vdva_design.model.discrete_controller import state_names
from vdva_design.model.estimator_defaults import absorber_estimator
from vdva_design.model.frequency_estimator import (
    ESTIMATOR_STATE,
    GATE_RATIO,
    SogiFll,
    estimate,
    lock_readout,
)
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.simulate import simulate

T = 1e-3


def _est():
    """x of the paper's vehicle: 5 rad/s ± 30 %, the defaults (Γ 2.47 1/s, k = √2)."""
    return SogiFll(period=T, gain=0.5 * math.sqrt(2.0) * 3.5, omega_min=3.5, omega_max=6.5)


def _burst(t, amplitude, omega, cycles, start=1.0):
    """``cycles`` cycles of a Hann-windowed tone from ``start`` s."""
    span = 2.0 * math.pi * cycles / omega
    inside = (t >= start) & (t < start + span)
    window = np.where(inside, np.sin(math.pi * (t - start) / span) ** 2, 0.0)
    return amplitude * window * np.sin(omega * (t - start))


def test_a_short_burst_below_the_gate_leaves_the_estimate():
    est = _est()
    t = np.arange(0.0, 8.0, T)
    # the manoeuvre's burst: 10 × amplitude_min, 4 rad/s, 2.5 cycles
    run = estimate(est, _burst(t, 10.0 * est.amplitude_min, 4.0, 2.5), omega0=5.0)
    assert np.abs(run.omega - 5.0).max() < 1e-12 and run.holding.all()
    assert run.amplitude.max() > 2.0 * est.amplitude_min          # it was seen, not taken


def test_a_tone_above_the_gate_is_followed_at_once():
    est = _est()
    t = np.arange(0.0, 6.0, T)
    run = estimate(est, 2.0 * GATE_RATIO * est.amplitude_min * np.sin(4.0 * t), omega0=5.0)
    assert run.lock_time(T) is not None and run.lock_time(T) < 4.0
    assert abs(run.omega[-1] - 4.0) < 0.01
    assert not run.holding[int(1.0 / T):].any()


def test_a_small_tone_is_followed_once_it_has_lasted_the_gate():
    est = _est()
    t = np.arange(0.0, 16.0, T)
    run = estimate(est, 5.0 * est.amplitude_min * np.sin(4.0 * t), omega0=5.0)
    gate = est.gate_periods * 2.0 * math.pi / 5.0                 # s, at ω' = 5 rad/s
    before = t < 0.9 * gate
    assert np.abs(run.omega[before] - 5.0).max() < 1e-12           # not yet evidence
    assert abs(run.omega[-1] - 4.0) < 0.01 and run.locked[-1]


def test_the_gate_restarts_when_the_force_vanishes():
    est = _est()
    t = np.arange(0.0, 12.0, T)
    # two bursts of 0.6 × the gate each, 0.5 s of nothing between: never five periods at once
    one = _burst(t, 10.0 * est.amplitude_min, 4.0, 2.5, start=0.5)
    two = _burst(t, 10.0 * est.amplitude_min, 4.0, 2.5, start=5.0)
    run = estimate(est, one + two, omega0=5.0)
    assert np.abs(run.omega - 5.0).max() < 1e-12
    assert (run.state[:, ESTIMATOR_STATE.index("fllevidence")] == 0.0).any()


@pytest.mark.slow
def test_paper_1_moving_estimates_stay_at_nominal_until_their_disturbance():
    """Every axis estimated ±30 %: within 2 % of nominal before its own disturbance starts."""
    d = paper_design()
    d = d.with_axes({a: replace(d.axes[a], absorbers=tuple(
        replace(ab, source="estimate", omega_min=0.7 * ab.omega, omega_max=1.3 * ab.omega)
        for ab in d.axes[a].absorbers)) for a in AXES})
    s = get_scenario("paper-1-moving")
    s = replace(s, duration=21.0, metrics_window=(0.0, 21.0))
    run = simulate(d, s, "sampled")
    names = state_names(d)
    starts = {dist.axis: dist.start for dist in s.disturbances}
    for axis, k, ab in d.estimated_absorbers():
        st = run.controller_state[:, [names.index(f"{n}_{axis}_{k}") for n in ESTIMATOR_STATE]]
        omega, _, _ = lock_readout(absorber_estimator(ab, T), ab.omega, st)
        before = run.t < starts[axis]
        assert np.abs(omega[before] / ab.omega - 1.0).max() <= 0.02, axis
