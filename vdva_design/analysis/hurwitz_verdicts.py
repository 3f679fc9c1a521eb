"""The Hurwitz verdict of an axis loop, twice: symbolic conditions and numeric roots.

The symbolic verdict evaluates the Routh–Hurwitz determinants
(:func:`vdva_design.proofs.routh_hurwitz.hurwitz_determinants`) of the model's characteristic
polynomial (Eq. 17 for N = 1) at the design's numbers as exact rationals. The
numeric verdict takes the roots in double precision and, where their leading real
part is too close to zero for double precision to tell its sign, polishes them in
40-digit arithmetic. The two must agree; :mod:`vdva_design.analysis.checks` fails a design
when they do not.

Examples
--------
>>> from vdva_design.design import paper_design
>>> symbolic, numeric, dets = axis_verdicts(paper_design(), "x")
>>> symbolic, numeric, len(dets)
(True, True, 4)
"""

from __future__ import annotations

import functools

import mpmath
import numpy as np
import sympy as sp

from vdva_design.analysis.linear_loop import characteristic_coefficients, loop_matrices
from vdva_design.design import Design
from vdva_design.model.axis_loop import cached_axis_loop
from vdva_design.proofs.routh_hurwitz import hurwitz_determinants

__all__ = ["axis_verdicts", "hurwitz_verdicts"]


def axis_verdicts(design: Design, axis: str, poles=None) -> tuple[bool, bool, tuple[float, ...]]:
    """(symbolic verdict, numeric verdict, Hurwitz determinants) of ``axis`` in ``design``.

    ``poles`` (the eigenvalues of the loop, if already computed) saves a solve.
    """
    if poles is None:
        poles = np.linalg.eigvals(loop_matrices(design, axis)[0])
    symbolic, dets = _hurwitz_exact(design, axis)
    numeric = bool(np.max(poles.real) < 0)
    if _marginal(np.max(poles.real), poles):
        numeric = _precise_stable(characteristic_coefficients(design, axis), poles)
    return symbolic, numeric, dets


