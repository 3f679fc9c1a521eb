"""Gain, phase and stability margins of an axis loop, robust for any number of absorbers.

The loop of one axis broken at the plant input (the error loop M ë = v + f with the
axis law of Eq. 14, η eliminated; Eq. 17 is 1 + L = 0 for N = 1) is

    L(s) = C(s) / (M s²),   C(s) = β0 + β1 s + Σ_k k_a,k s² / (s² + Ω_k²).

With s = ω0·ζ (a frequency scale ω0, so that no power of ω over- or underflows) and
r_k = Ω_k/ω0, L = N(ζ)/D(ζ) with

    N(ζ) = (β0 + β1 ω0 ζ) Π_k (ζ² + r_k²) + ζ² Σ_k k_a,k Π_{j≠k} (ζ² + r_j²),
    D(ζ) = M ω0² ζ² Π_k (ζ² + r_k²),

both formed by products and sums of polynomials with non-negative coefficients (no
cancellation, unlike ``1/G(s) − M s²``). On the jω axis, with z = ω/ω0 and u = −z²,
D is even, so D(jω) = D_e(u) is *real*, and N(jω) = N_e(u) + j z N_o(u) (even and odd
parts, each evaluated by Horner's rule in u). Hence, without any pole on the way:

* gain crossovers |L| = 1 are the roots of (|N| − |D|)/(|N| + |D|) ∈ [−1, 1], which is
  continuous everywhere: at the absorber poles ±jΩ_k (D = 0, |L| = ∞) it is +1, so the
  180° phase jumps there are never taken for crossings;
* phase crossovers (L real and negative) are the roots of N_o(u) with N_e·D_e < 0; the
  jumps at ±jΩ_k are sign changes of D_e, not roots of N_o, and are excluded by
  construction; ω = 0 (the double integrator's −180°) is excluded too;
* |1 + L| = |N + D| / |D|, whose infimum over ω includes the limit 1 at ω → ∞
  (L is strictly proper).

Roots are bracketed on a logarithmic grid refined around every feature frequency
(each Ω_k, each closed-loop pole magnitude from the model's state matrix, each
zero magnitude of C(s), and the gain scales √(β0/M), β1/M) and polished by
:func:`scipy.optimize.brentq` (:mod:`~vdva_design.analysis.grid_search`); the minimum of
|1 + L| is found on the same grid and refined by a bounded scalar minimisation around every
local minimum.

Sign convention (python-control's): phase margin = (∠L(jω_c) mod 360°) − 180°, so
it is positive for the usual stable loop; the reported one is the smallest over all
gain crossovers.

**A pure delay** T_d in the loop (the sample-and-hold's T/2, a measurement delay:
:mod:`vdva_design.analysis.vehicle_loop`) is evaluated exactly, not by a Padé
approximation: L(jω) e^{−jωT_d}, i.e. N(jω) rotated by −ωT_d, on the same grid. It leaves
|L| and so the gain crossovers unchanged; each phase margin loses ω_c T_d; the phase
crossovers are the roots of Im(N(jω) e^{−jωT_d}) (with D(jω) real as before), and
|1 + L| is evaluated with the rotated N.

Examples
--------
>>> from vdva_design.design import paper_design
>>> m = loop_margins(paper_design(), "x")
>>> [round(w, 3) for w in m.crossovers]              # three gain crossovers
[3.583, 4.418, 7.12]
>>> round(m.phase_margin, 2), round(m.crossover, 2), m.gain_margin
(8.24, 7.12, inf)
>>> round(m.stability_margin, 4)
0.1436
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.polynomial import polynomial as P

from vdva_design.analysis.grid_search import bracketed_roots, grid_minimum
from vdva_design.analysis.linear_loop import loop_matrices
from vdva_design.design import Design

__all__ = [
    "LoopPolynomials",
    "Margins",
    "delayed_parts",
    "loop_margins",
    "loop_polynomials",
    "margin_grid",
    "polynomial_margins",
]

#: Relative half-widths of the grid refinement around each feature frequency.
_REFINE = np.geomspace(1e-10, 0.5, 160)
#: Grid points per decade of the base logarithmic grid.
_PER_DECADE = 400
#: The base grid spans this factor below the lowest and above the highest feature.
_SPAN = 1e4


@dataclass(frozen=True)
class Margins:
    """Stability margins of L(s) = C(s)/(M s²), the loop broken at the plant input.

    Attributes
    ----------
    gain_margin : float
        Factor (dimensionless) by which the loop gain may grow before the Nyquist
        curve passes through −1: the smallest 1/|L(jω_180)| > 1 over the phase
        crossovers ω_180; ``inf`` if there is none.
    gain_margin_lower : float
        Factor by which the loop gain may shrink: the largest 1/|L(jω_180)| < 1;
        0 if none. The phase jumps at the absorber poles ±jΩ_k (|L| = ∞ there) and
        the −180° of the double integrator at ω = 0 are not crossings and are excluded.
    phase_margin : float
        Degrees, (∠L(jω_c) mod 360°) − 180°, the smallest over all gain crossovers
        ω_c (|L(jω_c)| = 1); ``inf`` if |L| never crosses 1.
    crossover : float
        Gain-crossover frequency of that phase margin, rad/s (``nan`` if none).
    stability_margin : float
        inf_ω |1 + L(jω)| = 1/‖S‖∞ (dimensionless): the distance of the Nyquist curve
        from −1, also called the modulus margin (the radius of the largest disk about
        −1 the curve avoids). At most 1, the limit at ω → ∞.
    stability_frequency : float
        Frequency where that infimum is reached, rad/s (``inf`` for the limit at ω → ∞).
    crossovers : tuple of float
        Every gain-crossover frequency, ascending, rad/s.
    phase_margins : tuple of float
        The phase margin at each of :attr:`crossovers`, degrees.
    phase_crossovers : tuple of float
        Every phase-crossover frequency (L(jω) real and negative, ω > 0, ω ≠ Ω_k), rad/s.
    delay : float
        The pure delay T_d in the loop these margins are of, s (0: none; module notes).
    """

    gain_margin: float
    gain_margin_lower: float
    phase_margin: float
    crossover: float
    stability_margin: float
    stability_frequency: float = math.nan
    crossovers: tuple[float, ...] = ()
    phase_margins: tuple[float, ...] = ()
    phase_crossovers: tuple[float, ...] = ()
    delay: float = 0.0

    @property
    def delay_left(self) -> float:
        """The further pure delay the loop tolerates, s: min_i ((PM_i + ω_i T_d) mod 360°)/ω_i
        − T_d over the gain crossovers ω_i (the delay margin of the loop without
        :attr:`delay`, less it); ≤ 0: the delay already in the loop destabilises it.
        Meaningful for a loop stable without its delay; ``inf`` without crossover."""
        dms = [math.radians((pm + math.degrees(w * self.delay)) % 360.0) / w
               for pm, w in zip(self.phase_margins, self.crossovers, strict=True)]
        return min(dms) - self.delay if dms else math.inf

    @property
    def sensitivity_peak(self) -> float:
        """‖S‖∞ = 1/:attr:`stability_margin` (dimensionless)."""
        return 1.0 / self.stability_margin if self.stability_margin > 0 else math.inf


@dataclass(frozen=True)
class LoopPolynomials:
    """L(s) = N(s/ω0)/D(s/ω0) of one axis, in the scaled variable ζ = s/ω0.

    Attributes
    ----------
    num, den : ndarray
        Coefficients of N(ζ), D(ζ), lowest power first (numpy ``polynomial`` order),
        both divided by the same constant (L is unchanged).
    scale : float
        ω0, rad/s.
    omegas : tuple of float
        Absorber frequencies Ω_k, rad/s (the poles ±jΩ_k of L).
    features : tuple of float
        Feature frequencies the grid is refined around, ascending, rad/s.
    """

    num: np.ndarray
    den: np.ndarray
    scale: float
    omegas: tuple[float, ...]
    features: tuple[float, ...]

    def parts(self, w):
        """(Re N(jω), Im N(jω), D(jω)) at ω (rad/s, array); D(jω) is real."""
        z = np.asarray(w, dtype=float) / self.scale
        u = -z * z
        return (P.polyval(u, self.num[0::2]), z * P.polyval(u, self.num[1::2]),
                P.polyval(u, self.den[0::2]))

    @cached_property
    def _coefficients(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        return (tuple(self.num[0::2].tolist()), tuple(self.num[1::2].tolist()),
                tuple(self.den[0::2].tolist()))

    def scalar_parts(self, x: float) -> tuple[float, float, float]:
        """:meth:`parts` at one ω (rad/s) in Python floats: the same Horner steps in the same
        order as NumPy's ``polyval``, so the same numbers, at a tenth of the cost per call
        (the root polishing calls it hundreds of thousands of times per build)."""
        z = float(x) / self.scale
        u = -z * z
        even, odd, den = self._coefficients
        return _horner(even, u), z * _horner(odd, u), _horner(den, u)

    def __call__(self, w):
        """L(jω) at ω (rad/s, array), complex; ``inf`` at the poles."""
        re, im, d = self.parts(w)
        with np.errstate(divide="ignore", invalid="ignore"):
            return (re + 1j * im) / d


def _horner(c: tuple[float, ...], u: float) -> float:
    """Σ c_i u^i by Horner's rule, as ``numpy.polynomial.polynomial.polyval`` forms it."""
    if not c:
        return 0.0
    r = c[-1] + u * 0.0
    for a in reversed(c[:-1]):
        r = a + r * u
    return r


