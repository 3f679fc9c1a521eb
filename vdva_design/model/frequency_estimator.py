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

The discrete update (:func:`estimator_step`, period T): the SOGI state (v', qv') is advanced
by the exact map of its linear dynamics at the current ω' for the input extrapolated
linearly from the last two samples (:func:`sogi_map`, evaluated as :func:`sogi_advance`) — with
M = [[−k, −1], [1, 0]] and τ = ω'T, Φ = e^{−kτ/2}[cos(bτ) I + sin(bτ)/b (M + (k/2) I)],
b = √(1 − k²/4) (0 < k < 2), M⁻¹ = [[0, 1], [−1, −k]] — so the SOGI has no
discretisation error of its own at any ω'T, then ω' by one explicit step of the FLL, clamped to
[ω_min, ω_max] (ω_max below the Nyquist limit π/T).

Lock and hold (:class:`EstimatorState`): the normalised error |v − v'|/amplitude is
low-pass filtered with time constant ``lock_time``; ``locked`` is set while it is below
``lock_threshold``. The amplitude √(v'² + (qv')²) below ``amplitude_min`` means the signal
has vanished: ω' is *held* (no FLL update) and ``holding`` is set. That alone would be too
late: when the signal stops, the SOGI rings down over about 2/(kω') s, and the FLL, fed
ε = −v' with the normalisation 1/|v'|², would move ω' by roughly Γk/4 rad/s meanwhile. So
a locked estimator whose residual jumps above ``loss_ratio`` of the amplitude freezes ω'
at once for ``hold_periods`` periods. While frozen the power filter holds the amplitude² of
that moment: if the amplitude halves against it (a ring-down, however slow: the closed
loop's own modes once the disturbance has gone) the estimator holds, and stays holding
while the amplitude is not rising (the signal's return); if the amplitude is back at that
level first, it resumes at once (a frequency change, not a loss).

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
from dataclasses import dataclass, fields

import numpy as np

from vdva_design.design import Absorber, ConfigError, EstimatorSettings

__all__ = [
    "FLL_RATE",
    "RAMP_RATE",
    "EstimatorRun",
    "EstimatorState",
    "SogiFll",
    "absorber_estimator",
    "estimate",
    "estimator_damping",
    "estimator_rate",
    "estimator_step",
    "initial_state",
    "sogi_map",
    "validate_estimator",
]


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


#: The relative rate of frequency change (1/s) an absorber's estimator defaults are set for:
#: 20 %/s, the ramps of the moving scenarios (issue 13).
RAMP_RATE = 0.2
#: An absorber estimator's default FLL rate Γ, 1/s (RAMP_RATE followed 2 % behind). On
#: paper-1-moving (`optimal` tuning) the least of φ, θ over the model plant and the rigid
#: body: 20.9 dB at Γ = 6.7, 23.8 at 10; 11.9 (rigid body) at the bound k = √2 (Γ = 50 on φ).
FLL_RATE = 10.0


def estimator_rate(s: EstimatorSettings, omega_min: float) -> float:
    """Γ (1/s) of settings ``s`` on a range from ``omega_min`` (rad/s): ``gain``, or
    :data:`FLL_RATE` capped at the bound k·ω_min/2 (k = √2 when ``k`` is None).

    >>> estimator_rate(EstimatorSettings(), 3.5), estimator_rate(EstimatorSettings(), 70.0)
    (2.4748737341529163, 10.0)
    """
    if s.gain is not None:
        return s.gain
    return min(FLL_RATE, 0.5 * (math.sqrt(2.0) if s.k is None else s.k) * omega_min)


def estimator_damping(s: EstimatorSettings, omega_min: float) -> float:
    """k of settings ``s``: ``k``, or the narrowest SOGI the rate Γ allows, 2Γ/ω_min, yet at
    least 8·RAMP_RATE/Γ (a RAMP_RATE ramp followed RAMP_RATE/Γ behind leaves a residual of
    about 2·RAMP_RATE/(kΓ), at most a quarter of the amplitude), and at most √2.

    >>> [round(estimator_damping(EstimatorSettings(), w), 4) for w in (3.5, 70.0, 1000.0)]
    [1.4142, 0.2857, 0.16]
    """
    if s.k is not None:
        return s.k
    rate = estimator_rate(s, omega_min)
    return min(math.sqrt(2.0), max(2.0 * rate / omega_min, 8.0 * RAMP_RATE / rate))


def absorber_estimator(ab: Absorber, period: float) -> SogiFll:
    """The :class:`SogiFll` of a ``source = "estimate"`` absorber ``ab`` at period T (s): its
    :class:`~vdva_design.design.EstimatorSettings` on its declared range, the defaults
    resolved. Γ and k: :func:`estimator_rate`, :func:`estimator_damping`. The loss ratio:
    ``loss_ratio``, or twice the residual 2·RAMP_RATE/(kΓ) of a RAMP_RATE ramp and at least
    0.1. The freeze: ``hold_periods``, and at least ln 4/(π k) periods, twice the time
    ln 4/(k ω') the SOGI's amplitude² takes to fall to a quarter once its input has gone.

    >>> est = absorber_estimator(Absorber(5.0, 1.0, "estimate", omega_min=3.5, omega_max=6.5), 1e-3)
    >>> round(est.gain, 3), round(est.k, 3), round(est.loss_ratio, 3), est.hold_periods
    (2.475, 1.414, 0.229, 2.0)
    """
    s = ab.estimator_settings()
    gain, k = estimator_rate(s, ab.omega_min), estimator_damping(s, ab.omega_min)
    loss = s.loss_ratio if s.loss_ratio is not None else max(0.1, 4.0 * RAMP_RATE / (k * gain))
    return SogiFll(period=period, gain=gain, omega_min=ab.omega_min, omega_max=ab.omega_max, k=k,
                   amplitude_min=s.amplitude_min, lock_threshold=s.lock_threshold,
                   lock_time=s.lock_time, loss_ratio=loss,
                   hold_periods=max(s.hold_periods, math.log(4.0) / (math.pi * k)))


def validate_estimator(est: SogiFll, where: str = "estimator") -> SogiFll:
    """Check every field; :class:`ConfigError` naming the field and its allowed range."""
    for f in fields(SogiFll):
        v = getattr(est, f.name)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ConfigError(f"{where}.{f.name}", f"must be a finite number, got {v!r}")
    if not est.period > 0.0:
        raise ConfigError(f"{where}.period", f"must be in (0, ∞) s, got {est.period:g}")
    checks = [
        ("k", 0.0 < est.k < 2.0, "(0, 2)"),
        ("omega_min", est.omega_min > 0.0, "(0, omega_max) rad/s"),
        ("omega_max", est.omega_min < est.omega_max < math.pi / est.period,
         f"(omega_min = {est.omega_min:g}, π/period = {math.pi / est.period:g}) rad/s"),
        ("gain", 0.0 < est.gain <= 0.5 * est.k * est.omega_min,
         f"(0, k·omega_min/2 = {0.5 * est.k * est.omega_min:g}] 1/s"),
        ("amplitude_min", est.amplitude_min > 0.0, "(0, ∞)"),
        ("lock_threshold", 0.0 < est.lock_threshold < 1.0, "(0, 1)"),
        ("lock_time", est.lock_time >= est.period, f"[period = {est.period:g}, ∞) s"),
        ("loss_ratio", 0.0 < est.loss_ratio < 1.0, "(0, 1)"),
        ("hold_periods", est.hold_periods > 0.0, "(0, ∞) periods"),
    ]
    for name, ok, allowed in checks:
        if not ok:
            raise ConfigError(f"{where}.{name}", f"must be in {allowed}, got {getattr(est, name):g}")
    return est


@dataclass(frozen=True)
class EstimatorState:
    """The estimator's state between steps.

    Attributes
    ----------
    v, qv : float
        SOGI outputs v' and q v' (unit of the input).
    omega : float
        ω', rad/s.
    error : float
        The filtered normalised error (dimensionless).
    locked, holding : bool
    last : float
        The previous input sample (the extrapolation of :func:`sogi_map`).
    power : float
        The low-passed amplitude² (time constant ``lock_time``).
    frozen : int
        Steps left with the FLL frozen after a sudden residual (0: tracking).
    """

    v: float
    qv: float
    omega: float
    error: float = 1.0
    locked: bool = False
    holding: bool = True
    last: float = 0.0
    power: float = 0.0
    frozen: int = 0


def initial_state(est: SogiFll, omega0: float) -> EstimatorState:
    """SOGI at rest, ω' = ``omega0`` clamped to the range, not locked, holding (no signal yet)."""
    return EstimatorState(0.0, 0.0, min(max(float(omega0), est.omega_min), est.omega_max))


def sogi_map(k: float, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Φ, Γ_0, Γ_1): the exact map of the SOGI over τ = ω'T for an input linear in the step.

    x⁺ = Φ x + Γ_0 v_k + Γ_1 (v_k − v_{k−1}): the input extrapolated from the last two
    samples, v(t_k + sT) = v_k + s (v_k − v_{k−1}), 0 ≤ s ≤ 1 (a held input, Γ_1 = 0, would
    delay it by T/2 and bias ω' by about ω'T/3). In the scaled time u = ω't,
    Γ_0 = M⁻¹(Φ − I)b, Γ_1 = (M⁻²(Φ − I)/τ − M⁻¹) b with b = (k, 0).
    """
    a, b = -0.5 * k, math.sqrt(1.0 - 0.25 * k * k)
    m = np.array([[-k, -1.0], [1.0, 0.0]])
    phi = math.exp(a * tau) * (math.cos(b * tau) * np.eye(2)
                               + math.sin(b * tau) / b * (m - a * np.eye(2)))
    m_inv = np.array([[0.0, 1.0], [-1.0, -k]])
    bv = np.array([k, 0.0])
    g0 = m_inv @ (phi - np.eye(2)) @ bv
    g1 = (m_inv @ m_inv @ (phi - np.eye(2)) / tau - m_inv) @ bv
    return phi, g0, g1


def sogi_advance(k: float, tau: float, x: tuple[float, float], v: float, last: float
                 ) -> tuple[float, float]:
    """The SOGI state after τ = ω'T for the input extrapolated from (``last``, ``v``): the
    map of :func:`sogi_map`, grouped so that it keeps its accuracy in float at small τ.

    With w = (0, k v) the SOGI is ẋ = M(x − w) (M(0, 1) = (−1, 0)), so for the input linear
    over the step x⁺ = w⁺ + Φ(x − w) − φ₁(Mτ)(0, k)(v − last), φ₁(Mτ) = M⁻¹(Φ − I)/τ ≈ I:
    no term O(1) or O(τ) cancels to an O(τ²) one (the Γ's of :func:`sogi_map` do, and lose
    every digit of float at τ ≈ 1e-3). 1 − Φ₂₂ = −expm1(aτ) + 2e^{aτ}sin²(bτ/2) + a e^{aτ}
    sin(bτ)/b.

    >>> phi, g0, g1 = sogi_map(math.sqrt(2.0), 0.05)
    >>> want = phi @ np.array([0.3, -0.2]) + g0 * 0.7 + g1 * (0.7 - 0.6)
    >>> bool(np.allclose(sogi_advance(math.sqrt(2.0), 0.05, (0.3, -0.2), 0.7, 0.6), want))
    True
    """
    a, b = -0.5 * k, math.sqrt(1.0 - 0.25 * k * k)
    em1 = math.expm1(a * tau)
    ea = 1.0 + em1
    sh, ch = math.sin(0.5 * b * tau), math.cos(0.5 * b * tau)
    cb, sb = 1.0 - 2.0 * sh * sh, 2.0 * sh * ch / b
    h = -em1 + 2.0 * ea * sh * sh + a * ea * sb
    dv = v - last
    y0, y1 = x[0], x[1] - k * v
    psi1, psi2 = -h / tau, (ea * sb + k * h) / tau
    return (ea * (cb + a * sb) * y0 - ea * sb * y1 - psi1 * k * dv,
            ea * sb * y0 + ea * (cb - a * sb) * y1 + k * (v + dv) - psi2 * k * dv)


def estimator_step(est: SogiFll, state: EstimatorState, v: float) -> EstimatorState:
    """One period T with input ``v``: the lock/hold logic, the FLL step, the exact SOGI map."""
    amp2 = state.v * state.v + state.qv * state.qv
    amp = math.sqrt(amp2)
    err = v - state.v
    alpha = est.period / est.lock_time
    # frozen after a sudden residual: the power holds the amplitude at that moment, so a
    # ring-down however slow is seen to halve against it
    power = state.power if state.frozen else state.power + alpha * (amp2 - state.power)
    frozen = max(state.frozen - 1, 0)
    if amp < est.amplitude_min or (state.holding and amp2 <= power):
        holding = True                   # vanished, or not rising since: hold
    elif state.locked and abs(err) > est.loss_ratio * amp:
        hold = est.hold_periods * 2.0 * math.pi / est.period    # the step's parameter fllhold
        holding, frozen = False, math.ceil(hold / state.omega)
    elif frozen and amp2 < 0.25 * power:
        holding, frozen = True, 0        # the amplitude halved while frozen: a loss
    elif frozen and amp2 >= power:
        holding, frozen = False, 0       # back at its level before the residual: not a loss
    else:
        holding = False
    omega = state.omega
    if not holding and not frozen:
        rate = -est.gain * est.k * omega * err * state.qv / max(amp2, power)
        omega = min(max(omega + est.period * rate, est.omega_min), est.omega_max)
    x = sogi_advance(est.k, state.omega * est.period, (state.v, state.qv), v, state.last)
    error = state.error + alpha * ((1.0 if holding else min(abs(err) / amp, 1.0)) - state.error)
    return EstimatorState(float(x[0]), float(x[1]), omega, error,
                          locked=not holding and not frozen and error < est.lock_threshold,
                          holding=holding, last=float(v), power=power, frozen=frozen)


@dataclass
class EstimatorRun:
    """:func:`estimate` over a signal: one entry per sample (the state after it)."""

    omega: np.ndarray
    amplitude: np.ndarray
    locked: np.ndarray
    holding: np.ndarray

    def lock_time(self, period: float) -> float | None:
        """First time (s) from which the run stays locked to the end; None if it never does."""
        bad = np.flatnonzero(~self.locked)
        if bad.size == 0:
            return 0.0
        return None if bad[-1] + 1 >= self.locked.size else float((bad[-1] + 1) * period)


def estimate(est: SogiFll, signal, omega0: float) -> EstimatorRun:
    """Run the estimator over ``signal`` (samples every T) from ω' = ``omega0`` (rad/s)."""
    validate_estimator(est)
    state = initial_state(est, omega0)
    n = len(signal)
    omega, amp = np.empty(n), np.empty(n)
    locked, holding = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
    for i, v in enumerate(np.asarray(signal, dtype=float)):
        state = estimator_step(est, state, float(v))
        omega[i], amp[i] = state.omega, math.hypot(state.v, state.qv)
        locked[i], holding[i] = state.locked, state.holding
    return EstimatorRun(omega, amp, locked, holding)
