"""Delay margin and the T/2 estimate of the largest motor lag of one axis loop.

The two frequency-domain limits behind :mod:`vdva_design.analysis.robustness`
(``delay_margin`` and ``tau_max``; see there for the method): the loop
L(s)/(τ_m s + 1) of Eq. 14 with a pure delay, scanned on a logarithmic grid and
polished by :func:`scipy.optimize.brentq`. Times in s, frequencies in rad/s.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from vdva_design.analysis.grid_search import bracketed_roots
from vdva_design.analysis.margins import LoopPolynomials
from vdva_design.proofs.routh_hurwitz import is_hurwitz_exact

__all__ = ["delay_margin", "lag_limit"]

#: Grid points per decade of the frequency scans.
_PER_DECADE = 400
#: The scans start this factor below the lowest feature frequency.
_SPAN = 1e4
#: Relative half-widths of the grid refinement around each feature frequency.
_REFINE = np.geomspace(1e-10, 0.5, 120)


def delay_margin(lp: LoopPolynomials, tau: float = 0.0) -> tuple[float, float]:
    """Delay margin of L(s)/(τ s + 1), s, and the crossover where it is reached, rad/s.

    Parameters
    ----------
    lp : LoopPolynomials
        The loop L (:func:`vdva_design.analysis.margins.loop_polynomials`).
    tau : float
        First-order lag in series, s (0: none).

    Returns
    -------
    margin : float
        min_i (PM_i mod 360°)/ω_i over the gain crossovers ω_i, s; 0 (and ``nan``)
        when the closed loop is unstable without delay; ``inf`` without crossover.
    crossover : float
        rad/s.
    """
    if not _stable(lp, tau):
        return 0.0, math.nan
    w = _grid(lp, lp.features[-1] * _SPAN)
    re, im, d = lp.parts(w)
    lag = np.sqrt(1.0 + (w * tau) ** 2)

    def gain(x):
        a, b, c = (float(v) for v in lp.parts(x))
        n, m = math.hypot(a, b), abs(c) * math.sqrt(1.0 + (x * tau) ** 2)
        return (n - m) / (n + m)

    mag_n, mag_d = np.hypot(re, im), np.abs(d) * lag
    best, where = math.inf, math.nan
    for x in bracketed_roots(gain, w, (mag_n - mag_d) / (mag_n + mag_d)):
        value = complex(lp(x)) / complex(1.0, x * tau)
        pm = math.atan2(value.imag, value.real) + math.pi      # PM, rad, in (0, 2π]
        theta = (pm % (2.0 * math.pi)) / x                     # (PM mod 360°)/ω_i
        if theta < best:
            best, where = theta, x
    return best, where


def lag_limit(lp: LoopPolynomials, delay: float) -> tuple[float, float]:
    """The largest lag τ, s, that e^{−s·delay} L(s)/(τ s + 1) tolerates, and where it crosses.

    The exact-delay D-decomposition of the module notes.

    Parameters
    ----------
    lp : LoopPolynomials
    delay : float
        Pure input delay already in the loop, s (T/2 for the sample-and-hold).

    Returns
    -------
    tau_max : float
        s; 0 when the loop is unstable at τ = 0, ``inf`` when no lag destabilises it.
    frequency : float
        rad/s where the root crosses the imaginary axis (``nan`` for 0 or ``inf``).
    """
    dm, _ = delay_margin(lp, 0.0)
    if not dm > delay:
        return 0.0, math.nan
    _, cross_hi = _crossover_span(lp)
    w = _grid(lp, cross_hi * (1.0 + 1e-9))

    def fvalue(x):
        """(F(ω), τ(ω)) where |L(jω)| ≥ 1, else (nan, nan)."""
        a, b, c = (float(v) for v in lp.parts(x))
        n2, d2 = a * a + b * b, c * c
        if not n2 >= d2 or d2 == 0.0:
            return complex(math.nan, math.nan), math.nan
        t = math.sqrt((n2 - d2) / d2) / x
        value = complex(a, b) / c * complex(math.cos(x * delay), -math.sin(x * delay))
        return value / complex(1.0, x * t), t

    re, im, d = lp.parts(w)
    n2, d2 = re * re + im * im, d * d
    inside = n2 >= d2
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.sqrt(np.where(inside, n2 - d2, 0.0) / d2) / w
        h = ((re + 1j * im) / d * np.exp(-1j * w * delay) / (1.0 + 1j * w * t)).imag
    s = np.sign(np.where(inside, h, 0.0))
    poles = np.asarray(lp.omegas, dtype=float)
    candidates = [float(w[i]) for i in np.flatnonzero(inside[1:-1] & (s[1:-1] == 0)) + 1
                  if s[i - 1] * s[i + 1] < 0]          # a grid point on a root
    for i in np.flatnonzero((s[:-1] * s[1:] < 0) & inside[:-1] & inside[1:]):
        a, b = float(w[i]), float(w[i + 1])
        if np.any((poles > a) & (poles < b)):
            continue                                   # the sign flip of L at a pole ±jΩ_k
        candidates.append(float(brentq(lambda t: fvalue(t)[0].imag, a, b, xtol=1e-15 * b,
                                       rtol=4 * np.finfo(float).eps)))
    best, where = math.inf, math.nan
    for x in candidates:
        value, t = fvalue(x)
        if abs(value + 1.0) < 1e-6 and t < best:       # F = −1, not +1
            best, where = t, x
    return best, where


def _phi(k: int, x: float) -> float:
    """φ_k(x) = (e^{−x} − Σ_{n<k} (−x)^n/n!)·(−1)^k/x^k = Σ_j (−x)^j/(j + k)!, x ≥ 0."""
    if x < 0.1:                                        # the series: 12 terms, error < 1e-25
        return sum((-x) ** j / math.factorial(j + k) for j in range(12))
    head = sum((-x) ** n / math.factorial(n) for n in range(k))
    return (math.exp(-x) - head) * (-1) ** k / x**k


def _stable(lp: LoopPolynomials, tau: float) -> bool:
    """Exact Routh–Hurwitz verdict on D(ζ)(1 + τ ω0 ζ) + N(ζ), the loop closed without delay."""
    lagged = np.polynomial.polynomial.polymul(lp.den, [1.0, tau * lp.scale])
    char = np.polynomial.polynomial.polyadd(lagged, lp.num)
    char = np.trim_zeros(char, "b")
    return is_hurwitz_exact([float(c) for c in char[::-1]])


def _crossover_span(lp: LoopPolynomials) -> tuple[float, float]:
    """(lowest, highest) gain crossover of L, rad/s (|L| → ∞ at 0 and → 0 at ∞)."""
    w = _grid(lp, lp.features[-1] * _SPAN)
    re, im, d = lp.parts(w)
    over = np.hypot(re, im) >= np.abs(d)
    idx = np.flatnonzero(over[:-1] != over[1:])
    if not idx.size:
        return float(w[0]), float(w[-1])
    return float(w[idx[0]]), float(w[idx[-1] + 1])


def _grid(lp: LoopPolynomials, hi: float) -> np.ndarray:
    """Log grid from the lowest feature ÷ :data:`_SPAN` to ``hi``, refined around each feature."""
    lo = lp.features[0] / _SPAN
    base = np.geomspace(lo, hi, math.ceil(math.log10(hi / lo) * _PER_DECADE) + 1)
    local = [f * (1.0 + s * _REFINE) for f in lp.features for s in (-1.0, 1.0)]
    w = np.unique(np.concatenate([base, *local]))
    w = w[(w >= lo) & (w <= hi)]
    w = w[np.concatenate([[True], np.diff(w) > 1e-13 * w[1:]])]
    keep = np.ones(w.shape, dtype=bool)
    for o in lp.omegas:                                # never on a pole ±jΩ_k (D = 0)
        keep &= np.abs(w - o) > 1e-12 * o
    return w[keep]

