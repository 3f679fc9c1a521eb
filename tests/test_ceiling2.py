"""The N = 2 decay-rate ceiling (vdva_design.proofs.two_absorber_ceiling) against independent numerics."""

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import minimize

from vdva_design.design import ConfigError
from vdva_design.model.coefficient_map import symbolic_coefficient_map
from vdva_design.proofs.two_absorber_ceiling import prove_two_absorber_ceiling, two_absorber_ceiling

# Independent reference: SLSQP multi-start (200 seeded starts) maximising α over three
# quadratic factors with roots ≤ −α subject to Im p(jΩ1) = Im p(jΩ2) = 0 (Ω1 = 1).
SEARCH = {1.01: 0.00866025425, 1.1: 0.08660254038, 1.5: 0.43301270189, 2.0: 0.86602540378,
          7 / 3: 1.15470053838, 2.9: 1.64544826719, 3.1: 1.56871222574, 3.5: 1.44592177568,
          4.0: 1.39145305206, 6.0: 1.07350682712, 10.0: 1.02179329903, 30.0: 1.00224181287}


def _model_poly(theta, w1, w2, M):
    """Monic closed-loop polynomial from the model's own coefficient map (Eq. 17, N = 2)."""
    c0, G, th, Msym, omegas = symbolic_coefficient_map("x", 2)
    f = sp.lambdify([Msym, *omegas, *th], list(c0 + G * sp.Matrix(th)), "numpy")
    return np.concatenate(([1.0], np.asarray(f(M, w1, w2, *theta), dtype=float)))


def _rate(theta, w1, w2):
    b0, b1, k1, k2 = theta
    Q = np.polymul([1, 0, w1**2], [1, 0, w2**2])
    p = np.polyadd(np.polymul([1, b1, b0], Q), np.polymul([k1, 0, 0], [1, 0, w2**2]))
    p = np.polyadd(p, np.polymul([k2, 0, 0], [1, 0, w1**2]))
    return -np.roots(p).real.max()


def test_proof_holds_and_renders():
    proof = prove_two_absorber_ceiling()
    assert proof.holds
    assert "N = 2" in proof.to_markdown() and "✗" not in proof.to_markdown()


def test_closed_form_three_seven():
    c = two_absorber_ceiling(7.0, 3.0)
    assert c.value == pytest.approx(2 * np.sqrt(3), rel=1e-14)
    assert c.attained and c.proved


@pytest.mark.parametrize("r", sorted(SEARCH))
def test_value_matches_independent_search(r):
    for scale in (1.0, 4.5):        # gains and rates scale with the frequencies
        c = two_absorber_ceiling(scale, scale * r)
        assert c.value / scale == pytest.approx(SEARCH[r], rel=1e-2)
        # the search never beats the proved sup
        assert SEARCH[r] <= c.value / scale * (1 + 1e-6)


@pytest.mark.parametrize("w", [(3.0, 7.0), (1.0, 1.5), (2.0, 7.0), (1.0, 3.5), (1.0, 4.2),
                               (1.0, 6.0), (2.0, 20.0)])
def test_design_poles_decay_at_stated_rate(w):
    c = two_absorber_ceiling(*w)
    M = 2.3
    theta = c.theta(M)
    assert np.all(theta > 0)
    assert c.design_rate == pytest.approx(c.value * (1 - c.rel_gap), rel=1e-12)
    poles = np.roots(_model_poly(theta, *w, M))
    # multiple poles (order ≤ 5) are found by numpy to ~eps^(1/5) relative
    assert -poles.real.max() == pytest.approx(c.design_rate, rel=3e-3)
    assert np.max(np.abs(np.sort(poles.real) - np.sort(c.poles.real))) <= 3e-3 * np.max(
        np.abs(c.poles))


@pytest.mark.parametrize("w", [(3.0, 7.0), (1.0, 2.0), (1.0, 3.5), (1.0, 10.0)])
def test_no_random_design_beats_the_ceiling(w):
    rng = np.random.default_rng(12)
    c = two_absorber_ceiling(*w)
    best = 0.0
    opt = c.theta(1.0)
    for _ in range(2500):
        theta = opt * np.exp(rng.uniform(-3, 3, 4))
        best = max(best, _rate(theta, *w))
    assert best <= c.value * (1 + 1e-6)


def test_machine_independence():
    for w1, w2 in [(3.0, 7.0), (1.0, 3.5), (1.0, 10.0), (1.0, 3.0)]:
        a = two_absorber_ceiling(w1, w2).value
        b = two_absorber_ceiling(w1 * (1 + 1e-12), w2 * (1 - 1e-12)).value
        assert b == pytest.approx(a, rel=1e-9)


def test_limits_match_n1_and_coincident():
    assert two_absorber_ceiling(1.0, 1e4).value == pytest.approx(1.0, rel=1e-5)
    assert two_absorber_ceiling(1.0, 1.0001).value < 1e-3
    # the cases meet continuously at r = 3 (like a square root from above) and r = 2 + √5
    for r in (3.0, 2 + np.sqrt(5)):
        lo, hi = (two_absorber_ceiling(1.0, r * (1 + e)).value for e in (-1e-9, 1e-9))
        assert lo == pytest.approx(hi, rel=1e-4)


def test_bad_input():
    for args in [(0.0, 1.0), (2.0, 2.0), (-1.0, 3.0), (float("nan"), 1.0)]:
        with pytest.raises(ConfigError):
            two_absorber_ceiling(*args)
    with pytest.raises(ConfigError):
        two_absorber_ceiling(3.0, 7.0).theta(0.0)


def _search(r, starts, seed):
    def poly(x):
        a, p = x[0], np.array([1.0])
        for i in range(3):
            b = 2 * a + x[1 + i]
            p = np.polymul(p, [1, b, b * a - a * a + x[4 + i]])
        return p

    def cons(x):
        p = poly(x)
        return [np.polyval(p, 1j).imag, np.polyval(p, 1j * r).imag / r**6]

    rng, best = np.random.default_rng(seed), 0.0
    for _ in range(starts):
        x0 = np.concatenate([[rng.uniform(0.1, 2)],
                             rng.uniform(0, 3, 6) * r ** np.array([1, 1, 1, 2, 2, 2])
                             * rng.uniform(0, 1)])
        res = minimize(lambda x: -x[0], x0, constraints=[{"type": "eq", "fun": cons}],
                       bounds=[(1e-6, None)] + [(0, None)] * 6, method="SLSQP",
                       options={"maxiter": 500, "ftol": 1e-12})
        if res.success and max(abs(np.array(cons(res.x)))) < 1e-9:
            best = max(best, res.x[0])
    return best


@pytest.mark.slow
@pytest.mark.parametrize("r", [1.7, 2.6, 3.3, 5.0])
def test_live_search(r):
    found = _search(r, starts=30, seed=3)
    value = two_absorber_ceiling(1.0, r).value
    assert found <= value * (1 + 1e-6)
    assert found == pytest.approx(value, rel=1e-2)
