"""Baseline controllers on one feedback-linearised axis, tuned by one fairness rule.

Each axis of the feedback-linearised loop (proof 1) is the plant M ë = v + f, P(s) =
1/(M s²), with M = m (x, y, z, kg) or J (φ, θ, ψ, kg·m²), f the disturbance (N or N·m)
and e the error (m or rad). vdva's controller on it is the PD of Eq. 14 plus absorbers,
v = −C(s) e with C(s) = β0 + β1 s + Σ_k k_a,k s²/(s² + Ω_k²)
(:func:`vdva_design.analysis.linear_loop.open_loop_transfer`). The baselines here are
other C(s) on the same plant, with the same sign convention v = −C(s) E(s):

* ``pid``: C = kp + ki/s + kd s/(1 + s/(N ωc)) (filtered derivative);
* ``pid-notch``: the same PID behind a biquad notch at Ω on the measurement;
* ``pid-peak``: the same PID times the inverse notch on the control path
  (:mod:`~vdva_design.analysis.resonant_designs`);
* ``pr``: proportional-resonant, its poles placed as vdva's are
  (:mod:`~vdva_design.analysis.resonant_designs`);
* ``adrc``: linear ADRC, an extended-state observer of bandwidth ωo (Gao);
* ``dob``: a PD with a disturbance observer, Q(s) = 1/(τ s + 1)^k.

All are linear, on the *linearised* axis: they replace Eq. 14's v after the feedback
linearisation of Eq. 13, as vdva's PD and absorbers do. Anti-windup (PID, PR) and the
observer's liftoff/saturation guard (ADRC, DOB) act only when v saturates; they are a
simulation matter and have no effect on these linear loops, so they are not modelled here
(in flight: :mod:`vdva_design.model.baseline_law`, conditional integration of C's pole at 0).

Examples
--------
>>> from vdva_design.design import paper_design
>>> pid = tune_pid(paper_design(), "x")
>>> round(pid.omega_c, 4), pid.n
(5.1026, 10.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.optimize import brentq

from vdva_design.analysis.grid_search import bracketed_roots
from vdva_design.analysis.margins import loop_margins
from vdva_design.design import Design

__all__ = ["ADRC_OBSERVER_RATIO", "BAND_SPAN", "BASELINES", "DOB_FILTER_RATIO", "FAIRNESS", "NOTCH_Q",
           "PID_FILTER_N", "Adrc", "Controller", "DisturbanceObserver", "Pid", "PidNotch",
           "fair_crossover", "loop_crossover", "tune_adrc", "tune_dob", "tune_pid", "tune_pid_notch"]

#: The band around Ω where the worst attenuation is taken, as multiples of Ω.
BAND_SPAN = (0.9, 1.1)
#: Derivative-filter ratio N of the PID: the filter pole is at N·ωc.
PID_FILTER_N = 10.0
#: Quality factor of the measurement notch (−3 dB width Ω/Q).
NOTCH_Q = 5.0
#: ADRC observer bandwidth ωo as a multiple of its controller bandwidth (Gao: 3–5).
ADRC_OBSERVER_RATIO = 4.0
#: DOB Q-filter bandwidth 1/τ as a multiple of its PD's pole frequency a (τ = 1/(4 a)).
DOB_FILTER_RATIO = 4.0

#: The fairness rule, stated once and used by every tuner of this module.
FAIRNESS = (
    "One rule for every controller, vdva included. (1) Same bandwidth: the base loop "
    "L(s) = C(s)/(M s^2), broken at the plant input, without actuator lag and without its "
    "frequency-selective term (notch, peak, resonant term; vdva's absorbers), crosses |L(jw)| = 1 "
    "at the same frequency wc as vdva's absorbers-off loop (beta0 + beta1 s)/(M s^2) of the same "
    "axis. Each baseline has one free frequency scale, solved to 1e-12 for that crossover; its other "
    "ratios are fixed and stated (PID: three closed-loop poles at -a with an ideal derivative, "
    "derivative filter at 10 wc; pid-notch: that PID behind an ideal biquad notch, Q = 5, on the "
    "measurement, where flight stacks put it; pid-peak: that PID times the inverse notch, Q = 5, "
    "40 dB, on the control path; PR: tuned as vdva is, by pole placement with vdva's ideal "
    "derivative, a PD double pole at -a and the resonant pair at |p| = Omega, its damping optimised "
    "for the worst attenuation over Omega +- 10 % with M_s <= 2; ADRC: kp = wa^2, kd = 2 wa, "
    "wo = 4 wa, b0 = 1/M; DOB: PD with a double pole at -a, Q = 1/(tau s + 1)^2, tau = 1/(4 a)). "
    "The frequency-selective terms are added at the axis's absorber frequency Omega, as vdva adds "
    "its absorbers to its PD. (2) One robustness bound: the loop the vehicle has (actuator lag, "
    "the hold's T/2) is stable, continuous and sampled, with M_s <= 2. A row that meets both is "
    "within the rule; one that does not says which part it breaks, vdva's rows included (vdva's "
    "design is not changed to meet it). Equal crossover means equal speed of response and equal "
    "exposure to sensor noise and unmodelled dynamics above wc, so the comparison is of how each "
    "spends the same bandwidth.")


class Controller:
    """What every baseline shares: C(s) as a python-control transfer function."""

    def transfer(self) -> ct.TransferFunction:
        """C(s) from e to −v, N/m or N·m/rad (``polynomials()`` as a python-control tf)."""
        return ct.tf(*self.polynomials(), name=self.name)


@dataclass(frozen=True)
class Pid(Controller):
    """PID on the axis: C(s) = kp + ki/s + kd s/(1 + s/(N ωc)).

    Attributes
    ----------
    kp : float
        Proportional gain, N/m or N·m/rad.
    ki : float
        Integral gain, N/(m·s) or N·m/(rad·s).
    kd : float
        Derivative gain, N·s/m or N·m·s/rad.
    n : float
        Derivative-filter ratio N (dimensionless): the filter pole is at N·ωc.
    omega_c : float
        The fair crossover ωc, rad/s (:func:`fair_crossover`).
    name : str
        The row name in the comparison.
    jw_frequencies : tuple of float
        Frequencies of C's poles or zeros on the jω axis, rad/s (every class has them).
    """

    kp: float
    ki: float
    kd: float
    n: float
    omega_c: float
    name: str = "pid"
    jw_frequencies: tuple[float, ...] = ()

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of C(s), highest power first.

        C = [kd s² + kp s (1 + s/ωf) + ki (1 + s/ωf)] / [s (1 + s/ωf)], ωf = N ωc.
        """
        wf = self.n * self.omega_c
        num = np.polyadd(np.polyadd([self.kd, 0.0, 0.0], np.polymul([self.kp, 0.0], [1 / wf, 1])),
                         np.polymul([self.ki], [1 / wf, 1.0]))
        return num, np.polymul([1.0, 0.0], [1 / wf, 1.0])