def loop_polynomials(design: Design, axis: str) -> LoopPolynomials:
    """The loop L(s) = C(s)/(M s²) of ``axis`` as scaled polynomials (see the module notes).

    Parameters
    ----------
    design : Design
    axis : str

    Returns
    -------
    LoopPolynomials
    """
    loop = design.axes[axis]
    M = design.vehicle.axis_inertia(axis)
    omegas = tuple(float(a.omega) for a in loop.absorbers)
    ks = [float(a.stiffness) for a in loop.absorbers]
    A, _B, _C = loop_matrices(design, axis)        # the model's loop: closed-loop poles
    poles = np.abs(np.linalg.eigvals(A))
    scales = [*omegas, *poles, math.sqrt(abs(loop.beta0) / M), abs(loop.beta1) / M,
              math.sqrt((abs(loop.beta0) + sum(map(abs, ks))) / M)]
    scales = [s for s in scales if math.isfinite(s) and s > 0]
    w0 = math.sqrt(min(scales) * max(scales)) if scales else 1.0
    factors = [np.array([(w / w0) ** 2, 0.0, 1.0]) for w in omegas]   # ζ² + r_k²
    prod = np.array([1.0])
    for f in factors:
        prod = P.polymul(prod, f)
    num = P.polymul([loop.beta0, loop.beta1 * w0], prod)
    for k, kk in enumerate(ks):
        others = np.array([1.0])
        for j, f in enumerate(factors):
            if j != k:
                others = P.polymul(others, f)
        num = P.polyadd(num, P.polymul([0.0, 0.0, kk], others))
    den = P.polymul([0.0, 0.0, M * w0**2], prod)
    num = np.concatenate([num, np.zeros(len(den) - len(num))])       # deg N < deg D
    norm = float(np.max(np.abs(den)))
    num, den = num / norm, den / norm
    nz = np.trim_zeros(num, "b")
    zeros = np.abs(P.polyroots(nz)) * w0 if len(nz) > 1 else np.array([])
    features = sorted({float(f) for f in (*scales, *zeros) if math.isfinite(f) and f > 0}) or [w0]
    return LoopPolynomials(num=num, den=den, scale=w0, omegas=omegas, features=tuple(features))


