"""Resonant baselines tuned as vdva is: poles placed, not gains pinned; the notch on the control path.

By proof 7 (:mod:`vdva_design.proofs.resonant_equivalence`) vdva's C(s) = β0 + β1 s +
k_a s²/(s² + Ω²) *is* a PD plus a phase-compensated resonant term. So the fair resonant
baseline is a PR tuned by the same method, pole placement. With an ideal derivative (as
vdva's β1 s) the PR law

    C(s) = kp + kd s + (a s − b)/(s² + Ω²),   a = k_r cos φ,  b = k_r Ω sin φ,

closes the characteristic polynomial M s²(s² + Ω²) + (kd s + kp)(s² + Ω²) + a s − b =
M s⁴ + kd s³ + (kp + MΩ²) s² + (kd Ω² + a) s + (kp Ω² − b), *linear* in (kp, kd, a, b):
any four poles are placed exactly (:func:`place_pr`). vdva has three gains (β0, β1, k_a)
and the constraint a = 0; placing PR at vdva's own closed-loop poles returns a = 0,
k_r = k_a Ω, φ = 90°: vdva itself (:func:`pr_at_vdva_poles`).

``pr`` (:func:`tune_pr`) places a PD double pole at −α and the resonant pair at |p| = Ω with
damping ζ: (s + α)²(s² + 2ζΩ s + Ω²). α is solved so that the base PD loop (kp + kd s)/(M s²)
crosses at vdva's PD crossover ωc (the fairness rule), and ζ is optimised on a grid
(:data:`PR_ZETAS`) for the smallest worst attenuation over Ω ± 10 % among the tunings whose
loop (actuator lag, hold T/2) keeps M_s ≤ :data:`~vdva_design.analysis.baseline_retune.RETUNE_MS`
(2); when none does, the smallest M_s; when none is stable with the lag, the least unstable
(the retune of :mod:`~vdva_design.analysis.baseline_retune` then moves α, as for every
baseline). The internal model (the poles ±jΩ of C) is kept at
every ζ, so the attenuation at Ω is exact for every member.

``pr-adaptive`` (:func:`adaptive_pr_frozen`) is ``pr`` with its resonant term moved to the
disturbance's frequency ω' (known exactly) and re-placed there, analysed frozen at each ω'
of Ω ± 10 % — a linear analysis only (the rate of change is not analysed; vdva's rotor-driven
absorbers are the same construction, proof 7, and :mod:`~vdva_design.analysis.adaptive_range`
analyses theirs).

``pid-peak`` (:class:`PidPeak`) is the notch moved to where it can reject a force: the
inverse biquad N⁻¹ (a peak filter) in series with the PID on the control path, so that the
*sensitivity* carries the notch: E/F = P N/(N + P C), ≈ d/C at Ω (d the depth). A notch
literally on the control output instead of the measurement changes nothing in a SISO loop
(the same L = P C N), which is why flight stacks' notches, wherever in the loop, cannot
reject a force at Ω.

Examples
--------
>>> from vdva_design.design import paper_design
>>> design = paper_design()
>>> c, absorber = pr_at_vdva_poles(design, "x"), design.axes["x"].absorbers[0]
>>> round(math.degrees(c.phase), 6), round(c.kr / (absorber.mass * absorber.omega**3), 9)
(90.0, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from vdva_design.analysis.baseline_designs import (
    BAND_SPAN,
    NOTCH_Q,
    Controller,
    Pid,
    fair_crossover,
    tune_pid,
)
from vdva_design.analysis.linear_loop import open_loop_transfer
from vdva_design.design import Design

__all__ = ["PEAK_DEPTH_DB", "PR_MS_BOUND", "PR_ZETAS", "AdaptivePr", "PidPeak", "ProportionalResonant",
           "adaptive_pr_frozen", "place_pr", "pr_at_vdva_poles", "tune_pid_peak", "tune_pr"]

#: Depth of the control-path notch at Ω, dB (ArduPilot's harmonic notch default, 40 dB).
PEAK_DEPTH_DB = 40.0
#: Damping ratios ζ of the resonant pair the ``pr`` optimiser tries.
PR_ZETAS = tuple(float(z) for z in np.geomspace(0.01, 0.9, 25))
#: The M_s bound the optimiser holds (the one bound of the fairness rule).
PR_MS_BOUND = 2.0
_GRID = 2001             # log-spaced points of the optimiser's M_s, 10⁻³..10³ × Ω


@dataclass(frozen=True)
class ProportionalResonant(Controller):
    """PD + resonant term at Ω, on the feedback-linearised axis.

    C(s) = kp + kd s/(1 + s/(N ωc)) + R(s); ideal R = kr (s cos φ − Ω sin φ)/(s² + Ω²)
    (poles on the jω axis: the internal model of a sinusoid at Ω), damped
    R = kr·2ωr (s cos φ − Ω sin φ)/(s² + 2ωr s + Ω²) (``omega_r`` > 0, rad/s). φ = 0 is the
    plain PR term; φ ≠ 0 is the phase-compensated resonant term (Yepes et al., IEEE TPEL
    2010). Near s = jΩ the ideal R ≈ (kr/2) e^{jφ}/(s − jΩ), so a small kr moves the
    closed-loop pole from jΩ by δ = −(kr/2) e^{jφ} G0(jΩ), G0 = 1/(M s² + C_PD) the
    base loop's E/F: the plain term (φ = 0) is stable iff Re G0(jΩ) > 0, i.e. Ω below the
    base loop's resonance; φ = −arg G0(jΩ) moves the pole straight left at any Ω.
    (vdva's absorber k s²/(s² + Ω²) = k − kΩ²/(s² + Ω²) is the case φ = 90°, kr = kΩ:
    δ = −(kΩ/2) j G0, stable since Im G0(jΩ) < 0 for any PD with β1 > 0.)

    Attributes
    ----------
    kp, kd, n, omega_c : float
        As :class:`Pid` (kd filtered at N ωc; ``n`` = inf: the ideal derivative, as vdva's β1 s).
    kr : float
        Resonant gain, N/(m·s) or N·m/(rad·s) for the ideal term (as ki), N/m for the damped.
    omega : float
        Ω, rad/s.
    omega_r : float
        Damping bandwidth ωr of the resonant term, rad/s (0: ideal).
    phase : float
        Phase compensation φ, rad (0: the plain PR term).
    """

    kp: float
    kd: float
    n: float
    omega_c: float
    kr: float
    omega: float
    omega_r: float = 0.0
    phase: float = 0.0
    name: str = "pr"

    @property
    def jw_frequencies(self) -> tuple[float, ...]:
        """Frequencies of C's poles or zeros on the jω axis, rad/s (Ω for the ideal term)."""
        return (self.omega,) if self.omega_r == 0.0 else ()

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of C(s), highest power first."""
        w = self.omega
        inv_wf = 0.0 if math.isinf(self.n) else 1.0 / (self.n * self.omega_c)   # inf: ideal
        res_den = np.array([1.0, 2.0 * self.omega_r, w * w])
        gain = self.kr if self.omega_r == 0.0 else self.kr * 2.0 * self.omega_r
        res_num = gain * np.array([math.cos(self.phase), -w * math.sin(self.phase)])
        pd_num = np.polyadd(np.polymul([self.kp], [inv_wf, 1.0]), [self.kd, 0.0])
        pd_den = np.array([inv_wf, 1.0])
        num = np.polyadd(np.polymul(pd_num, res_den), np.polymul(res_num, pd_den))
        return np.trim_zeros(num, "f"), np.trim_zeros(np.polymul(pd_den, res_den), "f")


@dataclass(frozen=True)
class PidPeak(Controller):
    """The PID of :class:`~vdva_design.analysis.baseline_designs.Pid` times the inverse notch.

    C(s) = C_PID(s)·(s² + (Ω/Q) s + Ω²)/(s² + (d/Q) Ω s + Ω²), d = 10^(−depth_db/20):
    gain 1/d at Ω, 1 far from it; the loop's sensitivity has depth ≈ d at Ω.

    Attributes
    ----------
    pid : Pid
    omega : float
        Ω, rad/s.
    q : float
        Quality factor Q (dimensionless).
    depth_db : float
        Depth of the sensitivity notch at Ω, dB (finite).
    """

    pid: Pid
    omega: float
    q: float = NOTCH_Q
    depth_db: float = PEAK_DEPTH_DB
    name: str = "pid-peak"
    jw_frequencies: tuple[float, ...] = ()

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of C(s), highest power first."""
        d, w = 10.0 ** (-self.depth_db / 20.0), self.omega
        (nc, dc) = self.pid.polynomials()
        return (np.polymul(nc, [1.0, w / self.q, w * w]),
                np.polymul(dc, [1.0, d * w / self.q, w * w]))


def tune_pid_peak(design: Design, axis: str, omega: float, *, factor: float = 1.0) -> PidPeak:
    """:func:`~vdva_design.analysis.baseline_designs.tune_pid` (crossover ωc) times the inverse
    notch at ``omega`` (rad/s), Q = :data:`NOTCH_Q`, depth :data:`PEAK_DEPTH_DB`."""
    return PidPeak(pid=tune_pid(design, axis, factor=factor), omega=float(omega))


def place_pr(M: float, omega: float, poles, *, omega_c: float = math.nan,
             name: str = "pr") -> ProportionalResonant:
    """The PR (ideal derivative) whose closed loop on M s² has the four ``poles`` (1/s).

    Solves M s⁴ + kd s³ + (kp + MΩ²) s² + (kd Ω² + a) s + (kp Ω² − b) = M Π(s − p_i) for
    (kp, kd, a, b) (module notes); k_r = √(a² + (b/Ω)²), φ = atan2(b/Ω, a).
    """
    c = np.real(np.poly(np.asarray(poles, dtype=complex)))          # 1, c3, c2, c1, c0
    kd = M * c[1]
    kp = M * c[2] - M * omega * omega
    a = M * c[3] - kd * omega * omega
    b = kp * omega * omega - M * c[4]
    return ProportionalResonant(kp=float(kp), kd=float(kd), n=math.inf, omega_c=float(omega_c),
                                kr=float(math.hypot(a, b / omega)), omega=float(omega),
                                phase=float(math.atan2(b / omega, a)), name=name)


def pr_at_vdva_poles(design: Design, axis: str) -> ProportionalResonant:
    """:func:`place_pr` at the closed-loop poles of vdva's own loop on ``axis`` (one
    absorber): by proof 7 this is vdva's C(s) itself (kp = β0 + k_a, kd = β1, k_r = k_a Ω,
    φ = 90°), the placement method reproducing it."""
    loop = design.axes[axis]
    if len(loop.absorbers) != 1:
        raise ValueError(f"axis {axis}: placement at vdva's poles takes one absorber")
    L = open_loop_transfer(design, axis)
    char = np.polyadd(np.asarray(L.den[0][0], float), np.asarray(L.num[0][0], float))
    return place_pr(design.vehicle.axis_inertia(axis), loop.absorbers[0].omega, np.roots(char),
                    omega_c=fair_crossover(design, axis), name="pr-vdva")


def _placed(M: float, omega: float, wc: float, zeta: float,
            factor: float) -> ProportionalResonant | None:
    """``pr`` at damping ζ: α solved for the base PD crossover ωc, then times ``factor``;
    None when no α > 0 gives that crossover (the resonant pair alone, 2ζΩ ωc ≥ ωc², already
    crosses above it)."""
    def make(alpha):
        pair = -zeta * omega + 1j * omega * math.sqrt(1.0 - zeta * zeta)
        return place_pr(M, omega, [-alpha, -alpha, pair, pair.conjugate()], omega_c=wc)

    def err(log_alpha):
        c = make(math.exp(log_alpha))       # |kp + j ωc kd| = M ωc²: the base loop crosses at ωc
        return math.log(math.hypot(c.kp, wc * c.kd) / (M * wc * wc))
    lo, hi = math.log(wc * 1e-4), math.log(wc * 10.0)
    if err(lo) > 0.0 or err(hi) < 0.0:
        return None
    return make(factor * math.exp(brentq(err, lo, hi, xtol=1e-13, rtol=1e-12)))


def _loop_metrics(c, M: float, tau: float, delay: float, omega: float) -> tuple[float, float, float]:
    """(max Re(pole) with the lag, M_s with lag and delay, worst band |E/F|)."""
    num, den = c.polynomials()
    q = np.trim_zeros(np.polymul(den, [tau, 1.0]) if tau > 0 else np.asarray(den, float), "f")
    char = np.polyadd(np.polymul([M, 0.0, 0.0], q), num)
    max_real = float(np.max(np.roots(char).real))
    s = 1j * np.geomspace(omega * 1e-3, omega * 1e3, _GRID)
    plant = M * s * s * np.polyval(q, s)
    ms = float(np.max(np.abs(plant / (plant + np.polyval(num, s) * np.exp(-s * delay)))))
    band = 1j * omega * np.linspace(BAND_SPAN[0], BAND_SPAN[1], 201)
    worst = float(np.max(np.abs(np.polyval(q, band) / np.polyval(char, band))))
    return max_real, ms, worst


_MEMO: dict = {}


def _best_zeta(design: Design, axis: str, omega: float) -> float:
    """ζ of :data:`PR_ZETAS` that ``pr`` takes (module notes), memoised per design and axis."""
    key = (repr(design), axis, float(omega))
    if key not in _MEMO:
        M, wc = design.vehicle.axis_inertia(axis), fair_crossover(design, axis)
        tau, delay = float(design.vehicle.motor_time_constant), 0.5 / design.controller.rate
        scored = []
        for z in PR_ZETAS:
            c = _placed(M, omega, wc, z, 1.0)
            if c is None:
                continue
            max_real, ms, worst = _loop_metrics(c, M, tau, delay, omega)
            if max_real >= 0.0:         # unstable with the lag: ranked last, least unstable first
                scored.append((2, max_real, z))
            else:
                scored.append((int(ms > PR_MS_BOUND), worst if ms <= PR_MS_BOUND else ms, z))
        if not scored:
            raise ValueError(f"axis {axis}: no resonant damping in PR_ZETAS places a PR crossing "
                             f"at {wc:.4g} rad/s with Ω = {omega:.4g} rad/s")
        _MEMO[key] = min(scored)[2]
    return _MEMO[key]


def tune_pr(design: Design, axis: str, omega: float, *, factor: float = 1.0) -> ProportionalResonant:
    """``pr``: the resonant pair at |p| = ``omega`` (rad/s) with the optimised ζ, the PD double
    pole at −α for the crossover ωc (module notes); ``factor`` multiplies α (the retune's)."""
    M, wc = design.vehicle.axis_inertia(axis), fair_crossover(design, axis)
    zeta = _best_zeta(design, axis, float(omega))
    c = _placed(M, float(omega), wc, zeta, 1.0)
    return c if factor == 1.0 else _scaled(M, float(omega), c, zeta, factor)


def _scaled(M: float, omega: float, fair: ProportionalResonant, zeta: float,
            factor: float) -> ProportionalResonant:
    """``fair`` with its PD double pole −α moved to −factor·α (the retune's family)."""
    pair = -zeta * omega + 1j * omega * math.sqrt(1.0 - zeta * zeta)
    poles = np.roots(np.polyadd(np.polymul([M, 0.0, 0.0], fair.polynomials()[1]),
                                fair.polynomials()[0]))
    alpha = -float(np.mean([p.real for p in poles if abs(p - pair) > 1e-6 * omega
                            and abs(p - pair.conjugate()) > 1e-6 * omega]))
    return place_pr(M, omega, [-factor * alpha, -factor * alpha, pair, pair.conjugate()],
                    omega_c=fair.omega_c)


@dataclass(frozen=True)
class AdaptivePr:
    """``pr-adaptive`` frozen over a frequency range: the resonant term at the disturbance's ω'.

    Attributes
    ----------
    axis : str
    omega : float
        Nominal Ω, rad/s.
    span : tuple of float
        The range analysed, as multiples of Ω.
    zeta : float
        The resonant pair's damping, ``pr``'s at Ω.
    stable : bool
        Stable (continuous, with the lag) at every frozen ω'.
    worst_sensitivity_peak : float
        The largest M_s over the range (lag and hold T/2), dimensionless.
    worst_attenuation_db : float
        The largest 20 log10 |E/F(jω')| over the range against vdva's PD at ω', dB
        (−∞: the internal model at ω' at every frozen frequency).
    """

    axis: str
    omega: float
    span: tuple[float, float]
    zeta: float
    stable: bool
    worst_sensitivity_peak: float
    worst_attenuation_db: float


def adaptive_pr_frozen(design: Design, axis: str, omega: float, *, points: int = 9) -> AdaptivePr:
    """``pr`` re-placed at each of ``points`` frequencies ω' over :data:`BAND_SPAN` × ``omega``
    (rad/s), frozen (module notes): its worst M_s and its attenuation at ω' against vdva's PD."""
    M, wc = design.vehicle.axis_inertia(axis), fair_crossover(design, axis)
    tau, delay = float(design.vehicle.motor_time_constant), 0.5 / design.controller.rate
    zeta = _best_zeta(design, axis, float(omega))
    loop = design.axes[axis]
    stable, ms_worst, att = True, 0.0, -math.inf
    for w in np.linspace(BAND_SPAN[0], BAND_SPAN[1], points) * omega:
        c = _placed(M, float(w), wc, zeta, 1.0)
        if c is None:
            stable = False
            continue
        max_real, ms, _ = _loop_metrics(c, M, tau, delay, float(w))
        stable, ms_worst = stable and max_real < 0.0, max(ms_worst, ms)
        num, den = c.polynomials()
        s = 1j * w
        q = np.polymul(den, [tau, 1.0]) if tau > 0 else den
        e = abs(np.polyval(q, s) / (M * s * s * np.polyval(q, s) + np.polyval(num, s)))
        e_pd = abs((tau * s + 1) / (M * s * s * (tau * s + 1) + loop.beta0 + loop.beta1 * s))
        att = max(att, -math.inf if e < 1e-10 * e_pd else 20.0 * math.log10(e / e_pd))
    return AdaptivePr(axis=axis, omega=float(omega), span=BAND_SPAN, zeta=zeta, stable=stable,
                      worst_sensitivity_peak=ms_worst, worst_attenuation_db=att)
