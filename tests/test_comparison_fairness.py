"""The comparison a control engineer would accept: one rule for every controller, vdva included;
the notch where flight stacks put it and where it can reject; PR tuned as vdva is; the
absorber's equivalence to a phase-compensated resonant controller; the flight stacks' banks."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest
import sympy as sp
from scipy import signal

from vdva_design.analysis.baseline_compare import VdvaAxis, linear_comparison
from vdva_design.analysis.baseline_designs import fair_crossover, tune_pid, tune_pid_notch
from vdva_design.analysis.baseline_retune import RETUNE_MS, closed_polynomials
from vdva_design.analysis.comparison_summary import (
    EQUIVALENCE,
    MEASUREMENT_NOTCH,
    headline_lines,
    verdicts,
)
from vdva_design.analysis.flight_stack_filters import (
    ardupilot_harmonic_notch,
    bank_comparison,
    betaflight_rpm_filter,
    px4_dynamic_notch,
)
from vdva_design.analysis.resonant_designs import (
    adaptive_pr_frozen,
    pr_at_vdva_poles,
    tune_pid_peak,
    tune_pr,
)
from vdva_design.design import AXES, paper_design
from vdva_design.proofs.resonant_equivalence import prove_resonant_equivalence


@functools.cache
def _rows(axis: str):
    return linear_comparison(paper_design(), axis)


def _row(axis: str, name: str):
    return next(r for r in _rows(axis) if r.name == name)


def _ef(c, M: float, w: float, tau: float = 0.0) -> complex:
    _num, q, char = closed_polynomials(c, M, tau)
    s = 1j * w
    return np.polyval(q, s) / np.polyval(char, s)


# --------------------------------------------------------------------------- the one rule

@pytest.mark.parametrize("axis", AXES)
def test_every_row_vdva_included_says_whether_it_meets_the_one_rule(axis):
    """The rule: equal base-loop crossover ωc, stable, M_s ≤ 2. Each row's verdict is read
    from its own numbers, vdva's rows too."""
    wc = fair_crossover(paper_design(), axis)
    for r in _rows(axis):
        equal = abs(r.base_crossover / wc - 1.0) <= 1e-6
        assert r.within_rule == (r.stable and r.sensitivity_peak <= RETUNE_MS and equal), r.name
        if r.retune:                     # a retuned row no longer has the equal crossover
            assert not equal and "base crossover ×" in r.rule
    assert abs(_row(axis, "vdva").base_crossover / wc - 1.0) <= 1e-9


def test_vdva_is_held_to_the_rule_it_holds_the_baselines_to():
    """Measured: the paper's x design has M_s 7.14 (issue: 6.96 without the hold) — outside."""
    x = _row("x", "vdva")
    assert not x.within_rule and x.rule.startswith("M_s 7.14 > 2")
    assert _row("phi", "vdva").within_rule and _row("theta", "vdva").within_rule
    assert "outside the rule (M_s 7.14 > 2)" in "\n".join(headline_lines(_rows("x")))


def test_the_notch_retune_is_reported_as_breaking_equal_bandwidth():
    """ψ's measurement notch flies at ×0.016 of the crossover: the table says so, not 'fair'."""
    notch = _row("psi", "pid-notch")
    assert notch.retune and 0.01 < notch.base_crossover / fair_crossover(paper_design(), "psi") < 0.02
    assert not notch.within_rule and "base crossover ×0.0156 of ωc" in notch.rule


# --------------------------------------------------------------------------- the notch

@pytest.mark.parametrize("axis", ["x", "phi", "theta"])
def test_a_measurement_notch_cannot_reject_and_its_inverse_on_the_control_path_can(axis):
    design = paper_design()
    M, w = design.vehicle.axis_inertia(axis), design.axes[axis].absorbers[0].omega
    notch = tune_pid_notch(design, axis, w)
    assert abs(_ef(notch, M, w)) == pytest.approx(1.0 / (M * w * w), rel=1e-9)   # the open plant
    # on the control output instead: the same L = P C N, the same E/F at every frequency
    pid, (nn, dn) = tune_pid(design, axis), notch.notch()
    for f in (0.5 * w, w, 2.0 * w):
        s = 1j * f
        c_out = np.polyval(pid.polynomials()[0], s) / np.polyval(pid.polynomials()[1], s) \
            * np.polyval(nn, s) / np.polyval(dn, s)
        assert abs(1.0 / (M * s * s + c_out) - _ef(notch, M, f)) <= 1e-9 * abs(_ef(notch, M, f))
    peak, pid_row = _row(axis, "pid-peak"), _row(axis, "pid")
    assert peak.within_rule and peak.attenuation_db <= pid_row.attenuation_db - 39.0
    assert abs(_ef(tune_pid_peak(design, axis, w), M, w)) < 0.02 * abs(_ef(pid, M, w))
    assert "cannot reject a force at Ω" in MEASUREMENT_NOTCH