def loop_margins(design: Design, axis: str) -> Margins:
    """Gain, phase and stability margins of the loop of ``axis`` broken at the plant input.

    Valid for any number N ≥ 0 of absorbers, stable or unstable loops; see the
    module notes for the method and the sign convention.

    Parameters
    ----------
    design : Design
    axis : str

    Returns
    -------
    Margins
    """
    return polynomial_margins(loop_polynomials(design, axis))


def polynomial_margins(lp: LoopPolynomials, delay: float = 0.0) -> Margins:
    """The margins of any strictly proper loop N(jω)/D(jω)·e^{−jωT_d}, D even (real on jω).

    The method of :func:`loop_margins`, for loops given directly as
    :class:`LoopPolynomials` (e.g. a test loop with genuine phase crossovers, a loop with
    the motor lag: :func:`vdva_design.analysis.vehicle_loop.lagged_margins`).

    Parameters
    ----------
    lp : LoopPolynomials
    delay : float
        A pure delay T_d in series, s (≥ 0), evaluated exactly (module notes).

    Returns
    -------
    Margins
    """
    if np.any(lp.den[1::2]):
        raise ValueError("D must be even: its odd coefficients must vanish")
    if not (math.isfinite(delay) and delay >= 0.0):
        raise ValueError(f"delay must be a finite number ≥ 0 s, got {delay!r}")
    w = margin_grid(lp)
    re, im, d = delayed_parts(lp, w, delay)
    mag_n = np.hypot(re, im)

    def gain_fn(x):
        a, b, c = lp.scalar_parts(x)
        n = math.hypot(a, b)
        return (n - abs(c)) / (n + abs(c))

    def odd_fn(x):
        a, b, _c = _delayed_scalar(lp, x, delay)
        n = math.hypot(a, b)
        return b / n if n > 0 else 0.0

    with np.errstate(invalid="ignore"):
        g = (mag_n - np.abs(d)) / (mag_n + np.abs(d))
        h = np.where(mag_n > 0, im / np.where(mag_n > 0, mag_n, 1.0), 0.0)
    crossings = bracketed_roots(gain_fn, w, g)
    pms = []
    for x in crossings:
        value = complex(lp(x)) * complex(math.cos(x * delay), -math.sin(x * delay))
        pms.append(float(np.remainder(math.degrees(math.atan2(value.imag, value.real)), 360.0))
                   - 180.0)
    gms = []
    phase_cross = []
    for x in bracketed_roots(odd_fn, w, h):
        a, _b, c = _delayed_scalar(lp, x, delay)
        if a * c < 0 and not any(abs(x - o) <= 1e-9 * o for o in lp.omegas):
            phase_cross.append(x)
            gms.append(abs(c) / abs(a))
    upper = min((gm for gm in gms if gm > 1.0), default=math.inf)
    lower = max((gm for gm in gms if gm < 1.0), default=0.0)
    if pms:
        k = int(np.argmin(pms))
        phase, cross = pms[k], crossings[k]
    else:
        phase, cross = math.inf, math.nan
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = np.hypot(re + d, im) / np.abs(d)

    def at(x):
        a, b, c = _delayed_scalar(lp, x, delay)
        return math.hypot(a + c, b) / abs(c) if c != 0 else math.inf

    sm, w_sm = grid_minimum(w, dist, at, limit=1.0)
    return Margins(gain_margin=float(upper), gain_margin_lower=float(lower),
                   phase_margin=float(phase), crossover=float(cross), stability_margin=sm,
                   stability_frequency=w_sm, crossovers=tuple(crossings),
                   phase_margins=tuple(pms), phase_crossovers=tuple(phase_cross),
                   delay=float(delay))


