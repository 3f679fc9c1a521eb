"""Delay margin and the largest motor time constant of each axis loop, with and without absorbers.

The checks judge the loop L(s) = C(s)/(M s²) of Eq. 14 (η eliminated, see
:mod:`vdva_design.margins`) as if the thrust of Eq. 3 followed the command at once
and continuously. A real vehicle adds two lags in series with the plant:

* the controller's sample-and-hold at rate 1/T, to first order a pure delay of
  half a sample, e^{−sT/2} (the zero-order hold's (1 − e^{−sT})/(sT) has phase
  −ωT/2 exactly);
* the rotors' speed loop, a first-order lag 1/(τ s + 1) with the motor time
  constant τ (s).

Per axis this module reports

``delay_margin``
    The largest pure input delay the loop L(s)/(τ_m s + 1) tolerates (τ_m the motor
    time constant asked for, default 0: the bare L): at every gain crossover ω_i with
    phase margin PM_i (python-control's sign convention), a delay θ rotates L(jω_i)
    by −ω_i θ, so the first delay that puts the Nyquist curve through −1 is
    min_i (PM_i mod 360°)/ω_i (PM in rad). The sample-and-hold has already spent T/2
    of it: ``delay_margin_left`` = ``delay_margin`` − T/2.
``tau_max``
    The largest τ such that the loop e^{−sT/2} L(s)/(τ s + 1) is closed-loop stable
    for every lag in [0, τ): the first τ at which a closed-loop root reaches the
    imaginary axis. Computed with the *exact* delay (no Padé approximation) by
    D-decomposition on the frequency response: a root sits at jω for lag τ iff
    L(jω) e^{−jωT/2} = −(1 + jωτ), i.e. |L(jω)| ≥ 1 with τ(ω) = √(|L|² − 1)/ω and
    the phase condition Im F(ω) = 0, Re F(ω) < 0 for
    F(ω) = L(jω) e^{−jωT/2}/(1 + jωτ(ω)) (|F| = 1 by construction). The roots of
    Im F are bracketed on a logarithmic grid refined around every feature frequency
    and polished by :func:`scipy.optimize.brentq`; ``tau_max`` is the least τ(ω)
    over them. The loop is stable at τ = 0 (with the delay) iff it is stable
    without delay (exact Routh–Hurwitz, :func:`vdva_design.hurwitz.is_hurwitz_exact`)
    and ``delay_margin`` > T/2; otherwise ``tau_max`` is 0. No root can sit at
    s = 0 (the characteristic value there is β0 Π Ω_k² > 0) nor at ±jΩ_k (there it
    is N(jΩ_k) ≠ 0), so every loss of stability is one of those crossings.

``tau_max_sampled``
    The same limit for the sampled-data loop itself, without the T/2 approximation:
    plant M ë = f and motor lag τ ḟ = v − f under a zero-order hold (exact, in closed
    form), absorbers stepped exactly with e held (as
    :func:`vdva_design.checks.sampled_radius`); stable iff the spectral radius of the
    one-period map is below 1 (:func:`sampled_lag_radius`). Found by bisection on τ,
    bracketed around ``tau_max`` (the T/2 estimate): the first loss of stability near
    it. On the designs tested the two agree within 2 %, except the paper's ψ (crossing
    at 556 rad/s, ωT = 0.56: 4.92 ms by T/2, 5.16 ms sampled).

and the same numbers for the PD baseline (the same gains, absorbers removed:
:meth:`vdva_design.config.Design.without_absorbers`). On the jω axis an absorber adds
the real term k_a ω²/(ω² − Ω_k²) to C: positive above Ω_k, tending to k_a, so at a
crossover above Ω_k it raises Re C against the same β1 ω and lowers the phase lead
of C. The tuned designs cross over there (``optimal`` with one absorber: a quadruple
pole at −Ω, k_a = 4 M Ω² against β0 = M Ω²), so the absorbers cost delay margin and
motor-lag tolerance.

For the PD loop alone the lag limit without delay is exact in closed form:
M τ s³ + M s² + β1 s + β0 is Hurwitz iff τ < β1/β0.

Examples
--------
>>> from vdva_design.config import paper_design
>>> from vdva_design.margins import loop_polynomials
>>> r = axis_robustness(paper_design(), "phi")
>>> round(r.delay_margin * 1e3, 2), round(r.delay_margin_left * 1e3, 2)   # ms, T/2 = 0.5 ms
(2.5, 2.0)
>>> round(r.tau_max * 1e3, 2), round(r.tau_max_pd * 1e3, 2)              # ms
(4.32, 4.68)
>>> round(r.tau_max_sampled * 1e3, 2)         # the exact sampled loop, ms
4.33
>>> r.covers(0.004), r.covers(0.005)          # the paper's φ does not tolerate a 5 ms motor
(True, False)
>>> lp = loop_polynomials(paper_design().without_absorbers(), "phi")
>>> tau, _ = lag_limit(lp, 0.0)               # PD, no delay: exactly β1/β0 = 6/900 s
>>> round(tau * 900 / 6, 9)
1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .config import AXES, ConfigError, Design
from .hurwitz import is_hurwitz_exact
from .lti import loop_matrices
from .margins import LoopPolynomials, loop_polynomials
from .model import absorber_zoh_matrix

__all__ = ["AxisRobustness", "axis_robustness", "delay_margin", "design_robustness", "lag_limit",
           "sampled_lag_limit", "sampled_lag_radius"]

#: Grid points per decade of the frequency scans.
_PER_DECADE = 400
#: The scans start this factor below the lowest feature frequency.
_SPAN = 1e4
#: Relative half-widths of the grid refinement around each feature frequency.
_REFINE = np.geomspace(1e-10, 0.5, 120)


@dataclass(frozen=True)
class AxisRobustness:
    """Delay and motor-lag robustness of one axis loop (see the module notes).

    Attributes
    ----------
    axis : str
    sample_delay : float
        T/2, s: the half-sample delay of the controller's sample-and-hold, T = 1/rate.
    motor_time_constant : float
        τ_m, s: the motor lag included in the delay margins (0: none).
    delay_margin : float
        s: the largest pure input delay L(s)/(τ_m s + 1) tolerates, min over its gain
        crossovers of (PM_i mod 360°)/ω_i; 0 when the loop is unstable without delay.
    delay_margin_left : float
        s: ``delay_margin`` − ``sample_delay``, what the sample-and-hold leaves
        (≤ 0: the loop with the lag τ_m and the half-sample delay is unstable).
    crossover : float
        rad/s: the gain crossover where ``delay_margin`` is reached (``nan`` if none).
    tau_max : float
        s: the loop e^{−sT/2} L(s)/(τ s + 1) is stable for every τ in [0, ``tau_max``);
        a root reaches the imaginary axis at τ = ``tau_max`` (0: unstable already
        without lag; ``inf``: no lag destabilises it).
    tau_frequency : float
        rad/s: where that root crosses (``nan`` if ``tau_max`` is 0 or ``inf``).
    delay_margin_pd, delay_margin_pd_left, tau_max_pd : float
        s: the same for the PD baseline (absorbers removed, gains kept).
    tau_max_sampled, tau_max_pd_sampled : float
        s: ``tau_max`` and ``tau_max_pd`` of the exact sampled-data loop
        (:func:`sampled_lag_limit`), no half-sample approximation.
    """

    axis: str
    sample_delay: float
    motor_time_constant: float
    delay_margin: float
    delay_margin_left: float
    crossover: float
    tau_max: float
    tau_frequency: float
    delay_margin_pd: float
    delay_margin_pd_left: float
    tau_max_pd: float
    tau_max_sampled: float
    tau_max_pd_sampled: float

    @property
    def tau_limit(self) -> float:
        """min(``tau_max``, ``tau_max_sampled``), s: the smaller of the two estimates."""
        return min(self.tau_max, self.tau_max_sampled)

    def covers(self, tau_m: float) -> bool:
        """True iff the loop with absorbers is stable at motor time constant ``tau_m`` (s)
        by both estimates: ``tau_m`` < :attr:`tau_limit`."""
        return bool(tau_m < self.tau_limit)

    @property
    def tau_cost(self) -> float:
        """``tau_max_pd`` − ``tau_max``, s: the motor-lag tolerance the absorbers cost."""
        return self.tau_max_pd - self.tau_max


def axis_robustness(design: Design, axis: str, *, motor_time_constant: float = 0.0) -> AxisRobustness:
    """Delay margin and largest motor time constant of ``axis``, with and without absorbers.

    Parameters
    ----------
    design : Design
    axis : str
        One of :data:`~vdva_design.config.AXES`.
    motor_time_constant : float
        τ_m, s, the motor lag included in the delay margins (≥ 0).

    Returns
    -------
    AxisRobustness

    Raises
    ------
    ConfigError
        ``motor_time_constant`` negative, not finite or not a number.
    """
    tau_m = motor_time_constant
    if isinstance(tau_m, bool) or not isinstance(tau_m, int | float) or not (
            math.isfinite(tau_m) and tau_m >= 0.0):
        raise ConfigError("motor_time_constant", f"must be a finite number ≥ 0 s, got {tau_m!r}")
    tau_m = float(tau_m)
    half = 0.5 / float(design.controller.rate)
    lp = loop_polynomials(design, axis)
    lp_pd = loop_polynomials(design.without_absorbers(), axis)
    dm, wc = delay_margin(lp, tau_m)
    dm_pd, _ = delay_margin(lp_pd, tau_m)
    tau, w_tau = lag_limit(lp, half)
    tau_pd, _ = lag_limit(lp_pd, half)
    pd = design.without_absorbers()
    return AxisRobustness(axis=axis, sample_delay=half, motor_time_constant=tau_m,
                          delay_margin=dm, delay_margin_left=dm - half, crossover=wc,
                          tau_max=tau, tau_frequency=w_tau, delay_margin_pd=dm_pd,
                          delay_margin_pd_left=dm_pd - half, tau_max_pd=tau_pd,
                          tau_max_sampled=sampled_lag_limit(design, axis, estimate=tau),
                          tau_max_pd_sampled=sampled_lag_limit(pd, axis, estimate=tau_pd))


def design_robustness(design: Design, motor_time_constant: float = 0.0) -> dict[str, AxisRobustness]:
    """:func:`axis_robustness` of every axis, in :data:`~vdva_design.config.AXES` order."""
    return {a: axis_robustness(design, a, motor_time_constant=motor_time_constant) for a in AXES}


def delay_margin(lp: LoopPolynomials, tau: float = 0.0) -> tuple[float, float]:
    """Delay margin of L(s)/(τ s + 1), s, and the crossover where it is reached, rad/s.

    Parameters
    ----------
    lp : LoopPolynomials
        The loop L (:func:`vdva_design.margins.loop_polynomials`).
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
    for x in _roots(gain, w, (mag_n - mag_d) / (mag_n + mag_d)):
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