# --------------------------------------------------------------------------- PR as vdva is tuned

@pytest.mark.parametrize("axis", AXES)
def test_pr_is_tuned_by_placement_not_pinned(axis):
    design = paper_design()
    M, w = design.vehicle.axis_inertia(axis), design.axes[axis].absorbers[0].omega
    pr, pid = tune_pr(design, axis, w), tune_pid(design, axis)
    assert not math.isclose(pr.kr, pid.ki, rel_tol=1e-3)            # not kr = ki
    poles = np.roots(closed_polynomials(pr, M, 0.0)[2])
    assert min(abs(abs(p) - w) for p in poles if p.imag > 0) < 1e-6 * w   # resonant pair at |p| = Ω
    row = _row(axis, "pr")
    assert row.stable and row.attenuation_db == -math.inf
    assert abs(row.base_crossover / fair_crossover(design, axis) - 1.0) <= 1e-6
    if axis != "psi":                     # ψ: no damping keeps M_s ≤ 2 at 1.6·10³ rad/s, 1 kHz
        assert row.sensitivity_peak <= RETUNE_MS


@pytest.mark.parametrize("axis", AXES)
def test_pr_placed_at_vdva_poles_is_vdva(axis):
    design = paper_design()
    M, loop = design.vehicle.axis_inertia(axis), design.axes[axis]
    (absorber,) = loop.absorbers
    ka = absorber.mass * absorber.omega**2
    pr = pr_at_vdva_poles(design, axis)
    assert pr.kp == pytest.approx(loop.beta0 + ka, rel=1e-8)
    assert pr.kd == pytest.approx(loop.beta1, rel=1e-8)
    assert pr.kr == pytest.approx(ka * absorber.omega, rel=1e-7)
    assert pr.phase == pytest.approx(math.pi / 2, abs=1e-8)
    for f in absorber.omega * np.geomspace(0.1, 10.0, 7):
        assert abs(_ef(pr, M, f)) == pytest.approx(abs(_ef(VdvaAxis(design, axis), M, f)), rel=1e-7)


@pytest.mark.parametrize("axis", ["x", "phi", "psi"])
def test_frequency_adaptive_pr_keeps_its_internal_model_over_the_band(axis):
    design = paper_design()
    a = adaptive_pr_frozen(design, axis, design.axes[axis].absorbers[0].omega)
    assert a.stable and a.worst_attenuation_db == -math.inf
    assert a.worst_sensitivity_peak >= _row(axis, "pr").sensitivity_peak * 0.9


# --------------------------------------------------------------------------- the equivalence proof

@pytest.mark.parametrize("axis", AXES)
def test_the_equivalence_is_proved_symbolically_and_numerically(axis):
    proof = prove_resonant_equivalence(paper_design(), axis)
    assert proof.verified and proof.key == "resonant-equivalence"
    assert "cancels to 0: yes" in proof.steps[2] and "): yes." in proof.steps[3]
    assert "not a different one" in proof.steps[4]


def test_the_equivalence_holds_with_two_absorbers_on_an_axis():
    design = paper_design()
    x = design.axes["x"]
    two = replace(x, absorbers=(x.absorbers[0], replace(x.absorbers[0], omega=10.0)))
    proof = prove_resonant_equivalence(replace(design, axes={**design.axes, "x": two}), "x")
    assert proof.verified and "for 2 absorber(s)" in proof.steps[2]


def test_the_identity_would_fail_at_another_phase():
    """The check can fail: with φ = 0 (a plain resonant term) the forms differ."""
    s, k, w = sp.symbols("s k Omega", positive=True)
    lhs = k * s**2 / (s**2 + w**2)
    for phi, holds in ((sp.pi / 2, True), (sp.Integer(0), False)):
        rhs = k + k * w * (s * sp.cos(phi) - w * sp.sin(phi)) / (s**2 + w**2)
        assert (sp.cancel(sp.together(lhs - rhs)) == 0) == holds
    assert "phase-compensated resonant term" in EQUIVALENCE and "not a different mechanism" in EQUIVALENCE


# --------------------------------------------------------------------------- flight-stack banks

