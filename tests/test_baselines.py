"""The linear comparison of vdva with PID, PID + notch, PID + peak, PR, ADRC and DOB (linear part)."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from vdva_design.analysis.baseline_compare import (
    LinearResult,
    VdvaAxis,
    comparison_table,
    linear_comparison,
)
from vdva_design.analysis.baseline_designs import (
    BASELINES,
    FAIRNESS,
    fair_crossover,
    tune_adrc,
    tune_dob,
    tune_pid,
    tune_pid_notch,
)
from vdva_design.analysis.baseline_retune import fair_controllers
from vdva_design.analysis.delay_margin import delay_margin
from vdva_design.analysis.margins import loop_margins, loop_polynomials, polynomial_margins
from vdva_design.design import AXES, paper_design

#: Measured, not wished: the baselines that are NOT stable on the paper design, and why.
#: pid-notch on φ, θ, ψ: the ideal measurement notch zeroes L at Ω, far below the
#: crossover there (Ω/ωc = 0.20, 0.095, 0.019), so |L| drops through 1 twice around Ω
#: with the notch's ±90° phase swing: new crossovers with negative phase margin, for
#: every Q tried (0.5 … 30); only a finite depth ≤ 10–20 dB keeps those loops stable.
#: pr (its poles placed) and pid-peak are stable at the fair tuning on every axis.
UNSTABLE = {("pid-notch", "phi"), ("pid-notch", "theta"), ("pid-notch", "psi")}


@functools.cache
def _rows(axis: str, tau_m: float = 0.0) -> tuple[LinearResult, ...]:
    """The comparison as flown: every baseline stable (retuned where the fair one is not)."""
    return linear_comparison(paper_design(), axis, tau_m=tau_m)


@functools.cache
def _fair_rows(axis: str) -> tuple[LinearResult, ...]:
    """The fairness rule's own tunings, unstable ones included."""
    design = paper_design()
    pool = fair_controllers(design, axis, design.axes[axis].absorbers[0].omega)
    return linear_comparison(design, axis, controllers=list(pool.values()))


def _row(axis: str, name: str, tau_m: float = 0.0) -> LinearResult:
    return next(r for r in _rows(axis, tau_m) if r.name == name)


@pytest.mark.parametrize("axis", AXES)
def test_every_flown_baseline_is_stable_with_positive_margins(axis):
    for r in _rows(axis):
        assert r.stable == (r.max_real < 0.0)
        assert r.stable, r
        assert r.delay_margin > 0.0 and r.gain_margin > 1.0 and r.gain_margin_lower < 1.0, r
        assert 1.0 <= r.sensitivity_peak < 10.0, r
        # margins equal the closed loop: a stable loop has a positive delay margin
        assert math.isfinite(r.delay_margin)
        assert bool(r.retune) == ((r.name, axis) in UNSTABLE or (r.name, axis) == ("adrc", "psi"))


def test_the_fair_unstable_set_is_exactly_the_measured_one():
    measured = {(r.name, a) for a in AXES for r in _fair_rows(a) if not r.stable}
    assert measured == UNSTABLE
    for a in AXES:
        assert all(r.delay_margin == 0.0 for r in _fair_rows(a) if not r.stable)


@pytest.mark.parametrize("axis", AXES)
def test_fairness_every_base_loop_crosses_at_vdva_pd_crossover(axis):
    wc = fair_crossover(paper_design(), axis)
    assert _row(axis, "vdva-pd").crossover == pytest.approx(wc, rel=1e-9)
    for name in ("pid", "adrc", "dob"):                 # no frequency-selective term
        fair = next(r for r in _fair_rows(axis) if r.name == name)
        assert fair.crossover == pytest.approx(wc, rel=0.02), name
        assert fair.crossovers[-1] == pytest.approx(wc, rel=1e-9), name
    assert "crosses |L(jw)| = 1 at the same frequency wc" in FAIRNESS