def sampled_lag_radius(design: Design, axis: str, tau: float) -> float:
    """Spectral radius of the loop of ``axis`` sampled at the controller rate, motor lag τ (s).

    State (e, ė, η_1, η̇_1, …, f): plant M ë = f with τ ḟ = v − f and v held over T
    (the exact ZOH in closed form), v_k = K z_k with K the v row of the
    model's loop (:func:`vdva_design.lti.loop_matrices`), each absorber stepped by
    :func:`vdva_design.model.absorber_zoh_matrix`. Stable iff < 1.

    Parameters
    ----------
    design : Design
    axis : str
    tau : float
        Motor time constant, s (> 0).

    Returns
    -------
    float
        Dimensionless.
    """
    return _sampled_map(design, axis)(tau)


def sampled_lag_limit(design: Design, axis: str, *, estimate: float | None = None) -> float:
    """The largest motor time constant, s, for which the exact sampled loop stays stable.

    Bisection (relative width 1e-7) on :func:`sampled_lag_radius` < 1, from a bracket
    [estimate/1.25, 1.25·estimate] around the T/2 estimate (:func:`lag_limit`), widened
    by factors of 2 until it brackets a loss of stability.

    Parameters
    ----------
    design : Design
    axis : str
    estimate : float, optional
        The T/2 estimate, s (computed when not given).

    Returns
    -------
    float
        s; 0 when the loop is unstable at the smallest lag tried (estimate/1e3, or
        the estimate is 0), ``inf`` when still stable at 1e3 × the estimate.
    """
    if estimate is None:
        estimate = lag_limit(loop_polynomials(design, axis), 0.5 / float(design.controller.rate))[0]
    if not (estimate > 0 and math.isfinite(estimate)):
        return float(estimate) if estimate == math.inf else 0.0

    radius = _sampled_map(design, axis)

    def stable(t):
        return radius(t) < 1.0

    lo, hi = estimate / 1.25, estimate * 1.25
    while not stable(lo):
        lo, hi = lo / 2.0, lo
        if lo < estimate * 1e-3:
            return 0.0
    while stable(hi):
        lo, hi = hi, hi * 2.0
        if hi > estimate * 1e3:
            return math.inf
    while hi - lo > 1e-7 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