def test_px4_notch_has_its_15_hz_bandwidth_and_parks_at_its_minimum():
    bank = px4_dynamic_notch(100.0, 1000.0)
    (b, a), fs = bank.sections[0], 1000.0
    w, h = signal.freqz(b, a, worN=np.linspace(50.0, 150.0, 100001), fs=fs)
    edges = w[np.abs(np.abs(h) - 1 / math.sqrt(2)) < 2e-4]
    assert edges.max() - edges.min() == pytest.approx(15.0, abs=0.05)
    parked = px4_dynamic_notch(5.0 / (2 * math.pi), fs)              # x's 0.8 Hz: parked
    assert parked.centres_hz == (25.0, 32.5, 40.0) and "parked" in parked.note
    assert px4_dynamic_notch(0.8, fs, shipped=False).centres_hz == pytest.approx((0.8, 1.6, 2.4))


def test_ardupilot_notch_has_40_db_at_each_centre_and_q_from_bandwidth_half_f():
    bank = ardupilot_harmonic_notch(100.0, 1000.0)
    assert bank.centres_hz == (100.0, 200.0)
    for (b, a), fc in zip(bank.sections, bank.centres_hz, strict=True):
        _w, h = signal.freqz(b, a, worN=[fc], fs=1000.0)
        assert 20 * math.log10(abs(h[0])) == pytest.approx(-40.0, abs=1e-6)


def test_betaflight_notch_is_the_prewarped_bilinear_notch_and_off_below_100_hz():
    fs, fc, q = 1000.0, 150.0, 5.0
    bank = betaflight_rpm_filter(fc, fs, harmonics=1, fade_hz=1e-9)
    w0 = 2 * fs * math.tan(math.pi * fc / fs)                        # prewarped
    bz, az = signal.bilinear([1.0, 0.0, w0 * w0], [1.0, w0 / q, w0 * w0], fs=fs)
    (b, a), = bank.sections
    assert np.allclose(b, bz / az[0], atol=1e-12) and np.allclose(a, az / az[0], atol=1e-12)
    assert betaflight_rpm_filter(15.9, fs).centres_hz == () and "off" in betaflight_rpm_filter(15.9, fs).note


def test_the_banks_blind_the_loop_at_omega_and_report_their_phase_at_crossover():
    design = paper_design()
    rows = bank_comparison(design, "phi", 100.0, fair_crossover(design, "phi"))
    assert {r.bank.stack for r in rows} == {"px4", "ardupilot", "betaflight"}
    for r in rows:
        lag = -math.degrees(np.angle(r.bank.response(r.crossover)))
        assert r.phase_lag_deg == pytest.approx(lag, abs=1e-9)
        if not r.bank.shipped and math.isinf(r.depth_db):           # an exact zero at Ω
            assert r.open_plant_db == pytest.approx(0.0, abs=1e-6)   # E/F = 1/(M Ω²)


# --------------------------------------------------------------------------- the headline

def test_the_headline_states_wins_ties_and_losses_from_the_numbers():
    rows = [r for a in ("x", "phi") for r in _rows(a)]
    table = verdicts(rows)
    assert table[("x", "pr", "at Ω")] == "ties"                     # both −∞
    assert table[("x", "pr", "over Ω ± 10 %")] == "loses"           # measured −16.8 vs −21.7 dB
    assert table[("x", "pid", "at Ω")] == "wins"
    assert table[("x", "pid", "M_s")] == "loses"                    # 7.14 against 1.09
    text = "\n".join(headline_lines(rows))
    assert "wins" in text and "ties" in text and "loses" in text
    n = sum(1 for w in table.values() if w == "loses")
    assert f"loses {n} of these {len(table)} comparisons" in text


def test_the_readme_summary_of_the_comparison_holds():
    """README, 'What the comparison finds': each clause from the paper design's numbers."""
    rows = [r for a in AXES for r in _rows(a)]
    table = verdicts(rows)
    for a in AXES:
        assert table[(a, "pr", "at Ω")] == "ties" and table[(a, "pr", "over Ω ± 10 %")] == "loses"
        for name in ("pid", "pid-notch", "adrc", "dob"):
            assert table[(a, name, "at Ω")] == "wins", (a, name)
    for a in ("x", "y", "z"):
        assert table[(a, "pr", "M_s")] == "loses" and table[(a, "pr", "delay margin")] == "loses"
    for a in ("x", "y"):
        assert round(_row(a, "vdva").sensitivity_peak, 2) == 7.14
