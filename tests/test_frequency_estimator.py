"""The SOGI-FLL frequency estimator (issue 13): exact SOGI map, lock from 30 %, hold and flag.

The estimator is :func:`sogi_fll_step` (the law the generated C runs) evaluated by
:func:`estimate`; that the controller step's estimator is the same function is in
tests/test_estimated_absorbers.py."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla

from vdva_design.design import ConfigError
from vdva_design.model.frequency_estimator import (
    ESTIMATOR_STATE,
    SogiFll,
    estimate,
    fll_inputs,
    lock_readout,
    sogi_advance,
    sogi_fll_function,
)
from vdva_design.model.small_angle import AngleSpan

T = 1e-3
#: (Ω rad/s, Γ 1/s, the lock time the tests hold it to, s): the paper's ψ, φ and x frequencies.
CASES = [(30.0, 5.0, 1.5), (100.0, 10.0, 1.5), (5.0, 1.0, 4.0)]


@pytest.mark.parametrize("k", [0.16, math.sqrt(2.0), 1.9])
@pytest.mark.parametrize("tau", [1e-3, 0.13, 1.5])
def test_the_sogi_map_is_the_exact_solution_for_a_linear_input(k, tau):
    m = np.array([[-k, -1.0], [1.0, 0.0]])
    # augmented system [x; v; dv]: v̇ = dv/τ, the input ramp from v_k by (v_k − v_{k−1}) over τ
    aug = np.zeros((4, 4))
    aug[:2, :2], aug[:2, 2], aug[2, 3] = m, [k, 0.0], 1.0 / tau
    x0, vk, dv = np.array([0.3, -0.2]), 0.7, -0.25
    want = (sla.expm(aug * tau) @ np.array([*x0, vk, dv]))[:2]
    got = sogi_advance(k, tau, tuple(x0), vk, vk - dv, AngleSpan(tau_max=tau))
    assert np.allclose(np.array(got, dtype=float), want, rtol=0.0, atol=1e-14)


@pytest.mark.parametrize(("omega", "gain", "bound"), CASES)
@pytest.mark.parametrize("start", [0.7, 1.3])
def test_locks_from_a_30_percent_error_within_the_stated_time(omega, gain, bound, start):
    est = SogiFll(period=T, gain=gain, omega_min=0.5 * omega, omega_max=1.5 * omega)
    t = np.arange(0.0, 3.0 * bound, T)
    noise = 0.05 * 0.02 * np.random.default_rng(3).standard_normal(t.size)   # 5 % of A
    run = estimate(est, 0.02 * np.sin(omega * t + 0.4) + noise, omega0=start * omega)
    lock = run.lock_time(T)
    assert lock is not None and lock <= bound
    after = t >= lock
    assert np.abs(run.omega[after] - omega).max() < 0.02 * omega        # locked means within 2 %
    assert abs(run.omega[-1] - omega) < 2e-3 * omega
    assert not run.holding[after].any()


def test_holds_and_flags_when_the_signal_vanishes_then_relocks():
    omega = 30.0
    est = SogiFll(period=T, gain=5.0, omega_min=15.0, omega_max=45.0)
    t = np.arange(0.0, 9.0, T)
    sig = np.where(t < 3.0, 0.02 * np.sin(omega * t), 0.0)
    sig = np.where(t >= 6.0, 0.02 * np.sin(36.0 * t), sig)       # back, 20 % higher
    run = estimate(est, sig, omega0=21.0)
    at_loss = run.omega[int(3.0 / T) - 1]
    assert abs(at_loss - omega) < 1e-3 * omega and run.locked[int(3.0 / T) - 1]
    gone = (t > 3.5) & (t < 6.0)
    assert run.holding[gone].all() and not run.locked[gone].any()       # flagged
    assert np.abs(run.omega[(t >= 3.0) & (t < 6.0)] - at_loss).max() < 1e-3 * omega   # held
    lock = run.lock_time(T)
    assert lock is not None and 6.0 < lock < 7.5 and abs(run.omega[-1] - 36.0) < 0.1


def test_the_estimate_stays_inside_its_clamp():
    est = SogiFll(period=T, gain=5.0, omega_min=25.0, omega_max=35.0)
    t = np.arange(0.0, 3.0, T)
    run = estimate(est, np.sin(50.0 * t), omega0=30.0)                   # out of range
    assert run.omega.min() >= 25.0 and run.omega.max() <= 35.0
    assert run.omega[-1] == 35.0 and not run.locked[-1]


def test_the_state_at_rest_is_clamped_and_holding():
    est = SogiFll(period=T, gain=5.0, omega_min=25.0, omega_max=35.0)
    omega, locked, holding = lock_readout(est, 100.0, np.zeros(len(ESTIMATOR_STATE)))
    assert omega[0] == 35.0 and holding[0] and not locked[0]
    run = estimate(est, np.zeros(3), omega0=100.0)
    assert np.all(run.omega == 35.0) and run.holding.all()               # no signal: held
    assert not run.state[:, :2].any() and np.isfinite(run.state).all()


def test_the_fll_step_is_finite_without_a_signal():
    """At rest (amplitude and power 0) the FLL's rate and the normalised error, whose branch
    is not taken, divide by the amplitude_min floor: every output finite, the estimate held."""
    est = SogiFll(period=T, gain=5.0, omega_min=25.0, omega_max=35.0)
    rest = np.zeros(len(ESTIMATOR_STATE))
    out = [np.array(a).ravel() for a in sogi_fll_function()(rest, 0.0, fll_inputs(est, 30.0))]
    assert all(np.isfinite(a).all() for a in out)
    assert out[1][0] == 30.0 and out[2][0] == 1.0 and out[3][0] == 1.0  # held, not locked


@pytest.mark.parametrize(("field", "value", "text"), [
    ("k", 2.0, "2"),
    ("gain", 50.0, "10.6066"),                     # the bound k·omega_min/2
    ("lock_threshold", 1.0, "1"),
    ("lock_time", 1e-4, "0.001"),                  # the period
    ("loss_ratio", 0.0, "0"),
    ("amplitude_min", float("nan"), "nan"),
])
def test_bad_settings_name_the_field_and_the_range(field, value, text):
    """The settings go through the config's validator (validation.validate_estimator_settings)."""
    est = replace(SogiFll(period=T, gain=5.0, omega_min=15.0, omega_max=45.0), **{field: value})
    with pytest.raises(ConfigError) as info:
        estimate(est, np.zeros(3), omega0=30.0)
    assert info.value.field == f"estimator.{field}" and text in info.value.message


def test_follows_the_preset_ramp_locked():
    """±20 %/s over ±30 % (the paper-1-moving profile) at 30 rad/s: tracked, not taken as a loss."""
    from vdva_design.scenarios.moving import Ramp, frequency_values, phase_values

    profile = Ramp(start=2.0, rate=0.2, range=0.3, bounce=True, stop=20.0)
    t = np.arange(0.0, 20.0, T)
    est = SogiFll(period=T, gain=10.0, omega_min=15.0, omega_max=45.0)
    run = estimate(est, 0.02 * np.sin(phase_values(profile, 30.0, 0.0, t)), omega0=30.0)
    w = frequency_values(profile, 30.0, t)
    late = t > 3.0
    assert np.abs(run.omega[late] - w[late]).max() < 0.05 * 30.0     # lag ≈ rate/Γ = 0.6 rad/s
    assert run.locked[late].mean() > 0.9 and not run.holding[late].any()