def delayed_parts(lp: LoopPolynomials, w, delay: float):
    """(Re, Im) of N(jω) e^{−jωT_d} and the real D(jω) at ω (rad/s), T_d = ``delay`` (s)."""
    re, im, d = lp.parts(w)
    if delay == 0.0:
        return re, im, d
    c, s = np.cos(np.asarray(w, dtype=float) * delay), np.sin(np.asarray(w, dtype=float) * delay)
    return re * c + im * s, im * c - re * s, d


def _delayed_scalar(lp: LoopPolynomials, x: float, delay: float) -> tuple[float, float, float]:
    """:func:`delayed_parts` at one ω (rad/s), in Python floats."""
    re, im, d = lp.scalar_parts(x)
    if delay == 0.0:
        return re, im, d
    c, s = math.cos(x * delay), math.sin(x * delay)
    return re * c + im * s, im * c - re * s, d


# --------------------------------------------------------------------------- grid and search

def margin_grid(lp: LoopPolynomials) -> np.ndarray:
    """Log grid over the features ×/÷ :data:`_SPAN`, refined around each feature (rad/s)."""
    lo, hi = lp.features[0] / _SPAN, lp.features[-1] * _SPAN
    decades = math.log10(hi / lo)
    base = np.geomspace(lo, hi, math.ceil(decades * _PER_DECADE) + 1)
    local = [f * (1.0 + s * _REFINE) for f in lp.features for s in (-1.0, 1.0)]
    w = np.unique(np.concatenate([base, *local]))
    # coincident features (a pole magnitude equal to √(β0/M), say) give near-duplicate
    # points, which would leave a zero-width bracket around a minimum
    w = w[np.concatenate([[True], np.diff(w) > 1e-13 * w[1:]])]
    # never sample a pole ±jΩ_k itself (D = 0): its neighbours ±1e-10 relative are kept
    keep = np.ones(w.shape, dtype=bool)
    for o in lp.omegas:
        keep &= np.abs(w - o) > 1e-12 * o
    return w[keep & (w > 0)]