def hurwitz_verdicts(axis: str, n: int, gains: np.ndarray,
                     inertia: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised Hurwitz verdicts for many gain sets of ``axis`` with ``n`` absorbers.

    Parameters
    ----------
    gains : ndarray, shape (K, 2 + 2n)
        Columns β0, β1, k_a,1 … k_a,n, m_a,1 … m_a,n (any signs).
    inertia : float or ndarray (K,)
        M (kg or kg·m²).

    Returns
    -------
    symbolic, numeric : ndarray of bool, shape (K,)
        From the symbolic Hurwitz determinants (float evaluation, exact-rational
        re-evaluation where a determinant is within rounding of zero) and from the
        numeric roots of the same polynomial.
    """
    det_f, coef_f = _symbolic_hurwitz(axis, n)
    gains = np.asarray(gains, dtype=float)
    M = np.broadcast_to(np.asarray(inertia, dtype=float), (gains.shape[0],))
    args = [M, *gains.T]
    coeffs = np.array([np.broadcast_to(c, M.shape) for c in coef_f(*args)], dtype=float).T
    dets = np.array([np.broadcast_to(d, M.shape) for d in det_f(*args)], dtype=float).T
    scale = np.array([np.broadcast_to(d, M.shape) for d in
                      det_f(np.abs(M), *np.abs(gains.T))], dtype=float).T
    symbolic = np.all(dets > 0, axis=1)
    unsure = np.any(np.abs(dets) <= 1e-9 * np.abs(scale), axis=1) | ~np.all(np.isfinite(dets), axis=1)
    for k in np.flatnonzero(unsure):
        symbolic[k] = _exact_verdict(axis, n, M[k], gains[k])
    order = coeffs.shape[1]
    companion = np.zeros((len(M), order, order))
    companion[:, 0, :] = -coeffs
    companion[:, np.arange(1, order), np.arange(order - 1)] = 1.0
    roots = np.linalg.eigvals(companion)
    lead = np.max(roots.real, axis=1)
    numeric = lead < 0
    for k in np.flatnonzero(_marginal(lead, roots)):
        numeric[k] = _precise_stable([1.0, *coeffs[k]], roots[k])
    return symbolic, numeric


def _marginal(lead, roots) -> np.ndarray:
    """Where double precision cannot resolve the sign of the leading real part."""
    scale = np.max(np.abs(roots), axis=-1)
    return np.abs(lead) <= 1e-7 * np.maximum(scale, 1e-300)


def _precise_stable(coeffs, guesses=None) -> bool:
    """Numeric verdict again in 40-digit arithmetic (mpmath), for marginal polynomials.

    Each double-precision root is polished by Newton's method on the exact (binary)
    coefficients; if two polished roots coincide (a cluster Newton cannot split),
    all roots are recomputed with :func:`mpmath.polyroots`.
    """
    if guesses is None:
        guesses = np.roots(np.asarray(coeffs, dtype=float))
    guesses = np.asarray(guesses, dtype=complex)
    near = np.abs(guesses.real) <= 1e-6 * max(float(np.max(np.abs(guesses))), 1e-300)
    if np.any(guesses[~near].real > 0):
        return False                      # a root is clearly in the right half-plane
    with mpmath.workdps(40):
        c = [mpmath.mpf(float(x)) for x in coeffs]
        refined = []
        for r0 in guesses[near]:
            z = mpmath.mpc(complex(r0))
            for _ in range(100):
                p, dp = c[0], mpmath.mpf(0)
                for coef in c[1:]:
                    dp = dp * z + p
                    p = p * z + coef
                if dp == 0:
                    break
                step = p / dp
                z -= step
                if abs(step) <= mpmath.mpf(10) ** -36 * max(abs(z), mpmath.mpf(10) ** -300):
                    break
            refined.append(z)
        scale = max((abs(z) for z in refined), default=mpmath.mpf(1)) or mpmath.mpf(1)
        distinct = all(abs(a - b) > mpmath.mpf(10) ** -25 * scale
                       for i, a in enumerate(refined) for b in refined[i + 1:])
        if not distinct:
            try:
                refined = mpmath.polyroots(c, maxsteps=500, extraprec=400)
            except mpmath.libmp.NoConvergence:
                return False
        return bool(max(mpmath.re(r) for r in refined) < 0)


@functools.cache
def _symbolic_hurwitz(axis: str, n: int):
    """Lambdified Hurwitz determinants and coefficients of the model's polynomial."""
    loop = cached_axis_loop(axis, n)
    coeffs = loop.transfer[1].all_coeffs()
    dets = [sp.cancel(d) for d in hurwitz_determinants(coeffs)]
    args = [loop.M, loop.gains.beta0, loop.gains.beta1, *loop.gains.ka, *loop.gains.ma]
    return sp.lambdify(args, dets, "numpy"), sp.lambdify(args, coeffs[1:], "numpy")


def _exact_verdict(axis: str, n: int, M: float, gains) -> bool:
    loop = cached_axis_loop(axis, n)
    syms = [loop.M, loop.gains.beta0, loop.gains.beta1, *loop.gains.ka, *loop.gains.ma]
    sub = {s: sp.Rational(float(v)) for s, v in zip(syms, [M, *gains], strict=True)}
    try:
        coeffs = [sp.sympify(c).subs(sub) for c in loop.transfer[1].all_coeffs()]
    except ZeroDivisionError:
        return False
    if any(c.has(sp.zoo, sp.nan, sp.oo) for c in coeffs):
        return False
    return all(d > 0 for d in hurwitz_determinants(coeffs))


def _hurwitz_exact(design: Design, axis: str) -> tuple[bool, tuple[float, ...]]:
    """Routh–Hurwitz determinants of the model's polynomial, design numbers as exact rationals."""
    loop_model = cached_axis_loop(axis, len(design.axes[axis].absorbers))
    sub = {k: sp.Rational(float(v)) for k, v in loop_model.numeric_subs(design).items()}
    coeffs = [sp.sympify(c).subs(sub) for c in loop_model.transfer[1].all_coeffs()]
    dets = hurwitz_determinants(coeffs)
    return bool(all(d > 0 for d in dets)), tuple(float(d) for d in dets)