@pytest.mark.parametrize("depth", [math.inf, 20.0, 40.0])
def test_notch_has_its_stated_depth_at_omega(depth):
    c = tune_pid_notch(paper_design(), "x", 5.0, depth_db=depth)
    num, den = c.notch()
    n = abs(np.polyval(num, 5j) / np.polyval(den, 5j))
    assert n == pytest.approx(0.0 if math.isinf(depth) else 10 ** (-depth / 20), abs=1e-12)
    far = abs(np.polyval(num, 500j) / np.polyval(den, 500j))
    assert far == pytest.approx(1.0, abs=1e-3)          # 100 Ω away: transparent
    # the −3 dB points of the ideal notch are Ω/Q apart (Ω (√(1 + 1/4Q²) ± 1/2Q))
    if math.isinf(depth):
        q = c.q
        for w in 5.0 * (math.sqrt(1 + 1 / (4 * q * q)) + np.array([-1, 1]) / (2 * q)):
            g = abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w))
            assert g == pytest.approx(1 / math.sqrt(2), rel=1e-9)


@pytest.mark.parametrize("axis", AXES)
def test_vdva_attenuates_40_db_more_than_pid_at_omega(axis):
    vdva, pid, notch = (_row(axis, n) for n in ("vdva", "pid", "pid-notch"))
    assert vdva.gain == 0.0 and vdva.attenuation_db == -math.inf     # the zeros ±jΩ
    assert vdva.attenuation_db <= pid.attenuation_db - 40.0
    assert vdva.attenuation_db <= notch.attenuation_db - 40.0
    # a measurement notch blinds the loop at Ω: |E/F(jΩ)| = 1/(M Ω²), the open plant's
    M, w = paper_design().vehicle.axis_inertia(axis), notch.omega
    assert notch.gain == pytest.approx(1.0 / (M * w * w), rel=1e-9)


def test_over_the_band_vdva_does_not_always_win():
    """Honest: over Ω ± 10 % the absorber's narrow zero is beaten where Ω ≪ ωc.

    Measured (worst attenuation vs PD over [0.9 Ω, 1.1 Ω], dB): vdva −16.8 / PID −10.5 on x;
    vdva +4.5 / PID +1.4 on φ, +10.1 / −1.9 on θ, +4.4 / −34.1 on ψ (the PID's integral
    is large at Ω = ωc/54 on ψ).
    """
    band = {a: (_row(a, "vdva").band_attenuation_db, _row(a, "pid").band_attenuation_db)
            for a in ("x", "phi", "theta", "psi")}
    assert band["x"][0] < band["x"][1] - 5.0
    for a in ("phi", "theta", "psi"):
        assert band[a][0] > band[a][1], (a, band[a])
        assert band[a][0] > 0.0                        # worse than the PD alone, beside Ω


@pytest.mark.parametrize("axis", AXES)
def test_pr_is_an_internal_model_too_so_compare_margins(axis):
    vdva, pr = (_row(axis, n) for n in ("vdva", "pr"))
    for r in (vdva, pr):
        assert r.gain == 0.0 and r.attenuation_db == -math.inf
    # with equal (infinite) attenuation at Ω the comparison is the margins': on x, y the
    # placed PR has M_s 1.002 against vdva's 7.14 and 9× the delay margin
    if axis in ("x", "y"):
        assert pr.sensitivity_peak < 1.2 < 6.0 < vdva.sensitivity_peak
        assert pr.delay_margin > 5.0 * vdva.delay_margin


def _adrc_loop(adrc, M):
    """Plant M ë = v + f and the ESO and its control law, explicit state space.

    State (e, ė, z1, z2, z3); inputs (f, r); output e.
    """
    kp, kd, l1, l2, l3 = adrc.gains()
    b0 = adrc.b0
    # v = (kp (r − z1) − kd z2 − z3)/b0
    kv = np.array([0.0, 0.0, -kp, -kd, -1.0]) / b0
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1] = kv / M
    A[2] = [l1, 0, -l1, 1, 0]
    A[3] = np.array([l2, 0, -l2, 0, 1]) + b0 * kv
    A[4] = [l3, 0, -l3, 0, 0]
    B = np.zeros((5, 2))
    B[1, 0] = 1.0 / M
    B[1, 1] = kp / b0 / M
    B[3, 1] = kp
    C = np.array([[1.0, 0, 0, 0, 0]])
    return A, B, C


