r"""A frequency estimator for absorbers that follow the disturbance: SOGI-FLL, discrete.

A second-order generalised integrator (SOGI) with a frequency-locked loop (FLL), after
P. Rodríguez, A. Luna, I. Candela, R. Mujal, R. Teodorescu, F. Blaabjerg, "Multiresonant
frequency-locked loop for grid synchronization of power converters under distorted grid
conditions", IEEE Trans. Ind. Electron. 58(1), 127–138, 2011. Continuous form, input v:

.. math::
    \dot v' = ω'\,[k (v - v') - q v'], \qquad \dot{(q v')} = ω' v', \qquad
    \dot ω' = -Γ \frac{k\,ω'}{v'^2 + (q v')^2}\,(v - v')\, q v' .

v' follows the component of v at ω' (band-pass of bandwidth k ω'), q v' is it delayed by a
quarter period, and the normalised FLL (the k ω'/|v'|² factor) makes the frequency loop
first order with rate Γ near lock, independent of the amplitude: ω' − Ω ≈ e^{−Γ t}(ω'_0 − Ω).
The normalisation takes the larger of |v'|² and its low-passed value (``power``, time
constant ``lock_time``), so a *fading* signal slows the FLL in proportion to its fall: the
ring-down of a loop's own modes after the disturbance stops cannot drag ω' away.

**Defined once.** :func:`sogi_fll_step`, in CasADi, is the one definition of a period: the
step (:mod:`vdva_design.model.estimating_absorbers`: the C, the simulator) builds it, the
reference :func:`estimate` evaluates it (:func:`sogi_fll_function`). An absorber's settings,
its defaults resolved: :func:`~vdva_design.model.estimator_defaults.absorber_estimator`. State
:data:`ESTIMATOR_STATE` (zero: at rest at the nominal Ω, holding); inputs :data:`FLL_INPUTS`.

The discrete update (period T): the SOGI state (v', qv') is advanced by the exact map of its
linear dynamics at the current ω' for the input extrapolated linearly from the last two
samples (:func:`sogi_advance`) — with M = [[−k, −1], [1, 0]] and τ = ω'T,
Φ = e^{Mτ} = e^{−kτ/2}[cos(bτ) I + sin(bτ)/b (M + (k/2) I)], b = √(1 − k²/4) (0 < k < 2) — so
the SOGI has no discretisation error of its own at any ω'T, then ω' by one explicit step of
the FLL, clamped to [ω_min, ω_max] (ω_max below the Nyquist limit π/T). The map's functions
of τ are power series truncated where their proved remainder is below half an ulp, over the
declared range τ ≤ ω_max·T (:mod:`vdva_design.model.small_angle`, the step's
:class:`~vdva_design.model.small_angle.AngleSpan`): the step calls no libm function for them.
The FLL's denominator and the error's normalisation are floored at ``amplitude_min`` (its
square for the denominator): inactive whenever the FLL moves (the amplitude is then at least
``amplitude_min``), it keeps the branch not taken finite.

The gate: the FLL adapts only on evidence of a tone. The amplitude √(v'² + (qv')²) at
least ``gate_amplitude`` (by default :data:`GATE_RATIO` × ``amplitude_min``) is evidence at
once; an amplitude between ``amplitude_min`` and it must last ``gate_periods`` periods 2π/ω'
(``fllevidence`` counts them; it restarts from zero whenever the amplitude falls below
``amplitude_min``). Short of that ω' is held and ``holding`` is set, so the transients a
manoeuvre puts into the observer (a few cycles of a few thousandths of a newton on the
paper's vehicle) cannot walk the estimate to its clamp before any disturbance acts.

Lock and hold: the normalised error |v − v'|/amplitude is low-passed with time constant
``lock_time``; the estimator is *locked* while it is tracking, not frozen, and that error is
below ``lock_threshold`` (:func:`sogi_fll_flags`). The amplitude √(v'² + (qv')²) below
``amplitude_min`` means the signal has vanished: ω' is *held* (no FLL update) and ``holding`` is
set. That alone would be too late: when the signal stops, the SOGI rings down over about 2/(kω')
s, and the FLL, fed ε = −v' with the normalisation 1/|v'|², would move ω' by roughly Γk/4 rad/s
meanwhile. So a locked estimator whose residual jumps above ``loss_ratio`` of the amplitude
freezes ω' at once for ``hold_periods`` periods. While frozen the power filter holds the
amplitude² of that moment: if the amplitude halves against it (a ring-down, however slow: the
closed loop's own modes once the disturbance has gone) the estimator holds, and stays holding
while the amplitude is not rising (the signal's return); if the amplitude is back at that level
first, it resumes at once (a frequency change, not a loss).

Examples
--------
>>> est = SogiFll(period=1e-3, gain=5.0, omega_min=10.0, omega_max=60.0)
>>> t = np.arange(0.0, 4.0, 1e-3)
>>> run = estimate(est, np.sin(30.0 * t), omega0=21.0)     # 30 % low at the start
>>> bool(abs(run.omega[-1] - 30.0) < 0.01 and run.locked[-1])
True
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from vdva_design.design import EstimatorSettings
from vdva_design.model.small_angle import ANY_RANGE, AngleSpan, sogi_series
from vdva_design.validation import validate_estimator_settings

__all__ = [
    "ESTIMATOR_STATE",
    "FLL_INPUTS",
    "FLL_PARAMETERS",
    "GATE_RATIO",
    "EstimatorRun",
    "SogiFll",
    "estimate",
    "fll_inputs",
    "fll_numbers",
    "lock_readout",
    "sogi_advance",
    "sogi_fll_estimate",
    "sogi_fll_flags",
    "sogi_fll_function",
    "sogi_fll_step",
]

#: The estimator's state entries, in order (in the step suffixed ``_<axis>_<k>``; their
#: meanings and units: :mod:`vdva_design.model.estimating_absorbers`).
ESTIMATOR_STATE = ("sogiv", "sogiqv", "flldomega", "fllfit", "fllpower", "sogilast",
                   "fllfrozen", "flltrack", "fllevidence")
#: The SOGI-FLL's parameters beyond the range, in order, with their meaning and unit
#: (:func:`fll_numbers` gives their values).
FLL_PARAMETERS = {
    "fllgain": "FLL rate Gamma near lock, 1/s",
    "sogik": "SOGI damping k, -",
    "fllampmin": "smallest force amplitude tracked (below: hold), N or N m",
    "flllock": "lock threshold of the filtered normalised error, -",
    "fllalpha": "period / lock_time of the lock and power filters, -",
    "fllloss": "residual over amplitude that freezes the estimate at once, -",
    "fllhold": "freeze periods * 2 pi / period: frozen count = this / omega' (ceil of it steps), rad/s",
    "fllgateamp": "amplitude that is evidence of a tone at once, N or N m",
    "fllgate": "periods 2 pi/omega' a smaller amplitude above fllampmin must last to be evidence, -",
}
#: Every input of :func:`sogi_fll_step` but the state and the signal: the nominal Ω (where
#: δω = 0), the clamp [omega_min, omega_max] (rad/s), the period T (s), :data:`FLL_PARAMETERS`.
FLL_INPUTS = ("omega", "omega_min", "omega_max", "period", *FLL_PARAMETERS)


@dataclass(frozen=True)
class SogiFll:
    """Settings of the SOGI-FLL (module notes).

    Attributes
    ----------
    period : float
        T, s (the controller period).
    gain : float
        Γ, 1/s: the FLL's rate near lock (0 < Γ ≤ ω_min·k/2, below the SOGI's bandwidth).
    omega_min, omega_max : float
        The clamp of ω', rad/s; 0 < ω_min < ω_max < π/T.
    k : float
        SOGI damping, 0 < k < 2 (√2: the usual choice, bandwidth k ω').
    amplitude_min : float
        Below it the signal is taken as vanished and ω' is held (unit of the input).
    lock_threshold : float
        Locked while the filtered |v − v'|/amplitude is below it (dimensionless).
    lock_time : float
        Time constant of that filter (and of the amplitude² filter), s.
    loss_ratio : float
        While locked, a residual |v − v'| above this fraction of the amplitude freezes ω'
        (a sudden loss shows there within a sample; 0 < ratio < 1).
    hold_periods : float
        How long ω' stays frozen after such a residual, periods 2π/ω'; the FLL resumes
        after it unless the amplitude has halved meanwhile (then the signal is lost: hold).
    gate_amplitude : float or None
        The amplitude that is evidence of a tone at once (the gate, module notes); None:
        :data:`GATE_RATIO` × ``amplitude_min``.
    gate_periods : float
        How long, in periods 2π/ω', an amplitude between ``amplitude_min`` and the gate
        amplitude must last to be evidence of a tone.
    """

    period: float
    gain: float
    omega_min: float
    omega_max: float
    k: float = math.sqrt(2.0)
    amplitude_min: float = 1e-3
    lock_threshold: float = 0.05
    lock_time: float = 0.2
    loss_ratio: float = 0.3
    hold_periods: float = 2.0
    gate_amplitude: float | None = None
    gate_periods: float = 5.0

    def gate(self) -> float:
        """The amplitude that is evidence of a tone at once (unit of the input)."""
        return GATE_RATIO * self.amplitude_min if self.gate_amplitude is None else self.gate_amplitude


#: The gate's amplitude over ``amplitude_min`` (:attr:`SogiFll.gate_amplitude`'s default): on
#: ``paper-1-moving`` the hover manoeuvre puts up to 10.7 amplitude_min into x's observer
#: (0.0107 N, 3.1 s above amplitude_min: 2.5 periods at 5 rad/s) and 3.6 into z's (3.1
#: periods at 20 rad/s) before any disturbance; 15 and 5 periods keep both out (margins 1.4
#: and 2 on x, 4.2 and 1.6 on z), while a tone of 20 amplitude_min seen 30 % off through the
#: widest SOGI (k = √2, gain 0.94) is evidence at once.
GATE_RATIO = 15.0


def fll_numbers(est: SogiFll) -> list[float]:
    """The values of :data:`FLL_PARAMETERS` for ``est``, in its order (each given by name).

    >>> fll_numbers(SogiFll(period=1e-3, gain=5.0, omega_min=15.0, omega_max=45.0))[:3]
    [5.0, 1.4142135623730951, 0.001]
    """
    value = {"fllgain": est.gain, "sogik": est.k, "fllampmin": est.amplitude_min,
             "flllock": est.lock_threshold, "fllalpha": est.period / est.lock_time, "fllloss": est.loss_ratio,
             "fllhold": est.hold_periods * 2.0 * math.pi / est.period,
             "fllgateamp": est.gate(), "fllgate": est.gate_periods}
    return [value[n] for n in FLL_PARAMETERS]


def fll_inputs(est: SogiFll, omega: float) -> np.ndarray:
    """The :data:`FLL_INPUTS` of ``est`` with nominal Ω = ``omega`` (rad/s), as a vector."""
    return np.array([omega, est.omega_min, est.omega_max, est.period, *fll_numbers(est)])


def sogi_advance(k, tau, x, v, last, span: AngleSpan = ANY_RANGE):
    """The SOGI state after τ = ω'T for the input extrapolated from (``last``, ``v``), CasADi
    or float; ``span``: the range of τ the series are built for.

    The exact map for the input linear over the step, v(t_k + sT) = v_k + s (v_k − v_{k−1}),
    0 ≤ s ≤ 1 (a held input would delay it by T/2 and bias ω' by about ω'T/3), grouped so
    that it keeps its accuracy in float at small τ. With w = (0, k v) the SOGI is
    ẋ = M(x − w) (M(0, 1) = (−1, 0)), so x⁺ = w⁺ + Φ(x − w) − φ₁(Mτ)(0, k)(v − last),
    φ₁(Mτ) = M⁻¹(Φ − I)/τ ≈ I: no term O(1) or O(τ) cancels to an O(τ²) one (the textbook
    Φ x + Γ₀ v + Γ₁ (v − last) does, and loses every digit of float at τ ≈ 1e-3).
    Φ = (1 − h) I + S M and φ₁(Mτ)(0, 1) = (−H₁, S₁ + k H₁) with S = τS₁, h = τH₁ from the
    series of :func:`~vdva_design.model.small_angle.sogi_series`, within their proved bound
    of the exact map (no libm call; :func:`~vdva_design.model.small_angle.sogi_map_bound`).

    >>> x = sogi_advance(math.sqrt(2.0), 0.05, (0.3, -0.2), 0.7, 0.6, AngleSpan(0.05))
    >>> [round(float(c), 12) for c in x]
    [0.340033365464, -0.184013502093]
    """
    s1, h1 = sogi_series(k, tau, span)
    s, h = tau * s1, tau * h1
    phi22 = 1.0 - h
    kdv = k * (v - last)
    y0, y1 = x[0], x[1] - k * v                              # x − (0, k v_k)
    return ((phi22 - k * s) * y0 - s * y1 + h1 * kdv,
            s * y0 + phi22 * y1 + (k * v + kdv) - (s1 + k * h1) * kdv)


def sogi_fll_estimate(p: Mapping, state: Sequence):
    """ω' = clamp(Ω + δω, omega_min, omega_max) of ``state`` (rad/s, CasADi): the estimate
    the step uses. ``p``: :data:`FLL_INPUTS` by name."""
    return ca.fmin(ca.fmax(p["omega"] + state[2], p["omega_min"]), p["omega_max"])


def sogi_fll_flags(p: Mapping, state: Sequence):
    """(the filtered error, holding, locked) of ``state`` as the step reads them (CasADi; the
    flags 0/1): holding while not tracking; locked while tracking, not frozen (the count
    ``fllfrozen`` ≤ 0), with that error below ``flllock``."""
    _sv, _sqv, _domega, fit, _power, _last, frozen, track, _evidence = state
    error = 1.0 - fit
    locked = track * (frozen <= 0.0) * (fit > 1.0 - p["flllock"])      # track is 0 or 1
    return error, 1.0 - track, locked


def sogi_fll_step(p: Mapping, state: Sequence, v, span: AngleSpan = ANY_RANGE):
    """One period T of the estimator with input ``v`` (CasADi): the lock/hold logic, the FLL
    step, the SOGI's exact map (module notes), its branches as selects.

    Parameters
    ----------
    p : mapping
        :data:`FLL_INPUTS` by name (CasADi symbols or numbers).
    state : sequence
        Its nine entries, :data:`ESTIMATOR_STATE`.
    v : CasADi
        The input sample (N or N·m in the controller).
    span : AngleSpan
        The range of τ = ω'T (ω_max·T) and the precision the SOGI's series are built for
        (:mod:`vdva_design.model.small_angle`); the default covers any valid range.

    Returns
    -------
    (ω' used this step, the next nine entries, holding, unlocked): the last two 0/1 (the
    controller's status bits 12 and 13).

    Notes
    -----
    The selects and the logic are written in arithmetic, exact on 0/1 conditions and finite
    values (no branch in the C): and is a product, or the larger, not 1 − c (the state's
    ``flltrack`` is 0 or 1); a select is a condition times a finite value, added (a + c·d is
    a or a + d exactly), or a clamp that leaves an unchanged estimate unchanged. The frozen
    count is real, H/ω' (``fllhold``
    over ω'), decremented each step and frozen while > 0: ceil(H/ω') steps, as an integer
    count, without a ceil (a libm call on the Cortex-M4F). Amplitudes are compared squared;
    one sqrt (an instruction; its libm branch only on a negative or NaN argument, which a
    guarded state's sum of squares is not) normalises the error.
    """
    low, high = p["omega_min"], p["omega_max"]
    sv, sqv, _domega, fit, power, last, frozen, track, evidence = state
    omega = sogi_fll_estimate(p, state)
    tau = omega * p["period"]
    amp2 = sv * sv + sqv * sqv
    err = v - sv
    # frozen after a sudden residual: the power holds the amplitude at that moment, so a
    # ring-down however slow is seen to halve against it
    thawed = frozen <= 0.0
    power_n = power + thawed * (p["fllalpha"] * (amp2 - power))
    frozen0 = ca.fmax(frozen - 1.0, 0.0)
    # the gate: the periods the amplitude has lasted above amplitude_min (at the gate
    # amplitude, the full count at once); short of the count, no evidence of a tone: hold.
    # The count reached this step ends a hold at once: the tone may be steady.
    gate = p["fllgate"]
    evidence_n = (amp2 >= p["fllampmin"] ** 2) * ca.fmin(
        evidence + tau / (2.0 * math.pi) + (amp2 >= p["fllgateamp"] ** 2) * gate, gate)
    tone = evidence_n >= gate                      # fllgate > 0: not without a present amplitude
    rising = power_n < amp2
    # c1 (hold): no tone, or holding, not rising and the count not reached this step
    go = tone * ca.fmax(ca.fmax(track, rising), evidence < gate)          # not c1
    # c2 (freeze): a sudden residual while locked (tracking: not c1 is the tone)
    locked_prev = track * thawed * (fit > 1.0 - p["flllock"])
    c2 = tone * locked_prev * (err * err > p["fllloss"] ** 2 * amp2)
    # c3 (hold): the amplitude halved while frozen, a loss; c4: back above its level, none
    steady = amp2 >= 0.25 * power_n
    tracking = go * ca.fmax(c2, ca.fmax(frozen <= 1.0, steady))          # not (c1 or c3 and not c2)
    # the count stays unless c3 or c4 ends it (a zero count stays zero either way); c2 needs
    # locked_prev, so the count is 0 there and the new one is added
    frozen_n = frozen0 * (1.0 - go * ca.fmax(1.0 - steady, rising)) + c2 * (p["fllhold"] / omega)
    moving = tracking * (frozen_n <= 0.0)
    # normalised by the larger of |v'|² and its low-passed value: a fading force slows it;
    # the floor amplitude_min² is inactive when moving (amp ≥ amplitude_min > 0)
    rate = -p["fllgain"] * p["sogik"] * omega * err * sqv / ca.fmax(
        ca.fmax(amp2, power_n), p["fllampmin"] ** 2)
    omega_n = ca.fmin(ca.fmax(omega + moving * (p["period"] * rate), low), high)
    x0, x1 = sogi_advance(p["sogik"], tau, (sv, sqv), v, last, span)
    # the fit 1 − min(|v − v'|/amplitude, 1), 0 while holding, low-passed (the floor inside
    # the sqrt: its derivative, the linearised step's, is finite at rest)
    ratio = ca.fabs(err) / ca.sqrt(ca.fmax(amp2, p["fllampmin"] ** 2))
    fit_n = fit + p["fllalpha"] * (ca.fmin(tracking, ca.fmax(1.0 - ratio, 0.0)) - fit)
    locked = moving * (fit_n > 1.0 - p["flllock"])
    nxt = [x0, x1, omega_n - p["omega"], fit_n, power_n, v, frozen_n, tracking, evidence_n]
    return omega, nxt, tracking < 0.5, locked < 0.5


def _symbols():
    """(state, p) SX vectors, and their entries as the list and the mapping the law takes."""
    S, P = ca.SX.sym("state", len(ESTIMATOR_STATE)), ca.SX.sym("p", len(FLL_INPUTS))
    return S, P, [S[i] for i in range(S.numel())], {n: P[i] for i, n in enumerate(FLL_INPUTS)}


@cache
def sogi_fll_function(span: AngleSpan = ANY_RANGE) -> ca.Function:
    """:func:`sogi_fll_step` as a ``casadi.Function`` (state[9], v, p[13]) → (the next state,
    its estimate ω' (rad/s), holding, unlocked); ``p``: :data:`FLL_INPUTS` in order; ``span``:
    the range of τ its series are built for."""
    (S, P, s, p), V = _symbols(), ca.SX.sym("v")
    _, nxt, holding, unlocked = sogi_fll_step(p, s, V, span)
    return ca.Function("sogi_fll", [S, V, P],
                       [ca.vertcat(*nxt), sogi_fll_estimate(p, nxt), holding, unlocked],
                       ["state", "v", "p"], ["next", "omega", "holding", "unlocked"])


#: Samples per evaluation of the estimator in :func:`estimate` (its mapaccum, built once).
_CHUNK = 1000


@cache
def _run_function(span: AngleSpan) -> ca.Function:
    """:func:`sogi_fll_function` over :data:`_CHUNK` samples, the state carried."""
    return sogi_fll_function(span).mapaccum("sogi_fll_run", _CHUNK)


@cache
def _readout_function() -> ca.Function:
    """(state[9], p[14]) → (ω', locked, holding): :func:`sogi_fll_estimate`, :func:`sogi_fll_flags`."""
    S, P, s, p = _symbols()
    _, holding, locked = sogi_fll_flags(p, s)
    return ca.Function("sogi_fll_readout", [S, P], [sogi_fll_estimate(p, s), locked, holding])


def lock_readout(est: SogiFll, omega: float, states: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ω' rad/s, locked, holding) of each row of ``states`` (entries :data:`ESTIMATOR_STATE`)
    of an estimator ``est`` of nominal Ω = ``omega``, as the step reads its state."""
    states = np.atleast_2d(np.asarray(states, dtype=float))
    fn = _readout_function().map(states.shape[0])
    w, locked, holding = (np.array(a).ravel() for a in fn(states.T, fll_inputs(est, omega)))
    return w, locked > 0.5, holding > 0.5


@dataclass
class EstimatorRun:
    """:func:`estimate` over a signal: one entry per sample (the state after it).

    Attributes
    ----------
    omega : ndarray
        ω', rad/s.
    amplitude : ndarray
        √(v'² + (qv')²), unit of the input.
    locked, holding : ndarray of bool
    state : ndarray
        The estimator's state, one row per sample (:data:`ESTIMATOR_STATE`).
    """

    omega: np.ndarray
    amplitude: np.ndarray
    locked: np.ndarray
    holding: np.ndarray
    state: np.ndarray

    def lock_time(self, period: float) -> float | None:
        """First time (s) from which the run stays locked to the end; None if it never does."""
        bad = np.flatnonzero(~self.locked)
        if bad.size == 0:
            return 0.0
        return None if bad[-1] + 1 >= self.locked.size else float((bad[-1] + 1) * period)


def estimate(est: SogiFll, signal, omega0: float) -> EstimatorRun:
    """Run the estimator (:func:`sogi_fll_step`) over ``signal`` (samples every T) from rest
    at ω' = ``omega0`` (rad/s, clamped to the range): the nominal Ω of the state is
    ``omega0``. The settings are checked by the config's own validator,
    :func:`~vdva_design.validation.validate_estimator_settings` (a
    :class:`~vdva_design.design.ConfigError` names the field of ``estimator``); the range
    and the period are the absorber's, checked with it."""
    validate_estimator_settings("estimator", EstimatorSettings(
        gain=est.gain, k=est.k, amplitude_min=est.amplitude_min, lock_threshold=est.lock_threshold,
        lock_time=est.lock_time, loss_ratio=est.loss_ratio, hold_periods=est.hold_periods),
        est.omega_min, est.omega_max, est.period)
    signal = np.asarray(signal, dtype=float).ravel()
    n = signal.size
    padded = np.zeros(max(1, -(-n // _CHUNK)) * _CHUNK)     # zeros after the end: causal
    padded[:n] = signal
    p, state, parts = fll_inputs(est, float(omega0)), np.zeros(len(ESTIMATOR_STATE)), []
    run = _run_function(AngleSpan(tau_max=est.omega_max * est.period))     # its declared range
    for i in range(0, padded.size, _CHUNK):
        parts.append([np.array(a) for a in run(state, padded[None, i:i + _CHUNK], p)])
        state = parts[-1][0][:, -1]
    states, omega, holding, unlocked = (np.hstack([o[j] for o in parts])[:, :n] for j in range(4))
    return EstimatorRun(omega.ravel(), np.hypot(states[0], states[1]), unlocked.ravel() < 0.5,
                        holding.ravel() > 0.5, states.T)