# --------------------------------------------------------------------------- internals

def _sampled_map(design: Design, axis: str):
    """τ ↦ spectral radius of the one-period map of :func:`sampled_lag_radius`.

    The absorber rows do not depend on τ and are built once.
    """
    A, _B, C = loop_matrices(design, axis)
    T, n, M = 1.0 / float(design.controller.rate), A.shape[0], design.vehicle.axis_inertia(axis)
    base = np.zeros((n + 1, n + 1))                    # (e, ė, η_1, η̇_1, …, f)
    for k, ab in enumerate(design.axes[axis].absorbers):
        i = 2 + 2 * k
        Z = absorber_zoh_matrix(ab.omega, T)           # columns (η, η̇, e)
        base[i:i + 2, i:i + 2] += Z[:, :2]
        base[i:i + 2, 0] += Z[:, 2]
    rows = (0, 1, n)
    K = C[1]

    def radius(tau: float) -> float:
        E = _lag_zoh(M, tau, T)
        phi = base.copy()
        for i, r in enumerate(rows):
            for j, c in enumerate(rows):
                phi[r, c] += E[i, j]
            phi[r, :n] += E[i, 3] * K
        return float(np.max(np.abs(np.linalg.eigvals(phi))))

    return radius


def _lag_zoh(M: float, tau: float, T: float) -> np.ndarray:
    """One period of M ë = f, τ ḟ = v − f with v held: rows e, ė, f; columns e, ė, f, v.

    The exact zero-order hold in closed form, with x = T/τ and the functions
    φ_k(x) = Σ_j (−x)^j/(j + k)! (:func:`_phi`): the matrix exponential without
    its cancellation at τ ≫ T.
    """
    x = T / tau
    p1, p2, p3 = _phi(1, x), _phi(2, x), _phi(3, x)
    return np.array([[1.0, T, T * T * p2 / M, T * T * x * p3 / M],
                     [0.0, 1.0, T * p1 / M, T * x * p2 / M],
                     [0.0, 0.0, math.exp(-x), x * p1]])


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


def _roots(fn, w: np.ndarray, vals: np.ndarray) -> list[float]:
    """Roots of ``fn`` bracketed by sign changes of ``vals`` on ``w``, polished by brentq."""
    s = np.sign(vals)
    out = []
    for i in np.flatnonzero(s[:-1] * s[1:] < 0):
        a, b = float(w[i]), float(w[i + 1])
        out.append(float(brentq(fn, a, b, xtol=1e-15 * b, rtol=4 * np.finfo(float).eps)))
    return sorted(set(out))