@pytest.mark.parametrize("axis", ["x", "z", "phi"])
def test_adrc_equivalent_transfer_matches_the_eso_loop(axis):
    d = paper_design()
    M = d.vehicle.axis_inertia(axis)
    adrc = tune_adrc(d, axis)
    A, B, C = _adrc_loop(adrc, M)
    num, den = adrc.polynomials()
    rnum, rden = adrc.reference_polynomials()
    wc = fair_crossover(d, axis)
    for w in wc * np.geomspace(0.01, 100.0, 10):
        s = 1j * w
        G = C @ np.linalg.solve(s * np.eye(5) - A, B)
        cfb = np.polyval(num, s) / np.polyval(den, s)
        e_f = 1.0 / (M * s * s + cfb)                    # v = −C e
        e_r = (np.polyval(rnum, s) / np.polyval(rden, s)) / (M * s * s + cfb)
        assert abs(G[0, 0] - e_f) <= 1e-9 * abs(e_f)
        assert abs(G[0, 1] - e_r) <= 1e-9 * abs(e_r)
    assert np.all(np.linalg.eigvals(A).real < 0)


def test_dob_equivalent_controller_matches_its_block_diagram():
    d = paper_design()
    dob, M = tune_dob(d, "x"), d.vehicle.axis_inertia("x")
    num, den = dob.polynomials()
    for w in (0.3, 2.0, 5.0, 40.0):
        s = 1j * w
        q = 1.0 / (dob.tau * s + 1) ** dob.k
        # f̂ = Q (M s² e − v), v = −(kp + kd s) e − f̂  →  v = −C e
        v = (-(dob.kp + dob.kd * s) - q * M * s * s) / (1 - q)
        assert np.polyval(num, s) / np.polyval(den, s) == pytest.approx(-v, rel=1e-12)


@pytest.mark.parametrize("axis", AXES)
def test_vdva_rows_reproduce_the_projects_margins(axis):
    """The comparison's vdva rows are the check's loop: the model's L(s) with the controller's
    sample-and-hold T/2 as an exact delay, its delay margin what is left beyond T/2."""
    d = paper_design()
    half = 0.5 / d.controller.rate
    for design, name in ((d, "vdva"), (d.without_absorbers(), "vdva-pd")):
        m, r = polynomial_margins(loop_polynomials(design, axis), half), _row(axis, name)
        assert r.phase_margin == pytest.approx(m.phase_margin, rel=1e-6)
        assert r.sensitivity_peak == pytest.approx(m.sensitivity_peak, rel=1e-6)
        assert r.delay_margin == pytest.approx(delay_margin(loop_polynomials(design, axis))[0] - half,
                                               rel=1e-6)
        # and the model's loop without the hold has more phase: T/2 costs ω_c·T/2
        assert r.phase_margin < loop_margins(design, axis).phase_margin


def test_actuator_lag_is_in_the_loop():
    d = paper_design()
    tau = 0.01
    lagged = {r.name: r for r in _rows("x", tau)}
    assert all(r.tau_m == tau for r in lagged.values())
    dm = delay_margin(loop_polynomials(d, "x"), tau)[0]
    assert lagged["vdva"].delay_margin == pytest.approx(dm - 0.5 / d.controller.rate, rel=1e-6)
    assert lagged["pid"].phase_margin < _row("x", "pid").phase_margin
    assert lagged["vdva"].attenuation_db == -math.inf   # the internal model survives the lag


def test_results_and_table_are_deterministic():
    d = paper_design()
    a = linear_comparison(d, "phi") + linear_comparison(d, "x", controllers=["pid", "dob"])
    b = linear_comparison(d, "phi") + linear_comparison(d, "x", controllers=["pid", "dob"])
    assert a == b
    table = comparison_table(a)
    assert table == comparison_table(b)
    assert "Fairness rule: " + FAIRNESS in table
    assert table.count("| vdva |") == 2 and "| pid-peak |" in table


def test_controllers_accept_objects_and_check_inputs():
    d = paper_design()
    rows = linear_comparison(d, "z", controllers=[tune_pid(d, "z")], omega=12.0)
    assert [r.name for r in rows] == ["vdva", "vdva-pd", "pid"] and rows[0].omega == 12.0
    assert rows[0].gain > 0.0                           # not the absorber's frequency
    with pytest.raises(ValueError, match="no absorber"):
        linear_comparison(d.without_absorbers(), "x")
    assert set(BASELINES) == {r.name for r in _rows("x")} - {"vdva", "vdva-pd"}
    assert VdvaAxis(d, "x").jw_frequencies == (5.0,)
