"""Delay margin and the largest motor time constant of each axis loop, with and without absorbers.

The checks judge the loop L(s) = C(s)/(M s²) of Eq. 14 (η eliminated, see
:mod:`vdva_design.analysis.margins`) as if the thrust of Eq. 3 followed the command at once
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
    without delay (exact Routh–Hurwitz, :func:`vdva_design.proofs.routh_hurwitz.is_hurwitz_exact`)
    and ``delay_margin`` > T/2; otherwise ``tau_max`` is 0. No root can sit at
    s = 0 (the characteristic value there is β0 Π Ω_k² > 0) nor at ±jΩ_k (there it
    is N(jΩ_k) ≠ 0), so every loss of stability is one of those crossings.

``tau_max_sampled``
    The same limit for the sampled-data loop itself, without the T/2 approximation:
    plant M ë = f and motor lag τ ḟ = v − f under a zero-order hold (exact, in closed
    form), absorbers stepped exactly with e held (as
    :func:`vdva_design.analysis.checks.sampled_radius`); stable iff the spectral radius of the
    one-period map is below 1 (:func:`sampled_lag_radius`). Found by bisection on τ,
    bracketed around ``tau_max`` (the T/2 estimate): the first loss of stability near
    it. On the designs tested the two agree within 2 %, except the paper's ψ (crossing
    at 556 rad/s, ωT = 0.56: 4.92 ms by T/2, 5.16 ms sampled).

``tau_max_vehicle``
    For φ and θ: the limit of the whole vehicle's hover loop
    (:func:`vdva_design.analysis.hover_lag.hover_lag_limit`): the discrete step linearised
    at hover, x and y acting through the lagged attitude loops (Eqs. 15–16), φ and θ mixed
    by the yaw on the rigid body with the paper's attitude law (up to |ψ| =
    :attr:`~vdva_design.analysis.thresholds.Thresholds.lag_yaw_max`), the hold exact.
    It is what sets the rigid body's onset of divergence (``tests/test_lag_onset.py``:
    the single-axis limits were 1.3–5 times the onset in the vehicles' own scenarios).
    The loop couples x, y, φ and θ; its limit is reported on the attitude axes, whose
    loops carry the rotors' lag (x and y keep their own limit, which it lies below).
    ``inf`` for the other axes (z and ψ the hover loop leaves decoupled).

``tau_limit``, the number the design check compares τ_m with, is the least of the three,
``tau_max_vehicle`` taken at
:attr:`~vdva_design.analysis.thresholds.Thresholds.hover_lag_factor` (0.93: the hover
linearisation does not see a manoeuvre's tilt, which cost up to 6 % on the vehicles measured).

and the same numbers for the PD baseline (the same gains, absorbers removed:
:meth:`vdva_design.design.Design.without_absorbers`). On the jω axis an absorber adds
the real term k_a ω²/(ω² − Ω_k²) to C: positive above Ω_k, tending to k_a, so at a
crossover above Ω_k it raises Re C against the same β1 ω and lowers the phase lead
of C. The tuned designs cross over there (``optimal`` with one absorber: a quadruple
pole at −Ω, k_a = 4 M Ω² against β0 = M Ω²), so the absorbers cost delay margin and
motor-lag tolerance.

For the PD loop alone the lag limit without delay is exact in closed form:
M τ s³ + M s² + β1 s + β0 is Hurwitz iff τ < β1/β0.

Examples
--------
>>> from vdva_design.design import paper_design
>>> from vdva_design.analysis.margins import loop_polynomials
>>> r = axis_robustness(paper_design(), "phi")
>>> round(r.delay_margin * 1e3, 2), round(r.delay_margin_left * 1e3, 2)   # ms, T/2 = 0.5 ms
(2.5, 2.0)
>>> round(r.tau_max * 1e3, 2), round(r.tau_max_pd * 1e3, 2)              # ms
(4.32, 4.68)
>>> round(r.tau_max_sampled * 1e3, 2)         # the exact sampled loop, ms
4.33
>>> round(r.tau_max_vehicle * 1e3, 2)         # the hover loop, |ψ| ≤ 0.5 rad: yaw mixes φ, θ
0.95
>>> r.covers(0.00085), r.covers(0.0009)       # 0.93 of it: the paper's φ and a 0.9 ms motor
(True, False)
>>> lp = loop_polynomials(paper_design().without_absorbers(), "phi")
>>> from vdva_design.analysis.delay_margin import lag_limit
>>> tau, _ = lag_limit(lp, 0.0)               # PD, no delay: exactly β1/β0 = 6/900 s
>>> round(tau * 900 / 6, 9)
1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vdva_design.analysis.delay_margin import delay_margin, lag_limit
from vdva_design.analysis.hover_lag import hover_lag_limit
from vdva_design.analysis.margins import loop_polynomials
from vdva_design.analysis.sampled_lag import sampled_lag_limit
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import AXES, ConfigError, Design

__all__ = [
    "LAG_AXES",
    "MODEL",
    "AxisRobustness",
    "axis_robustness",
    "design_robustness",
    "lag_failure",
    "lag_note",
    "ms",
]


#: The model the motor-lag limits are computed for, in words (failure lines, the report).
MODEL = ("linear loop + first-order motor lag + sample-and-hold; φ, θ: the vehicle's hover "
         f"loop, x and y through them and the yaw to |ψ| = {THRESHOLDS.lag_yaw_max:g} rad")

#: The axes that carry the hover loop's limit (``tau_max_vehicle``): the attitude loops,
#: through which the cascade closes and which the yaw mixes.
LAG_AXES = ("phi", "theta")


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
    tau_max_vehicle, tau_max_pd_vehicle : float
        s: the limit of the vehicle's hover loop
        (:func:`~vdva_design.analysis.hover_lag.hover_lag_limit`) with and without
        absorbers, on :data:`LAG_AXES`; ``inf`` on the others.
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
    tau_max_vehicle: float = math.inf
    tau_max_pd_vehicle: float = math.inf

    @property
    def tau_limit(self) -> float:
        """s: the least of ``tau_max``, ``tau_max_sampled`` and
        :attr:`~vdva_design.analysis.thresholds.Thresholds.hover_lag_factor` × ``tau_max_vehicle``."""
        return min(self.tau_max, self.tau_max_sampled,
                   THRESHOLDS.hover_lag_factor * self.tau_max_vehicle)

    def covers(self, tau_m: float) -> bool:
        """True iff the loop with absorbers is stable at motor time constant ``tau_m`` (s)
        by both estimates: ``tau_m`` < :attr:`tau_limit`."""
        return bool(tau_m < self.tau_limit)

    @property
    def tau_limit_pd(self) -> float:
        """:attr:`tau_limit` of the PD baseline, s."""
        return min(self.tau_max_pd, self.tau_max_pd_sampled,
                   THRESHOLDS.hover_lag_factor * self.tau_max_pd_vehicle)

    def covers_pd(self, tau_m: float) -> bool:
        """True iff the PD baseline (absorbers removed) is stable at ``tau_m`` (s): < :attr:`tau_limit_pd`."""
        return bool(tau_m < self.tau_limit_pd)

    @property
    def tau_cost(self) -> float:
        """``tau_max_pd`` − ``tau_max``, s: the motor-lag tolerance the absorbers cost."""
        return self.tau_max_pd - self.tau_max


def axis_robustness(design: Design, axis: str, *, motor_time_constant: float = 0.0,
                    yaw_max: float | None = None) -> AxisRobustness:
    """Delay margin and largest motor time constant of ``axis``, with and without absorbers.

    Parameters
    ----------
    design : Design
    axis : str
        One of :data:`~vdva_design.design.AXES`.
    motor_time_constant : float
        τ_m, s, the motor lag included in the delay margins (≥ 0).
    yaw_max : float, optional
        Largest |ψ| the vehicle flies at, rad, for ``tau_max_vehicle`` (default
        :attr:`~vdva_design.analysis.thresholds.Thresholds.lag_yaw_max`).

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
    sampled = sampled_lag_limit(design, axis, estimate=tau)
    sampled_pd = sampled_lag_limit(pd, axis, estimate=tau_pd)
    vehicle = vehicle_pd = math.inf
    if axis in LAG_AXES:
        vehicle = hover_lag_limit(design, yaw_max=yaw_max)
        vehicle_pd = hover_lag_limit(pd, yaw_max=yaw_max)
    return AxisRobustness(axis=axis, sample_delay=half, motor_time_constant=tau_m,
                          delay_margin=dm, delay_margin_left=dm - half, crossover=wc,
                          tau_max=tau, tau_frequency=w_tau, delay_margin_pd=dm_pd,
                          delay_margin_pd_left=dm_pd - half, tau_max_pd=tau_pd,
                          tau_max_sampled=sampled, tau_max_pd_sampled=sampled_pd,
                          tau_max_vehicle=vehicle, tau_max_pd_vehicle=vehicle_pd)


