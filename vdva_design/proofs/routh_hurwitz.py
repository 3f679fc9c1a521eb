"""Routh–Hurwitz determinants (SymPy 1.14 has no helper for them).

For a polynomial a_n s^n + a_{n-1} s^{n-1} + … + a_0 with a_n > 0, all roots
have negative real part iff every leading principal minor Δ_1 … Δ_n of the
Hurwitz matrix is positive (Hurwitz 1895). Works on SymPy expressions (the
proofs) and on exact rationals (the check of a given design).

Examples
--------
>>> import sympy as sp
>>> a3, a2, a1, a0 = sp.symbols("a3 a2 a1 a0")
>>> [sp.expand(d) for d in hurwitz_determinants([1, a3, a2, a1, a0])][:2]
[a3, -a1 + a2*a3]
>>> is_hurwitz_exact([1, 2, 1])        # (s + 1)²
True
>>> is_hurwitz_exact([1, 0, 1])        # s² + 1: roots on the imaginary axis
False
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

__all__ = ["hurwitz_determinants", "hurwitz_matrix", "is_hurwitz_exact"]


def hurwitz_matrix(coeffs: Sequence) -> sp.Matrix:
    """The n×n Hurwitz matrix of ``coeffs`` (highest power first, length n + 1).

    Entry (i, j) (0-based) is a_{n − (2j − i + 1)}, zero outside 0 … n.
    """
    c = [sp.sympify(x) for x in coeffs]
    n = len(c) - 1
    a = {n - k: c[k] for k in range(n + 1)}     # a[power] = coefficient

    def entry(i, j):
        power = n - (2 * (j + 1) - (i + 1))
        return a.get(power, sp.Integer(0)) if 0 <= power <= n else sp.Integer(0)

    return sp.Matrix(n, n, entry)


def hurwitz_determinants(coeffs: Sequence) -> list[sp.Expr]:
    """Δ_1 … Δ_n, the leading principal minors of :func:`hurwitz_matrix`.

    Computed by fraction-free Bareiss elimination, so symbolic entries stay polynomial.
    """
    H = hurwitz_matrix(coeffs)
    n = H.shape[0]
    return [H[:k, :k].det(method="bareiss") for k in range(1, n + 1)]


def _exact(x) -> sp.Expr:
    """``x`` as an exact number: a float (Python or SymPy) becomes its binary value exactly."""
    if isinstance(x, sp.Basic):
        return sp.Rational(float(x)) if x.is_Float else x
    return sp.Rational(float(x)) if isinstance(x, float) else sp.sympify(x)


def is_hurwitz_exact(coeffs: Sequence) -> bool:
    """Hurwitz verdict in exact rational arithmetic (floats are converted exactly).

    Requires the leading coefficient to be positive; returns True iff every
    Hurwitz determinant is strictly positive.
    """
    exact = [_exact(x) for x in coeffs]
    if not exact[0] > 0:
        return False
    return all(d > 0 for d in hurwitz_determinants(exact))
