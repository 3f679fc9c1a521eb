"""Absorbers whose frequency moves over a range (issue 13): the frozen proof, decay, rate bound."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla
import sympy as sp

from vdva_design.analysis.frequency_range import (
    _a,
    floquet_radius,
    lyapunov_derivative,
    range_analysis,
    scaled_design,
    triangle_schedule,
)
from vdva_design.analysis.linear_loop import loop_matrices
from vdva_design.design import AXES, Absorber, paper_design
from vdva_design.proofs.frozen_range import _positive_on, frozen_range_proof, scale_symbol


@pytest.mark.parametrize("law", ["mass", "stiffness"])
def test_the_paper_design_is_hurwitz_over_the_range_under_either_law(law):
    d = paper_design()
    for a in AXES:
        proof = frozen_range_proof(d, a, 0.3, law)
        assert proof.holds and proof.holds_for_all_positive, (a, law)
        # one absorber: Δ_3 is a positive monomial in x = λ² (β1² Ω'² k_a / M³ cleared)
        d3 = sp.Poly(next(c for c in proof.conditions if c.name == "Δ_3").polynomial, scale_symbol)
        assert len(d3.terms()) == 1 and d3.LC() > 0
        assert d3.degree() == (2 if law == "mass" else 1)
        lo, hi = proof.omega_range[0]
        assert (lo, hi) == pytest.approx((0.7 * d.axes[a].absorbers[0].omega,
                                          1.3 * d.axes[a].absorbers[0].omega))


def test_the_wrong_coupling_sign_is_refuted_over_the_range():
    proof = frozen_range_proof(paper_design(), "x", 0.3, coupling_sign=-1)
    assert not proof.holds and not proof.holds_for_all_positive


def test_positive_on_reports_the_roots_inside_the_interval():
    x = scale_symbol
    ok, roots = _positive_on(sp.Poly((x - sp.Rational(1, 4)) * (x - 4), x), sp.Rational(0), 1)
    assert not ok and roots == pytest.approx((0.5,))          # λ = √x
    assert _positive_on(sp.Poly(x**2 + 1, x), sp.Rational(0), 1) == (True, ())
    assert _positive_on(sp.Poly(-x - 1, x), sp.Rational(0), 1) == (False, ())


def _two_absorbers():
    d = paper_design()
    loop = replace(d.axes["x"], absorbers=(Absorber(5.0, 0.49), Absorber(8.0, 0.2)))
    return d.with_axes({**d.axes, "x": loop})


@pytest.mark.parametrize("law", ["mass", "stiffness"])
def test_two_absorbers_exact_verdict_agrees_with_the_eigenvalues(law):
    d = _two_absorbers()
    proof = frozen_range_proof(d, "x", 0.4, law)
    assert proof.holds
    assert max(sp.Poly(c.polynomial, scale_symbol).degree() for c in proof.conditions) >= 3
    ra = range_analysis(d, "x", 0.4, law, n_grid=41, n_margin=3)
    assert ra.worst_decay > 0.0                               # the grid agrees
    for lam in (0.6, 1.0, 1.4):
        a = loop_matrices(scaled_design(d, "x", lam, law), "x")[0]
        assert -np.linalg.eigvals(a).real.max() == pytest.approx(
            ra.decay[np.argmin(abs(ra.lambdas - lam))], rel=1e-9)


def test_scaled_design_keeps_what_the_law_says():
    d = paper_design()
    ab = d.axes["x"].absorbers[0]
    m = scaled_design(d, "x", 1.2, "mass").axes["x"].absorbers[0]
    k = scaled_design(d, "x", 1.2, "stiffness").axes["x"].absorbers[0]
    assert m.omega == k.omega == pytest.approx(6.0)
    assert m.mass == ab.mass and m.stiffness == pytest.approx(ab.stiffness * 1.44)
    assert k.stiffness == pytest.approx(ab.stiffness) and k.mass == pytest.approx(ab.mass / 1.44)
    assert scaled_design(d, "y", 1.2).axes["x"] == d.axes["x"]


def test_decay_and_margins_over_the_range():
    ra = range_analysis(paper_design(), "x", 0.3, n_margin=5)
    assert ra.lambdas[0] == pytest.approx(0.7) and ra.lambdas[-1] == pytest.approx(1.3)
    assert ra.worst_decay == pytest.approx(ra.decay.min()) and ra.worst_decay > 0.0
    assert ra.decay[100] == pytest.approx(
        -np.linalg.eigvals(loop_matrices(paper_design(), "x")[0]).real.max())   # λ = 1
    assert 0.0 < ra.phase_margin_min < 180.0 and 0.0 < ra.stability_margin_min <= 1.0


def test_lyapunov_derivative_solves_the_differentiated_equation():
    rng = np.random.default_rng(5)
    a = _a(paper_design(), "z", 1.1, "mass")
    da = rng.standard_normal(a.shape)
    p, dp = lyapunov_derivative(a, da)
    h = 1e-7
    p2 = sla.solve_continuous_lyapunov((a + h * da).T, -np.eye(a.shape[0]))
    assert np.allclose((p2 - p) / h, dp, rtol=1e-4, atol=1e-6 * np.abs(dp).max())


@pytest.mark.parametrize("axis", [pytest.param("x", marks=pytest.mark.slow), "z"])   # x: ~10 s
def test_below_the_rate_bound_v_decreases_along_the_time_varying_loop(axis):
    """The theorem's V = zᵀP(λ)z, z in the reported coordinates, decreases along a
    trajectory of ẋ = A(λ(t))x with λ a triangle at 0.9 ρ* (seeded start)."""
    d = paper_design()
    ra = range_analysis(d, axis, 0.3, n_grid=61, n_margin=2)
    rate = 0.9 * ra.rate_bound
    lam, _ = triangle_schedule(0.3, rate)
    a1 = _a(d, axis, 1.0, "mass")
    t, t_inv = np.diag(ra.scaling), np.diag(1.0 / ra.scaling)
    x = np.random.default_rng(7).standard_normal(a1.shape[0])
    dt, vs = 0.01, []
    for k in range(3000):        # 30 s: λ sweeps ≥ 0.37 of the range
        lk = float(lam(k * dt))
        z = t_inv @ x
        p = sla.solve_continuous_lyapunov((t_inv @ _a(d, axis, lk, "mass") @ t).T,
                                          -np.eye(x.size))
        vs.append(z @ p @ z)
        x = sla.expm(_a(d, axis, float(lam((k + 0.5) * dt)), "mass") * dt) @ x
    assert np.all(np.diff(vs) < 0.0)
    assert vs[-1] < 1e-2 * vs[0]


def test_floquet_radius_of_the_preset_ramp_is_below_one_and_converged():
    d = paper_design()
    r1 = floquet_radius(d, "x", 0.3, 0.2, steps=1000)
    r2 = floquet_radius(d, "x", 0.3, 0.2, steps=2000)
    assert abs(r1 - r2) < 1e-6 and r1 < 1.0
    # frozen at the worst λ the loop decays at α_min; the schedule averages α over λ
    ra = range_analysis(d, "x", 0.3, n_grid=61, n_margin=2)
    period = triangle_schedule(0.3, 0.2)[1]
    assert np.exp(-ra.decay.max() * period) < r1 < np.exp(-ra.worst_decay * period)


def test_no_common_lyapunov_function_over_the_range():
    """Switching Ω' between 0.7 Ω and 1.3 Ω every quarter period destabilises the x loop, so no
    rate-independent guarantee exists and the rate bound is necessary."""
    from vdva_design.analysis.frequency_range import switching_radius, worst_switching

    d = paper_design()
    quarter = 0.25 * 2 * np.pi / 5.0
    assert switching_radius(d, "x", 0.3, 0.7 * quarter) > 1.1
    assert switching_radius(d, "x", 0.3, 20.0) < 1e-2          # slow switching: stable
    radius, dwell = worst_switching(d, "x", 0.3, n=60)
    assert radius > 1.2 and 0.1 < dwell < 0.5


@pytest.mark.slow        # about 10 s of Floquet scans
def test_the_rate_bound_is_below_every_destabilising_triangle():
    """Cross-check of the theorem: the Floquet radius is < 1 at and below ρ* (and at the
    preset's 0.2 /s) and reaches 1 only at a rate far above ρ* (constant m_a, x axis)."""
    from vdva_design.analysis.frequency_range import critical_triangle_rate

    d = paper_design()
    ra = range_analysis(d, "x", 0.3, n_grid=61, n_margin=2)
    assert floquet_radius(d, "x", 0.3, ra.rate_bound, steps=400) < 1.0
    crit = critical_triangle_rate(d, "x", 0.3, rates=[0.2, 1.0, 2.0, 4.0], steps=400)
    assert crit is not None and 1.0 < crit <= 4.0 and crit > 50 * ra.rate_bound
    assert floquet_radius(d, "x", 0.3, crit * 1.02, steps=400) >= 0.999
