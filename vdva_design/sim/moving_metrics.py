r"""Attenuation *during* a frequency change: the error at the disturbance's instantaneous frequency.

For a disturbance A·sin θ(t) whose frequency ω = dθ/dt moves
(:mod:`vdva_design.scenarios.moving`), the error e(t) of its axis is demodulated against the
disturbance's own phase θ(t) (known exactly from the scenario): over a window of
``periods`` nominal periods, W = periods·2π/Ω, centred at every sample t_i, the weighted
least-squares fit

.. math:: e(t) ≈ a_i \cos θ(t) + b_i \sin θ(t) + c_i + d_i (t − t_i), \qquad t ∈ [t_i − W/2,\ t_i + W/2],

with the Hann weight h(τ) = cos²(πτ/W), τ = t − t_i, gives the amplitude at the instantaneous
frequency, E(t_i) = √(a_i² + b_i²) (unit of the axis); the constant c_i and the trend d_i take
the slow part of the error. Since the fit follows θ, not a fixed Ω, it needs no integer
number of periods; it averages over what ω sweeps within W (at ±20 %/s and six periods of
5 rad/s, ±1.5 rad/s about ω(t_i)).

**Why the taper and six periods.** E must be the disturbance's own component, not the rest
of the axis' error leaking into the window: with absorbers that reject the disturbance the
rest dominates. On ``paper-1-moving`` the attitude errors carry the attitude loop's
tracking of the position loop's command at the x/y disturbance's frequency and its
harmonics (5, 15, 25 rad/s, ≈ 5e-4 rad, about the absorbers-off error at 100 rad/s), and
on the rigid body ψ also the products of φ and θ at 10 and 20 rad/s (2× and 4× the x/y
frequency); all move with the ramp at a fixed ratio to the disturbance. A flat window of
three periods leaks a tone Δ away at the sinc's sidelobes (−13 dB, falling 6 dB per octave):
it read 20 dB on φ/θ of the ideal plant and 14–15 dB on φ/θ/ψ of the rigid body where the
error caused by the disturbance (the run minus the same run without it) is rejected by
67 dB. The Hann weight's sidelobes start at −31 dB and fall 18 dB per octave; its main lobe
reaches 2 bins (2·2π/W), so six periods put a tone a third of Ω away (ψ's 10 and 20 rad/s
against 30 rad/s) at its edge. Its equivalent noise bandwidth is 1.5 bins: six tapered
periods average about as long as four flat ones.

The weighted sums of the normal equations are correlations of the samples with h, hτ and
hτ² (overlap-add FFT), so a run costs O(n log m) for a window of m samples.

The attenuation at each instant is 20·log10(E_baseline(t)/E(t)), dB, against the
absorbers-off run of the same scenario (the same θ(t)). Its summary is taken over the
instants whose whole window lies in the metrics window and after the disturbance starts:
minimum, median, and the fractions of that time above :data:`ABOVE_DB` (20 dB, the check's
rejection limit) and below :data:`BELOW_DB` (6 dB: half the amplitude of the loop without
absorbers).

Examples
--------
>>> t = np.arange(0.0, 10.0, 1e-3)
>>> theta = 5.0 * t + 0.1 * t**2
>>> e = 0.02 * np.sin(theta + 0.3) + 0.5 + 0.1 * t
>>> amp = demodulated_amplitude(t, e, theta, 2.0)
>>> bool(np.nanmax(np.abs(amp - 0.02)) < 1e-9)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import oaconvolve

from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import AXES
from vdva_design.fileio import json_number
from vdva_design.scenarios.moving import frequency_bounds, frequency_values, phase_values
from vdva_design.sim.simulate import SimulationResult

__all__ = [
    "ABOVE_DB",
    "BELOW_DB",
    "SERIES_STEP",
    "WINDOW_PERIODS",
    "MovingMetrics",
    "demodulated_amplitude",
    "moving_metrics",
    "moving_metrics_json",
]

#: Demodulation window, nominal periods 2π/Ω (Hann-weighted; see the module notes).
WINDOW_PERIODS = 6.0
#: "Keeps rejection": the check's rejection limit, dB.
ABOVE_DB = THRESHOLDS.rejection_min_db
#: "Lost": below 6 dB the error is more than half the absorbers-off error, dB.
BELOW_DB = THRESHOLDS.rejection_lost_db
#: Spacing of the series written to metrics.json, s.
SERIES_STEP = 0.25


def demodulated_amplitude(t, e, theta, window: float) -> np.ndarray:
    """E(t_i) of the module notes: the amplitude of ``e`` coherent with sin θ, cos θ, per sample.

    Parameters
    ----------
    t : array (n,)
        Uniform sample times, s.
    e : array (n,)
        The signal (an axis error, m or rad).
    theta : array (n,)
        The disturbance's phase at ``t``, rad.
    window : float
        W, s: the length of the Hann weight.

    Returns
    -------
    ndarray (n,)
        √(a² + b²) of the weighted fit over the window centred at each sample; NaN where the
        window does not fit in ``t``.
    """
    t, e, theta = (np.asarray(v, dtype=float) for v in (t, e, theta))
    n = t.size
    dt = t[1] - t[0] if n > 1 else 1.0
    half = round(0.5 * window / dt) if n > 1 else 0
    out = np.full(n, np.nan)
    if n < 2 * half + 1 or half < 1:
        return out
    tau = dt * np.arange(-half, half + 1)                  # s, τ = t − t_i over the window
    h = np.cos(np.pi * tau / (2 * half * dt)) ** 2         # Hann: 1 at the centre, 0 at ±W/2

    def corr(v, kernel):
        """Σ_τ kernel(τ)·v(t_i + τ) at every centre t_i whose window fits."""
        return oaconvolve(v, kernel[::-1], mode="valid")

    c, s, one = np.cos(theta), np.sin(theta), np.ones(n)
    cc, cs, ss, c0, s0, m0, ec, es, e0 = (corr(v, h) for v in (c * c, c * s, s * s, c, s, one,
                                                               e * c, e * s, e))
    c1, s1, m1, e1 = (corr(v, h * tau) for v in (c, s, one, e))
    m2 = corr(one, h * tau * tau)
    a = np.stack([np.stack([cc, cs, c0, c1], -1), np.stack([cs, ss, s0, s1], -1),
                  np.stack([c0, s0, m0, m1], -1), np.stack([c1, s1, m1, m2], -1)], -2)
    coef = np.linalg.solve(a, np.stack([ec, es, e0, e1], -1)[..., None])[..., 0]
    out[half:n - half] = np.hypot(coef[:, 0], coef[:, 1])
    return out


@dataclass
class MovingMetrics:
    """The attenuation during the change of one moving disturbance on its own axis.

    Attributes
    ----------
    axis : str
    index : int
        The disturbance's position in the scenario's ``disturbances``.
    omega_bounds : tuple of float
        Smallest and largest instantaneous frequency of its profile, rad/s.
    window : float
        W, s.
    periods : float
        W in nominal periods 2π/Ω.
    t : ndarray
        Instants of the summary (whole window in the metrics window, after the start), s.
    omega : ndarray
        ω(t), rad/s.
    amplitude : ndarray
        E(t), m or rad.
    baseline_amplitude, attenuation_db : ndarray or None
        E of the absorbers-off run and 20·log10(E_baseline/E), dB; None without a baseline.
    """

    axis: str
    index: int
    omega_bounds: tuple[float, float]
    window: float
    periods: float
    t: np.ndarray
    omega: np.ndarray
    amplitude: np.ndarray
    baseline_amplitude: np.ndarray | None = None
    attenuation_db: np.ndarray | None = None

    def summary(self) -> dict:
        """min/median/max of the attenuation (dB), fractions of time above/below the limits."""
        out = {"amplitude_max": float(np.max(self.amplitude)),
               "amplitude_median": float(np.median(self.amplitude))}
        if self.attenuation_db is not None:
            att = self.attenuation_db
            out.update({"attenuation_db_min": float(np.min(att)),
                        "attenuation_db_median": float(np.median(att)),
                        "attenuation_db_max": float(np.max(att)),
                        "fraction_above_20_db": float(np.mean(att > ABOVE_DB)),
                        "fraction_below_6_db": float(np.mean(att < BELOW_DB))})
        return out


def _error(result: SimulationResult, axis: str) -> np.ndarray:
    k = AXES.index(axis)
    return result.state[:, k] - result.pose_ref[:, k]


def moving_metrics(result: SimulationResult, baseline: SimulationResult | None = None, *,
                   periods: float = WINDOW_PERIODS,
                   window: tuple[float, float] | None = None) -> list[MovingMetrics]:
    """:class:`MovingMetrics` of every moving disturbance of ``result``'s scenario (scenario order).

    Parameters
    ----------
    result : SimulationResult
    baseline : SimulationResult, optional
        The same scenario with every absorber removed (same time grid).
    periods : float
        The demodulation window in nominal periods.
    window : (t0, t1), optional
        s; default the scenario's metrics window.
    """
    scenario = result.scenario
    t0, t1 = window if window is not None else scenario.window()
    out = []
    for i, d in enumerate(scenario.disturbances):
        if d.frequency is None:
            continue
        w = periods * 2.0 * math.pi / d.omega
        theta = phase_values(d.frequency, d.omega, d.phase, result.t)
        amp = demodulated_amplitude(result.t, _error(result, d.axis), theta, w)
        keep = ((result.t >= max(t0, d.start) + 0.5 * w) & (result.t <= t1 - 0.5 * w)
                & np.isfinite(amp))
        item = MovingMetrics(axis=d.axis, index=i, omega_bounds=frequency_bounds(d.frequency, d.omega),
                             window=w, periods=float(periods), t=result.t[keep],
                             omega=frequency_values(d.frequency, d.omega, result.t[keep]),
                             amplitude=amp[keep])
        if baseline is not None:
            if baseline.t.shape != result.t.shape or not np.array_equal(baseline.t, result.t):
                raise ValueError("the baseline must be on the run's time grid")
            base = demodulated_amplitude(baseline.t, _error(baseline, d.axis), theta, w)[keep]
            item.baseline_amplitude = base
            with np.errstate(divide="ignore", invalid="ignore"):
                item.attenuation_db = 20.0 * np.log10(base / item.amplitude)
        if item.t.size:
            out.append(item)
    return out


def moving_metrics_json(items: list[MovingMetrics]) -> list[dict]:
    """The ``moving`` entry of ``metrics.json``: one object per moving disturbance.

    ``axis``, ``disturbance`` (its index), ``omega_range_rad_s``, ``window_s`` (W),
    ``window_periods``, the :meth:`MovingMetrics.summary` numbers, and ``series``: ``t_s``,
    ``omega_rad_s``, ``amplitude`` and (with a baseline) ``attenuation_db`` every
    :data:`SERIES_STEP` s. Non-finite numbers are null.
    """
    out = []
    for m in items:
        dt = float(m.t[1] - m.t[0]) if m.t.size > 1 else SERIES_STEP
        pick = slice(None, None, max(1, round(SERIES_STEP / dt)))
        series = {"t_s": [json_number(v) for v in m.t[pick]],
                  "omega_rad_s": [json_number(v) for v in m.omega[pick]],
                  "amplitude": [json_number(v) for v in m.amplitude[pick]]}
        if m.attenuation_db is not None:
            series["attenuation_db"] = [json_number(v) for v in m.attenuation_db[pick]]
        entry = {"axis": m.axis, "disturbance": m.index,
                 "omega_range_rad_s": [json_number(v) for v in m.omega_bounds],
                 "window_s": json_number(m.window), "window_periods": json_number(m.periods)}
        entry.update({k: json_number(v) for k, v in m.summary().items()})
        entry["series"] = series
        out.append(entry)
    return out