def design_robustness(design: Design, motor_time_constant: float = 0.0, *,
                      yaw_max: float | None = None) -> dict[str, AxisRobustness]:
    """:func:`axis_robustness` of every axis, in :data:`~vdva_design.design.AXES` order."""
    return {a: axis_robustness(design, a, motor_time_constant=motor_time_constant,
                               yaw_max=yaw_max) for a in AXES}


def ms(seconds: float) -> str:
    """``seconds`` in ms to 3 significant digits (``inf`` and 0 spelled out).

    >>> ms(0.0043225), ms(float("inf")), ms(0.0)
    ('4.32 ms', 'inf', '0 ms')
    """
    if math.isinf(seconds):
        return "inf"
    return f"{1e3 * seconds:.3g} ms"


def lag_failure(axis: str, tau_m: float, tau_limit: float, tau_limit_pd: float) -> str | None:
    """The failure line of ``axis`` when the vehicle's motor time constant is not covered.

    Parameters
    ----------
    axis : str
    tau_m : float
        The vehicle's τ_m, s (0: not stated, never a failure).
    tau_limit, tau_limit_pd : float
        :attr:`AxisRobustness.tau_limit` and :attr:`AxisRobustness.tau_limit_pd`, s.

    Returns
    -------
    str or None
        None when τ_m is 0 or τ_m < ``tau_limit`` (:meth:`AxisRobustness.covers`). The
        line says whether the PD baseline (same gains, absorbers removed) would
        tolerate τ_m: if so, the absorbers cost the phase.

    Examples
    --------
    >>> from vdva_design.design import paper_design
    >>> r = axis_robustness(paper_design(), "phi")
    >>> line = lag_failure("phi", 0.005, r.tau_limit, r.tau_limit_pd)
    >>> line.split(" (")[0]
    'phi: unstable with the motor lag τ_m = 5 ms: the loop tolerates up to 0.881 ms'
    >>> line.split("); ")[1]
    'the PD baseline (absorbers removed) would not either (0.908 ms): the gains are too fast for this motor'
    >>> lag_failure("phi", 0.00085, r.tau_limit, r.tau_limit_pd) is None
    True
    """
    if not tau_m > 0 or tau_m < tau_limit:
        return None
    pd = (f"the PD baseline (absorbers removed) would tolerate it (up to {ms(tau_limit_pd)}): "
          "the absorbers cost the phase" if tau_m < tau_limit_pd else
          f"the PD baseline (absorbers removed) would not either ({ms(tau_limit_pd)}): "
          "the gains are too fast for this motor")
    return (f"{axis}: unstable with the motor lag τ_m = {ms(tau_m)}: the loop tolerates up to "
            f"{ms(tau_limit)} ({MODEL}); {pd}")


def lag_note(axis: str, tau_m: float, tau_limit: float, factor: float) -> str | None:
    """The quality note of ``axis`` when τ_m (s, > 0) is covered, but by less than ``factor``·τ_m."""
    if not tau_m > 0 or not tau_m < tau_limit or tau_limit >= factor * tau_m:
        return None
    return (f"{axis}: largest tolerated motor time constant {ms(tau_limit)} is within "
            f"{factor:g}× the vehicle's τ_m = {ms(tau_m)} ({MODEL})")
