r"""Proof that the frozen-frequency loop is Hurwitz for every absorber frequency in a range.

An absorber whose frequency moves (issue 13) is analysed *frozen*: Ω_k' = λ Ω_k for every
absorber of the axis (a common scale, as when all follow one rotor speed), λ in the declared
range [1 − r, 1 + r], with the PD gains fixed and one of two stiffness laws:

``"mass"`` (constant m_a, k_a = m_a Ω'²)
    What the design's parametrisation gives (:class:`~vdva_design.design.Absorber` stores
    Ω and m_a; k_a = m_a Ω² is derived) and what Eq. 8 suggests: the absorber's own dynamics
    η̈ = −(k_a/m_a)(η − e) are retuned by k_a/m_a = Ω'² while the virtual mass stays.
``"stiffness"`` (constant k_a, m_a = k_a/Ω'²)
    The coupling gain k_a of the absorber force k_a(η − e) into the loop stays fixed.

Eqs. 6 and 8 fix only the ratio Ω² = k_a/m_a; the paper's tuning fixes the mass ("tuned at
ω_a,z = 20 rad/s, ω_a,x = ω_a,y = 5 rad/s with m_a,j = m/2", Section 4.1) and takes k_a from
Eq. 6, so retuning it at Ω' is the constant-m_a law, the default here. Both are proved. With x = λ², every characteristic coefficient (Eq. 17 for N = 1) is
a rational function of x with a positive denominator for x > 0, so after clearing it the
Routh–Hurwitz determinants Δ_1 … Δ_n (:mod:`vdva_design.proofs.routh_hurwitz`) are
polynomials in x with exact rational coefficients (the design's floats taken exactly), and
"Δ_i > 0 on [(1 − r)², (1 + r)²]" is decided exactly: no real root in the closed interval
(Sturm sequences, :meth:`sympy.Poly.count_roots`) and a positive value inside. For one
absorber the determinants factor as products of positive terms, e.g. Δ_3 ∝ β1² Ω'² k_a /M³,
so the loop is Hurwitz for every Ω' > 0 under either law (the paper's "m_a, k_a > 0").

Examples
--------
>>> from vdva_design.design import paper_design
>>> proof = frozen_range_proof(paper_design(), "x", 0.3)
>>> proof.holds, proof.holds_for_all_positive, proof.omega_range[0]
(True, True, (3.5, 6.5))
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from vdva_design.design import Design
from vdva_design.model.axis_loop import cached_axis_loop
from vdva_design.model.numbers import axis_numbers
from vdva_design.proofs.routh_hurwitz import hurwitz_determinants

__all__ = ["LAWS", "FrozenCondition", "FrozenRangeProof", "frozen_range_proof", "scale_symbol"]

#: The stiffness laws of a moving absorber: name → what is held.
LAWS = {"mass": "constant m_a (k_a = m_a Ω'²)", "stiffness": "constant k_a (m_a = k_a/Ω'²)"}

#: x = λ², the squared frequency scale Ω'/Ω.
scale_symbol = sp.Symbol("x", positive=True)


@dataclass(frozen=True)
class FrozenCondition:
    """One Routh–Hurwitz condition as a polynomial in x = λ².

    Attributes
    ----------
    name : str
        ``"a_n"`` (the cleared leading coefficient) or ``"Δ_i"``.
    polynomial : sympy.Expr
        In :data:`scale_symbol`, exact rational coefficients.
    positive_on_range : bool
        > 0 on the whole closed interval of x.
    roots_in_range : tuple of float
        Real roots of the polynomial inside the interval, as λ = √x (empty when it holds).
    positive_for_all : bool
        > 0 for every x > 0 (every Ω' > 0).
    """

    name: str
    polynomial: sp.Expr
    positive_on_range: bool
    roots_in_range: tuple[float, ...]
    positive_for_all: bool


@dataclass(frozen=True)
class FrozenRangeProof:
    """The frozen-frequency Hurwitz proof of one axis over λ ∈ [1 − r, 1 + r].

    Attributes
    ----------
    axis, law : str
    spread : float
        r.
    omega_range : tuple of (float, float) per absorber
        [Ω_k(1 − r), Ω_k(1 + r)], rad/s.
    conditions : tuple of FrozenCondition
    holds : bool
        Every condition positive on the range: Hurwitz for every frozen Ω' in it.
    holds_for_all_positive : bool
        Hurwitz for every λ > 0.
    """

    axis: str
    law: str
    spread: float
    omega_range: tuple[tuple[float, float], ...]
    conditions: tuple[FrozenCondition, ...]
    holds: bool
    holds_for_all_positive: bool


def _exact(v: float) -> sp.Rational:
    return sp.Rational(float(v))


def _positive_on(poly: sp.Poly, lo: sp.Rational, hi: sp.Rational) -> tuple[bool, tuple[float, ...]]:
    """(poly > 0 on [lo, hi], its real roots there as λ = √x)."""
    if poly.is_zero:
        return False, ()
    if poly.degree() <= 0:
        return bool(poly.LC() > 0), ()
    count = poly.count_roots(lo, hi)
    if count:
        roots = [float(sp.sqrt(rt)) for rt in sp.real_roots(poly) if lo <= rt <= hi]
        return False, tuple(roots)
    return bool(poly.eval((lo + hi) / 2) > 0), ()


def _positive_for_all(poly: sp.Poly) -> bool:
    """poly > 0 for every x > 0: no root in (0, ∞) and positive at 1."""
    if poly.is_zero:
        return False
    if poly.degree() <= 0:
        return bool(poly.LC() > 0)
    at_zero = 1 if poly.eval(0) == 0 else 0
    return poly.count_roots(0, None) - at_zero == 0 and bool(poly.eval(1) > 0)


def frozen_range_proof(design: Design, axis: str, spread: float, law: str = "mass", *,
                       coupling_sign: int = 1) -> FrozenRangeProof:
    """Prove (or refute) that ``axis`` is Hurwitz for every frozen Ω_k' = λΩ_k, |λ − 1| ≤ r.

    Parameters
    ----------
    design : Design
    axis : str
        An axis with at least one absorber.
    spread : float
        r, 0 < r < 1 (0.3: ±30 %).
    law : {"mass", "stiffness"}
        What stays fixed while Ω' moves (:data:`LAWS`).
    coupling_sign : int
        +1 the law of Eq. 14; −1 the deliberately wrong sign (the proof must fail).
    """
    if law not in LAWS:
        raise ValueError(f"law must be one of {', '.join(LAWS)}, got {law!r}")
    n = len(design.axes[axis].absorbers)
    if n == 0:
        raise ValueError(f"axis {axis!r} has no absorber")
    if not 0.0 < spread < 1.0:
        raise ValueError(f"spread must be in (0, 1), got {spread!r}")
    loop = cached_axis_loop(axis, n, coupling_sign)
    x = scale_symbol
    nums = axis_numbers(design, axis)
    sub = {loop.M: _exact(nums[0]), loop.gains.beta0: _exact(nums[1]),
           loop.gains.beta1: _exact(nums[2])}
    for k in range(n):
        ka, ma = _exact(nums[3 + k]), _exact(nums[3 + n + k])
        sub[loop.gains.ka[k]] = ka * x if law == "mass" else ka
        sub[loop.gains.ma[k]] = ma if law == "mass" else ma / x
    coeffs = [sp.together(sp.sympify(c).subs(sub))
              for c in sp.Poly(loop.characteristic_polynomial(), loop.s).all_coeffs()]
    dens = [sp.fraction(c)[1] for c in coeffs]
    clear = sp.lcm_list(dens) if len(dens) > 1 else dens[0]
    cleared = [sp.cancel(c * clear) for c in coeffs]
    r = sp.Rational(str(spread))
    lo, hi = (1 - r) ** 2, (1 + r) ** 2
    conditions = []
    for name, expr in [("a_n", cleared[0]), ("clearing factor", clear)] + [
            (f"Δ_{i + 1}", d) for i, d in enumerate(hurwitz_determinants(cleared))]:
        poly = sp.Poly(sp.expand(expr), x)
        ok, roots = _positive_on(poly, lo, hi)
        conditions.append(FrozenCondition(name, poly.as_expr(), ok, roots, _positive_for_all(poly)))
    omegas = tuple((float(a.omega) * (1 - spread), float(a.omega) * (1 + spread))
                   for a in design.axes[axis].absorbers)
    return FrozenRangeProof(axis=axis, law=law, spread=float(spread), omega_range=omegas,
                            conditions=tuple(conditions),
                            holds=all(c.positive_on_range for c in conditions),
                            holds_for_all_positive=all(c.positive_for_all for c in conditions))