@dataclass(frozen=True)
class PidNotch(Controller):
    """The PID of :class:`Pid` behind a biquad notch at Ω on the measurement path.

    N(s) = (s² + (d/Q) Ω s + Ω²)/(s² + (Ω/Q) s + Ω²): |N(jΩ)| = d (the depth,
    d = 10^(−depth_db/20); ``inf`` dB is the ideal notch, d = 0), −3 dB width ≈ Ω/Q.

    Attributes
    ----------
    pid : Pid
    omega : float
        Notch frequency Ω, rad/s.
    q : float
        Quality factor Q (dimensionless).
    depth_db : float
        Depth at Ω, dB (``inf``: the zeros on the jω axis).
    """

    pid: Pid
    omega: float
    q: float = 5.0
    depth_db: float = math.inf
    name: str = "pid-notch"

    @property
    def jw_frequencies(self) -> tuple[float, ...]:
        """Frequencies of C's poles or zeros on the jω axis, rad/s (Ω for the ideal notch)."""
        return (self.omega,) if math.isinf(self.depth_db) else ()

    def notch(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of N(s), highest power first."""
        d = 0.0 if math.isinf(self.depth_db) else 10.0 ** (-self.depth_db / 20.0)
        w = self.omega
        return np.array([1.0, d * w / self.q, w * w]), np.array([1.0, w / self.q, w * w])

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of C_PID(s)·N(s): e → −v through the measurement notch."""
        (nc, dc), (nn, dn) = self.pid.polynomials(), self.notch()
        return np.polymul(nc, nn), np.polymul(dc, dn)


@dataclass(frozen=True)
class Adrc(Controller):
    """Linear ADRC: an extended-state observer of (e, ė, f/M) and a PD on its estimates.

    ESO (Gao's bandwidth parameterisation, observer poles at −ωo): with ë = b0 v + f/M,
    ż1 = z2 + l1 (e − z1), ż2 = z3 + b0 v + l2 (e − z1), ż3 = l3 (e − z1),
    l = (3ωo, 3ωo², ωo³); control v = (−kp z1 − kd z2 − z3)/b0, kp = ωa², kd = 2ωa,
    b0 = 1/M. Eliminating z (the z3 terms cancel in ż2) gives the equivalent feedback
    controller v = −C(s) e:

        C(s) = [(kd l2 + kp l1 + l3) s² + (kd l3 + kp l2) s + kp l3]
               / (b0 s [s² + (kd + l1) s + kd l1 + kp + l2]),

    and, for a reference r in place of e's zero, the 2-DoF prefilter
    v = C_r(s) r − C(s) y with C_r(s) = kp (s³ + l1 s² + l2 s + l3)/(b0 s [same]).

    Attributes
    ----------
    omega_a : float
        Controller bandwidth ωa, rad/s.
    omega_o : float
        Observer bandwidth ωo, rad/s.
    b0 : float
        Input gain 1/M, 1/kg or 1/(kg·m²).
    """

    omega_a: float
    omega_o: float
    b0: float
    name: str = "adrc"
    jw_frequencies: tuple[float, ...] = ()

    def gains(self) -> tuple[float, float, float, float, float]:
        """(kp, kd, l1, l2, l3): 1/s², 1/s, 1/s, 1/s², 1/s³."""
        wa, wo = self.omega_a, self.omega_o
        return wa * wa, 2.0 * wa, 3.0 * wo, 3.0 * wo * wo, wo**3

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of the equivalent C(s) (see the class notes)."""
        kp, kd, l1, l2, l3 = self.gains()
        num = np.array([kd * l2 + kp * l1 + l3, kd * l3 + kp * l2, kp * l3])
        den = self.b0 * np.array([1.0, kd + l1, kd * l1 + kp + l2, 0.0])
        return num, den

    def reference_polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of the 2-DoF reference path C_r(s)."""
        kp, _kd, l1, l2, l3 = self.gains()
        return kp * np.array([1.0, l1, l2, l3]), self.polynomials()[1]


@dataclass(frozen=True)
class DisturbanceObserver(Controller):
    """PD + disturbance observer on the nominal plant Pn = 1/(M s²).

    f̂ = Q(s)[M s² e − v], v = −(kp + kd s) e − f̂, Q = 1/(τ s + 1)^k (k ≥ 2, so that
    Q·Pn⁻¹ = Q M s² is proper). Solving for v: v (1 − Q) = −(C_PD + Q M s²) e, hence

        C(s) = [(kp + kd s)(τ s + 1)^k + M s²] / [(τ s + 1)^k − 1],

    whose denominator has the root s = 0: the observer is an integral action. C is
    improper by one, as a PD is; L = C/(M s²) is strictly proper.

    Attributes
    ----------
    kp : float
        N/m or N·m/rad.
    kd : float
        N·s/m or N·m·s/rad.
    tau : float
        Q-filter time constant τ, s.
    k : int
        Q-filter order (≥ 2).
    mass : float
        The nominal M, kg or kg·m².
    """

    kp: float
    kd: float
    tau: float
    k: int
    mass: float
    name: str = "dob"
    jw_frequencies: tuple[float, ...] = ()

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of the equivalent C(s), highest power first."""
        if self.k < 2:
            raise ValueError("the Q-filter order k must be >= 2 (Q·M s² proper)")
        lag = np.array([1.0])
        for _ in range(self.k):
            lag = np.polymul(lag, [self.tau, 1.0])            # (τ s + 1)^k
        num = np.polyadd(np.polymul([self.kd, self.kp], lag), [self.mass, 0.0, 0.0])
        return num, np.polysub(lag, [1.0])                   # constant term 1 − 1 = 0: s | den


# --------------------------------------------------------------------------- tuning

_MEMO: dict = {}         # memoised crossovers and scales (the retune asks for them hundreds of times)


def fair_crossover(design: Design, axis: str) -> float:
    """ωc: the gain crossover of vdva's absorbers-off loop (β0 + β1 s)/(M s²), rad/s."""
    key = ("wc", repr(design), axis)
    if key not in _MEMO:
        _MEMO[key] = float(max(loop_margins(design.without_absorbers(), axis).crossovers))
    return _MEMO[key]


def tune_pid(design: Design, axis: str, *, n: float = PID_FILTER_N, factor: float = 1.0) -> Pid:
    """The PID of the fairness rule: M s³ + kd s² + kp s + ki = M (s + a)³, a solved.

    kd = 3 M a, kp = 3 M a², ki = M a³ (three closed-loop poles at −a with the ideal
    derivative); the derivative filter at N ωc is then added and a is solved so that
    the loop crosses at ωc (:func:`fair_crossover`). ``factor`` multiplies that a (every
    tuner has it: :mod:`~vdva_design.analysis.baseline_retune` moves it to be stable).
    """
    M, wc = design.vehicle.axis_inertia(axis), fair_crossover(design, axis)

    def make(a):
        return Pid(kp=3 * M * a * a, ki=M * a**3, kd=3 * M * a, n=n, omega_c=wc)
    return make(factor * _solve_scale(make, M, wc, ("pid", n)))


def tune_pid_notch(design: Design, axis: str, omega: float, *, q: float = NOTCH_Q,
                   depth_db: float = math.inf, factor: float = 1.0) -> PidNotch:
    """:func:`tune_pid` behind a notch at ``omega`` (rad/s); the PID is not re-tuned."""
    return PidNotch(pid=tune_pid(design, axis, factor=factor), omega=float(omega), q=q,
                    depth_db=depth_db)


def tune_adrc(design: Design, axis: str, *, ratio: float = ADRC_OBSERVER_RATIO,
              factor: float = 1.0) -> Adrc:
    """ADRC with b0 = 1/M, ωo = ratio·ωa, ωa solved so that the loop crosses at ωc."""
    M, wc = design.vehicle.axis_inertia(axis), fair_crossover(design, axis)

    def make(a):
        return Adrc(omega_a=a, omega_o=ratio * a, b0=1.0 / M)
    return make(factor * _solve_scale(make, M, wc, ("adrc", ratio)))


def tune_dob(design: Design, axis: str, *, k: int = 2, ratio: float = DOB_FILTER_RATIO,
             factor: float = 1.0) -> DisturbanceObserver:
    """DOB: PD kp = M a², kd = 2 M a, τ = 1/(ratio·a), a solved so the loop crosses at ωc.

    τ scales with a, not with ωc: the observer alone (kp = kd = 0) closes a loop
    L = Q/(1 − Q) = 1/((τ s + 1)^k − 1), which for k = 2 crosses at 0.79/τ; with
    τ = 1/(4 ωc) that is 3.1 ωc, so no PD could bring the crossover down to ωc.
    """
    M, wc = design.vehicle.axis_inertia(axis), fair_crossover(design, axis)

    def make(a):
        return DisturbanceObserver(kp=M * a * a, kd=2 * M * a, tau=1.0 / (ratio * a), k=k, mass=M)
    return make(factor * _solve_scale(make, M, wc, ("dob", k, ratio)))


#: Names of the baselines, in table order (``pid-peak`` and ``pr`` are tuned in
#: :mod:`~vdva_design.analysis.resonant_designs`).
BASELINES = ("pid", "pid-notch", "pid-peak", "pr", "adrc", "dob")


def _crossover(num: np.ndarray, den: np.ndarray, M: float, wc: float) -> float:
    """Highest gain crossover of C/(M s²) in [ωc/1e3, 1e3 ωc], rad/s (``nan`` if none)."""
    w = np.geomspace(wc * 1e-3, wc * 1e3, 2401)

    def g(x):
        s = 1j * np.asarray(x, dtype=float)
        return np.log(np.abs(np.polyval(num, s))) - np.log(np.abs(M * s * s * np.polyval(den, s)))
    roots = bracketed_roots(lambda x: float(g(x)), w, g(w))
    return max(roots) if roots else math.nan


def loop_crossover(c, M: float, wc: float) -> float:
    """Highest gain crossover of ``c``'s loop C/(M s²) within 10⁻³..10³ × ``wc``, rad/s."""
    return _crossover(*c.polynomials(), M, wc)


def _solve_scale(make, M: float, wc: float, family: tuple) -> float:
    """The scale a (rad/s) for which ``make(a)``'s loop crosses at ωc (brentq, 1e-12),
    memoised by (``family``: the tuner and its fixed ratios, M, ωc)."""
    def err(log_a):
        return math.log(_crossover(*make(math.exp(log_a)).polynomials(), M, wc) / wc)
    key = ("scale", family, M, wc)
    if key not in _MEMO:
        if len(_MEMO) > 4096:
            _MEMO.clear()
        _MEMO[key] = math.exp(brentq(err, math.log(wc / 30.0), math.log(wc * 3.0), xtol=1e-13,
                                     rtol=1e-12))
    return _MEMO[key]
