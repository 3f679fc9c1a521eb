"""Every proof of issue 2 as a test, the proofs' ability to fail, and numeric cross-checks."""

from dataclasses import replace

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import linear_sum_assignment

from vdva_design.design import AXES, Absorber, paper_design
from vdva_design.model.axis_loop import axis_loop, numeric_polynomial, numeric_state_space
from vdva_design.proofs.design_proofs import prove_design
from vdva_design.proofs.error_dynamics import (
    prove_error_polynomial,
    prove_feedback_linearisation,
    prove_internal_model,
    prove_rejection,
)
from vdva_design.proofs.routh_hurwitz import hurwitz_determinants
from vdva_design.proofs.stability import prove_hurwitz, prove_lyapunov


@pytest.fixture(scope="module")
def paper_proofs():
    return prove_design(paper_design())


@pytest.fixture(scope="module")
def flipped_proofs():
    return prove_design(paper_design(), coupling_sign=-1)


KEYS = ["feedback-linearisation", "error-polynomial", "hurwitz", "lyapunov", "rejection",
        "internal-model"]


@pytest.mark.parametrize("key", KEYS)
def test_each_proof_holds_for_the_paper_design(paper_proofs, key):
    proofs = paper_proofs.by_key(key)
    assert proofs, key
    for p in proofs:
        assert p.verified, (p.key, p.axis, p.reason)
    if key != "feedback-linearisation":
        assert sorted(p.axis for p in proofs) == sorted(AXES)


def test_feedback_linearisation_is_exact():
    assert prove_feedback_linearisation().verified


@pytest.mark.parametrize("key", ["error-polynomial", "hurwitz", "rejection"])
def test_flipped_absorber_coupling_fails(flipped_proofs, key):
    """A controller with v = … − k_a(η − e) must be caught by proofs 2, 3 and 5 on every axis."""
    proofs = flipped_proofs.by_key(key)
    assert len(proofs) == 6
    assert not any(p.verified for p in proofs)
    assert all(p.reason for p in proofs)
    assert not flipped_proofs.verified


def test_eq17_coefficients_derived_not_typed():
    """The derived quartic equals Eq. 17 term by term (a second, hand check here)."""
    loop = axis_loop("z", 1)
    g, M, s = loop.gains, loop.M, loop.s
    b0, b1, k, ma = g.beta0, g.beta1, g.ka[0], g.ma[0]
    expected = (s**4 + b1 / M * s**3 + ((b0 + k) / M + k / ma) * s**2 + b1 * k / (M * ma) * s
                + b0 * k / (M * ma))
    assert sp.simplify(loop.characteristic_polynomial() - expected) == 0


def test_hurwitz_determinants_factor_into_positive_products_n1():
    loop = axis_loop("x", 1)
    g, M = loop.gains, loop.M
    scale = M * g.ma[0]
    coeffs = [sp.cancel(c * scale) for c in
              sp.Poly(loop.characteristic_polynomial(), loop.s).all_coeffs()]
    d = [sp.factor(x) for x in hurwitz_determinants(coeffs)]
    b0, b1, k, ma = g.beta0, g.beta1, g.ka[0], g.ma[0]
    assert sp.simplify(d[1] - b1 * ma**2 * (b0 + k)) == 0
    assert sp.simplify(d[2] - b1**2 * k**2 * ma**2) == 0
    assert sp.simplify(d[3] - b0 * b1**2 * k**3 * ma**2) == 0


@pytest.mark.parametrize("n", [0, 2])
def test_proofs_hold_for_other_absorber_counts(n):
    loop = axis_loop("theta", n)
    d = paper_design()
    absorbers = tuple(Absorber(omega=w, mass=0.004 * (k + 1)) for k, w in enumerate([80.0, 35.0][:n]))
    d = d.with_axes({**d.axes, "theta": replace(d.axes["theta"], absorbers=absorbers)})
    hur = prove_hurwitz(loop, d)
    for p in (prove_error_polynomial(loop), hur, prove_lyapunov(loop, d), prove_rejection(loop, hur),
              prove_internal_model(loop)):
        assert p.verified, (p.key, p.reason)
        if n == 2:
            assert p.scope == "symbolic"


