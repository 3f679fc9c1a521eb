"""The design check, cross-checked against independent computations."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

from vdva_design.analysis.check_json import design_from_json, design_json
from vdva_design.analysis.checks import check_design
from vdva_design.analysis.hurwitz_verdicts import hurwitz_verdicts
from vdva_design.analysis.linear_loop import axis_statespace, axis_transfer, loop_matrices, open_loop_transfer
from vdva_design.design import AXES, Absorber, AxisLoop, paper_design
from vdva_design.tuning.tune import tune

PAPER = paper_design()


@pytest.fixture(scope="module")
def paper_check():
    return check_design(PAPER)


@pytest.fixture(scope="module")
def optimal_check():
    return check_design(tune(PAPER, "optimal").design)


def _eq17(M, beta0, beta1, ka, ma):
    """Eq. 17 as printed in the paper (typed independently of the model)."""
    return [1.0, beta1 / M, (beta0 + ka) / M + ka / ma, beta1 * ka / (M * ma),
            beta0 * ka / (M * ma)]


def test_paper_poles_are_roots_of_eq17(paper_check):
    for axis in AXES:
        loop = PAPER.axes[axis]
        (ab,) = loop.absorbers
        M = PAPER.vehicle.axis_inertia(axis)
        roots = np.sort_complex(np.roots(_eq17(M, loop.beta0, loop.beta1, ab.stiffness, ab.mass)))
        np.testing.assert_allclose(np.sort_complex(paper_check.axes[axis].poles), roots,
                                   rtol=1e-9)
    assert paper_check.axes["x"].decay_rate == pytest.approx(0.16766, abs=1e-5)
    assert paper_check.axes["psi"].decay_rate == pytest.approx(0.05073, abs=1e-5)


def test_paper_design_passes_with_warnings(paper_check):
    assert paper_check.passed, paper_check.failures()
    warnings = paper_check.warnings()
    assert any(w.startswith("x: phase margin") for w in warnings)
    assert any("psi: slowest decay rate 0.0507" in w for w in warnings)
    assert paper_check.separation == pytest.approx(11.23, abs=0.01)


def test_optimal_design_passes_without_warnings(optimal_check):
    # the only note: the motor time constant is not stated (the paper's ideal actuators)
    notes = optimal_check.warnings()
    assert optimal_check.passed and len(notes) == 1, notes
    assert notes[0].startswith("vehicle.motor_time_constant is not stated")
    assert optimal_check.separation == pytest.approx(16.0, rel=1e-3)   # min(100, 80)/5
    for axis in AXES:
        c = optimal_check.axes[axis]
        assert c.decay_rate == pytest.approx(c.ceiling, rel=1e-2)
        assert c.damping == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("n", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_hurwitz_symbolic_agrees_with_numeric_roots_on_10000_designs(n):
    rng = np.random.default_rng(2022 + n)
    K = 10_000
    # log-uniform magnitudes over nine decades (tiny to large) with ~15 % negative entries
    mags = 10.0 ** rng.uniform(-6, 3, size=(K, 2 + 2 * n))
    signs = np.where(rng.random((K, 2 + 2 * n)) < 0.15, -1.0, 1.0)
    gains = mags * signs
    inertia = 10.0 ** rng.uniform(-2, 0.5, size=K)
    symbolic, numeric = hurwitz_verdicts("x", n, gains, inertia)
    assert symbolic.shape == (K,)
    assert 0.15 < symbolic.mean() < 0.85             # both verdicts well represented
    np.testing.assert_array_equal(symbolic, numeric)


def test_unstable_design_fails_and_says_why():
    bad = PAPER.with_axes({**PAPER.axes, "z": AxisLoop(100.0, 10.0, (Absorber(20.0, -0.49),))})
    check = check_design(bad)
    assert not check.passed
    z = check.axes["z"]
    assert not z.hurwitz_symbolic and not z.hurwitz_numeric and z.hurwitz_agree
    assert any(f.startswith("z: not Hurwitz") for f in check.failures())
    assert any(f.startswith("z: unstable pole") for f in check.failures())
    out = design_json(bad, check)
    assert out["passed"] is False
    json.dumps(out, allow_nan=False)


def test_sampled_loop_matches_independent_discretisation():
    design = tune(PAPER, "optimal").design
    for axis in ("x", "phi"):
        _A, _B, C = loop_matrices(design, axis)
        T = 1.0 / design.controller.rate
        M = design.vehicle.axis_inertia(axis)
        # independent route: hybrid system [plant (e, ė) | absorber (η, η̇) | held e, held v]
        ab = design.axes[axis].absorbers[0]
        w2 = ab.omega**2
        Ac = np.zeros((6, 6))
        Ac[0, 1] = 1.0
        Ac[1, 5] = 1.0 / M            # ë = v_held / M
        Ac[2, 3] = 1.0
        Ac[3, 2] = -w2
        Ac[3, 4] = w2                 # η̈ = −Ω² (η − e_held)
        E = expm(Ac * T)
        K = C[1]                       # v = K·(e, ė, η, η̇)
        S = np.zeros((6, 4))
        S[:4, :4] = np.eye(4)
        S[4, 0] = 1.0                  # held e = e_k
        S[5, :] = K                    # held v = v_k
        Phi = (E @ S)[:4, :]
        radius = float(np.max(np.abs(np.linalg.eigvals(Phi))))
        assert check_design(design).axes[axis].sampled_radius == pytest.approx(radius, rel=1e-12)


def test_sampled_loop_unstable_at_a_slow_rate():
    slow = PAPER.with_axes(PAPER.axes)
    slow = type(slow)(name="slow", vehicle=slow.vehicle, axes=slow.axes,
                      controller=type(slow.controller)(rate=40.0), tuning="paper")
    check = check_design(slow)
    theta = check.axes["theta"]
    assert theta.hurwitz_numeric and not theta.sampled_stable and theta.sampled_radius > 1
    assert any("theta: sampled loop unstable" in f for f in check.failures())
    assert not check.passed


def test_rejection_depth_and_band(paper_check, optimal_check):
    for chk in (paper_check, optimal_check):
        for axis in AXES:
            c = chk.axes[axis]
            (w,) = c.omegas
            assert c.rejection_db[0] >= 200.0          # an exact notch, numerically
            (lo, hi), = c.band_20db
            assert lo < w < hi
            G = axis_transfer(chk.design, axis)
            G_pd = axis_transfer(chk.design.without_absorbers(), axis)
            for edge in (lo, hi):                      # edges sit at 20 dB attenuation
                att = 20 * math.log10(abs(G_pd(1j * edge)) / abs(G(1j * edge)))
                assert att == pytest.approx(20.0, abs=1e-6)
    # the paper's weak absorber tolerates more mistuning on x than the fast optimal one
    p_lo, p_hi = paper_check.axes["x"].band_20db[0]
    o_lo, o_hi = optimal_check.axes["x"].band_20db[0]
    assert p_hi - p_lo == pytest.approx(0.876, abs=1e-3)
    assert o_hi - o_lo == pytest.approx(0.501, abs=1e-3)


def test_margins_match_a_direct_frequency_sweep(paper_check):
    """The check's margins are the vehicle's loop: the model's L with the hold's e^{−jωT/2}
    (the paper states no motor lag), swept directly here."""
    half = 0.5 / PAPER.controller.rate
    L = open_loop_transfer(PAPER, "x")
    w = np.geomspace(0.1, 1e3, 200_001)
    resp = L(1j * w) * np.exp(-1j * w * half)
    k = int(np.argmin(np.abs(np.abs(resp) - 1.0)))
    pm = 180.0 + math.degrees(np.angle(resp[k]))
    m = paper_check.axes["x"].margins
    assert m.delay == half
    assert m.phase_margin == pytest.approx(pm, abs=0.05)
    assert m.crossover == pytest.approx(w[k], rel=1e-3)
    assert m.stability_margin == pytest.approx(float(np.min(np.abs(1 + resp))), rel=1e-4)
    # the delay turns the phase through −180° at high frequency: a finite upper gain margin,
    # and L·e^{−jωT/2} is real and negative at every reported phase crossover
    assert 1.0 < m.gain_margin < math.inf and 0.0 < m.gain_margin_lower < 1.0
    for x in m.phase_crossovers[:5]:
        v = complex(L(1j * x) * np.exp(-1j * x * half))
        assert abs(v.imag) <= 1e-9 * abs(v) and v.real < 0


def test_lti_exports_agree():
    for axis in ("x", "theta"):
        ss = axis_statespace(PAPER, axis)
        tf = axis_transfer(PAPER, axis)
        s_pts = 1j * np.array([0.3, 2.0, 7.0, 40.0])
        np.testing.assert_allclose(ss(s_pts)[0, 0], tf(s_pts), rtol=1e-9)
        assert abs(tf(1j * PAPER.axes[axis].absorbers[0].omega)) < 1e-12
        # closing L(s) with unit feedback gives the same poles
        closed = ct.feedback(open_loop_transfer(PAPER, axis), 1)
        np.testing.assert_allclose(np.sort_complex(closed.poles()),
                                   np.sort_complex(np.linalg.eigvals(ss.A)), rtol=1e-7)


def test_design_json_schema(optimal_check):
    out = design_json(optimal_check.design, optimal_check)
    text = json.dumps(out, allow_nan=False)
    back = json.loads(text)
    assert back["passed"] is True and back["failures"] == []
    for axis in AXES:
        a = back["axes"][axis]
        assert {"beta0", "beta1", "absorbers", "poles"} <= set(a)
        (ab,) = a["absorbers"]
        assert set(ab) == {"omega", "mass", "stiffness"}
        assert ab["stiffness"] == pytest.approx(ab["mass"] * ab["omega"] ** 2)
        assert all(len(p) == 2 for p in a["poles"]) and len(a["poles"]) == 4
        m = a["margins"]                                   # the vehicle's loop: the hold's T/2
        assert m["delay"] == 0.5 / optimal_check.rate and m["gain_margin"] > 1.0
        assert m["phase_margin_deg"] == optimal_check.axes[axis].margins.phase_margin
        assert set(m["disk"]) == {"alpha", "gain_lower", "gain_upper", "phase_deg", "frequency",
                                  "stable"}
        assert m["disk"]["stable"] is True and 0.0 < m["disk"]["alpha"] <= 2.0
        assert a["ceiling_proved"] is True and a["ceiling"] == ab["omega"]
    assert design_from_json(back) == optimal_check.design          # scripts can read it back


def _with_tau(design, tau_m):
    return replace(design, vehicle=replace(design.vehicle, motor_time_constant=tau_m))


def test_paper_design_fails_a_5ms_motor_on_the_attitude_axes(paper_check):
    # robustness.py: alone, the paper's φ tolerates 4.32 ms and θ 2.07 ms; in the vehicle's hover
    # loop (x, y through them, φ and θ mixed by the yaw to 0.5 rad under the paper's attitude
    # law) both 0.881 ms at the check's factor 0.93; ψ 4.92 ms (± 0.01 ms)
    assert paper_check.axes["phi"].tau_limit == pytest.approx(0.881e-3, abs=1e-5)
    assert paper_check.axes["theta"].tau_limit == pytest.approx(0.881e-3, abs=1e-5)
    assert paper_check.axes["psi"].tau_limit == pytest.approx(4.92e-3, abs=1e-5)
    chk = check_design(_with_tau(paper_design(), 0.005))
    assert not chk.passed
    lag = [f for f in chk.failures() if "unstable with the motor lag" in f]
    assert [f.split(":")[0] for f in lag] == ["phi", "theta", "psi"]
    assert "τ_m = 5 ms" in lag[0] and "up to 0.881 ms" in lag[0] and "hover loop" in lag[0]
    assert "PD baseline" in lag[0] and "sample-and-hold" in lag[0]
    assert all(chk.axes[a].lag_covered for a in ("x", "y", "z"))
    # the margins are of that loop too: it has none left on the same three axes
    named = "no stability margin with the motor lag τ_m = 5 ms and the hold's T/2 = 0.5 ms"
    margin = [f for f in chk.failures() if named in f]
    assert [f.split(":")[0] for f in margin] == ["phi", "theta", "psi"]
    assert all(chk.axes[a].margins.phase_margin < 0 and not chk.axes[a].disk.stable
               for a in ("phi", "theta", "psi"))
    assert len(chk.failures()) == 6                          # nothing else changes


def test_paper_design_passes_without_a_motor_time_constant_with_a_note(paper_check):
    assert paper_check.passed
    note = paper_check.warnings()[-1]
    assert note.startswith("vehicle.motor_time_constant is not stated")
    assert "phi" in note and "0.881 ms" in note            # the weakest axis (φ, θ tie: the first)
    assert paper_check.weakest_axis == "phi"


def test_a_covered_motor_lag_near_the_limit_is_a_note_not_a_failure():
    chk = check_design(_with_tau(paper_design(), 0.0008))   # φ, θ: 0.881 ms < 1.25 × 0.8 ms
    assert chk.passed
    assert any(w.startswith("phi: largest tolerated motor time constant 0.881 ms") for w in chk.warnings())
    assert not any("not stated" in w for w in chk.warnings())


def test_design_json_carries_the_robustness_numbers(paper_check):
    data = design_json(paper_design(), paper_check)
    rob = data["axes"]["phi"]["robustness"]
    assert rob["tau_limit"] == pytest.approx(paper_check.axes["phi"].tau_limit, rel=1e-12)
    assert rob["delay_margin_left"] == pytest.approx(rob["delay_margin"] - 5e-4, rel=1e-9)
    assert rob["motor_time_constant"] == 0.0 and rob["covered"] is True
    assert set(rob) == {"motor_time_constant", "delay_margin", "delay_margin_left",
                        "delay_margin_pd", "tau_limit", "tau_limit_pd", "covered"}
    assert json.loads(json.dumps(data)) == data
    assert design_from_json(data) == paper_design()
    d5 = _with_tau(paper_design(), 0.005)
    back = design_from_json(design_json(d5, check_design(d5)))
    assert back.vehicle.motor_time_constant == 0.005