def test_degree_is_two_plus_two_n():
    for n in range(4):
        loop = axis_loop("psi", n)
        assert sp.degree(loop.characteristic_polynomial(), loop.s) == 2 + 2 * n


def test_equal_frequencies_break_lasalle():
    """With Ω1 = Ω2 the polynomial has roots ±jΩ: the undamped antiphase mode of proof 4."""
    loop = axis_loop("x", 2)
    g = loop.gains
    w = sp.Symbol("w", positive=True)
    P = sp.numer(sp.together(loop.characteristic_polynomial().subs(
        {g.ka[0]: g.ma[0] * w**2, g.ka[1]: g.ma[1] * w**2})))
    assert sp.simplify(P.subs(loop.s, sp.I * w)) == 0


def _hand_built_state_matrix(M, b0, b1, ka, ma):
    """Closed-loop state matrix typed independently of the model (test oracle).

    State (e, ė, η1, η̇1, …): M ë = −b0 e − b1 ė + Σ k_k(η_k − e); m_k η̈_k = −k_k(η_k − e).
    """
    n = len(ka)
    A = np.zeros((2 + 2 * n, 2 + 2 * n))
    A[0, 1] = 1.0
    A[1, 0] = -(b0 + sum(ka)) / M
    A[1, 1] = -b1 / M
    for k in range(n):
        A[1, 2 + 2 * k] = ka[k] / M
        A[2 + 2 * k, 3 + 2 * k] = 1.0
        A[3 + 2 * k, 2 + 2 * k] = -ka[k] / ma[k]
        A[3 + 2 * k, 0] = ka[k] / ma[k]
    return A


@pytest.mark.parametrize("n", [1, 2])
def test_numeric_roots_equal_independent_eigenvalues(n):
    """1,000 seeded random positive parameter sets: roots of the derived polynomial equal the
    eigenvalues of the hand-built state matrix, |λ − μ| ≤ 1e-6·max(1, |μ|), all Re < 0."""
    loop = axis_loop("y", n)
    g = loop.gains
    syms = [loop.M, g.beta0, g.beta1, *g.ka, *g.ma]
    coeffs = sp.lambdify(syms, sp.Poly(loop.characteristic_polynomial(), loop.s).all_coeffs(), "numpy")
    rng = np.random.default_rng(20221)
    worst = 0.0
    for _ in range(1000):
        M, b0, b1 = 10 ** rng.uniform(-1, 1, 3)
        ka = 10 ** rng.uniform(-1, 1, n)
        ma = 10 ** rng.uniform(-1, 1, n)
        roots = np.roots(np.array(coeffs(M, b0, b1, *ka, *ma), dtype=float))
        eig = np.linalg.eigvals(_hand_built_state_matrix(M, b0, b1, ka, ma))
        cost = np.abs(roots[:, None] - eig[None, :])
        r, c = linear_sum_assignment(cost)
        err = np.max(cost[r, c] / np.maximum(1.0, np.abs(eig[c])))
        worst = max(worst, err)
        assert err <= 1e-6
        assert np.all(eig.real < 0)
    assert worst < 1e-6


def test_numeric_helpers_agree_on_the_paper_design():
    d = paper_design()
    for a in AXES:
        A, _ = numeric_state_space(d, a)
        np.testing.assert_allclose(np.sort_complex(np.roots(numeric_polynomial(d, a))),
                                   np.sort_complex(np.linalg.eigvals(A)), rtol=1e-9)


@pytest.mark.slow
def test_three_absorbers_on_every_axis_still_proves():
    """N = 3 everywhere: the symbolic Hurwitz step gives way to the design's exact numbers
    (proof 3 scope "design"); everything else stays symbolic and every proof holds."""
    d = paper_design()
    axes = {}
    for a in AXES:
        loop = d.axes[a]
        w, m = loop.absorbers[0].omega, loop.absorbers[0].mass
        three = (Absorber(w, m), Absorber(1.5 * w, m / 2), Absorber(2.2 * w, m / 3))
        axes[a] = replace(loop, absorbers=three)
    result = prove_design(d.with_axes(axes))
    assert result.verified, [(p.key, p.axis, p.reason) for p in result.failures()]
    assert {p.scope for p in result.by_key("hurwitz")} == {"design"}
