"""Metrics of a closed-loop run: tracking errors, harmonic amplitudes, attenuation, effort, tilt.

The amplitude of an error at a frequency Ω is a least-squares fit over the
metrics window of c0 + c1·t + Σ_k (a_k sin Ω_k t + b_k cos Ω_k t), all the
scenario's disturbance frequencies at once (so one does not leak into another,
and a slow drift does not leak into any): amplitude √(a² + b²). The attenuation
of an axis at Ω is 20·log10 of the amplitude without absorbers over the amplitude
with them, in the same scenario and window.

Examples
--------
>>> t = np.linspace(0.0, 5.0, 5001)
>>> e = 0.3 * np.sin(5.0 * t + 0.4) + 1e-3 * np.sin(20.0 * t) + 0.01 * t
>>> np.round(harmonic_amplitudes(t, e, [5.0, 20.0]), 6)
array([0.3  , 0.001])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vdva_design.design import AXES, POSITION_AXES
from vdva_design.fileio import json_number
from vdva_design.model.status_word import LIMIT_BITS, STATUS_WORD, UNLOCKED_STATUS_BIT
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.simulate import SIMULATION_MODES, SimulationResult

__all__ = [
    "LIMITS_APPLIED",
    "UNLOCKED_WINDOW_MAX",
    "AxisMetrics",
    "Metrics",
    "attenuation_db",
    "compute_metrics",
    "disturbance_frequencies",
    "harmonic_amplitudes",
    "limit_summary",
    "status_summary",
    "status_window_findings",
    "window_frequencies",
]

#: The controller's limits (the names of :data:`~vdva_design.model.status_word.LIMIT_BITS`)
#: each mode applies to the inputs that reach the plant. Every mode applies every one:
#: ``continuous`` flies the continuous law inside the discrete step's frame
#: (:mod:`vdva_design.model.continuous_law`), ``sampled`` the discrete step, ``c`` the generated
#: C of the same law. A mode that could not apply one would leave it out here, and
#: ``limits.not_applied`` of ``metrics.json`` would name it.
LIMITS_APPLIED = {mode: tuple(LIMIT_BITS) for mode in SIMULATION_MODES}
#: The fraction of the metrics window above which "not locked" (status bit 13) fails a run:
#: an estimator never locked while its disturbance acts. Not less: on a 20 %/s ramp the
#: lock test (the filtered residual below ``lock_threshold``) is off most of the time on an
#: estimator that follows well (paper-1-moving, `optimal`, every axis estimated: x, y 71 %,
#: φ 98 %, θ 93 %, z, ψ 0 %, each ≥ 19.8 dB during the ramp), so a share in between is
#: reported in ``status_bits``, not judged.
UNLOCKED_WINDOW_MAX = 0.999


def harmonic_amplitudes(t, signal, omegas) -> np.ndarray:
    """Amplitudes of ``signal`` at the angular frequencies ``omegas`` (rad/s).

    Parameters
    ----------
    t : array (n,)
        Times, s.
    signal : array (n,) or (n, m)
        One signal, or m signals on the same times (fitted together: one factorisation
        of the basis for all of them).
    omegas : sequence of float
        Distinct frequencies > 0, rad/s.

    Returns
    -------
    ndarray (len(omegas),) or (len(omegas), m)
        Amplitudes in the unit of ``signal``. Joint least squares with an offset
        and a linear trend.
    """
    t = np.asarray(t, dtype=float)
    signal = np.asarray(signal, dtype=float)
    omegas = [float(w) for w in omegas]
    if not omegas:
        return np.zeros((0, *signal.shape[1:]))
    basis = np.empty((t.size, 2 + 2 * len(omegas)))
    basis[:, 0] = 1.0
    basis[:, 1] = t - t.mean()
    for k, w in enumerate(omegas):
        np.sin(w * t, out=basis[:, 2 + 2 * k])
        np.cos(w * t, out=basis[:, 3 + 2 * k])
    # The normal equations, summed by einsum's own loops: the basis is near-orthogonal over a
    # window of several periods (condition number ~2 on the paper's runs), and a LAPACK
    # factorisation of the tall basis runs in multithreaded BLAS, which on a loaded machine
    # (a study's workers on every core) cost ~100 ms per fit instead of ~1 ms.
    gram = np.einsum("ki,kj->ij", basis, basis)
    rhs = np.einsum("ki,k...->i...", basis, signal)
    coef = np.linalg.lstsq(gram, rhs.reshape(gram.shape[0], -1), rcond=None)[0]
    coef = coef.reshape(rhs.shape)
    return np.hypot(coef[2::2], coef[3::2])


def disturbance_frequencies(result: SimulationResult, axis: str | None = None) -> list[float]:
    """Distinct disturbance frequencies (rad/s) of the run, or of those acting on ``axis``."""
    return window_frequencies(result.scenario, math.inf, axis)


def window_frequencies(scenario: Scenario, t0: float, axis: str | None = None) -> list[float]:
    """Distinct frequencies (rad/s) of the disturbances (on ``axis``) acting over a window
    that opens at ``t0`` (s): started at or before it.

    An attenuation is measured only there: a disturbance that starts later is absent from
    part or all of the window, and the ratio of two amplitudes of its frequency says nothing
    about the absorber.

    >>> from vdva_design.scenarios.scenario import Disturbance
    >>> s = Scenario("s", disturbances=(Disturbance("x", 1.0, 5.0, start=2.0),
    ...                                 Disturbance("z", 1.0, 20.0, start=30.0)))
    >>> window_frequencies(s, 15.0), window_frequencies(s, 15.0, "z")
    ([5.0], [])
    """
    return sorted({float(d.omega) for d in scenario.disturbances
                   if d.omega > 0 and d.start <= t0 and (axis is None or d.axis == axis)})


@dataclass
class AxisMetrics:
    """Tracking metrics of one axis over the window.

    Attributes
    ----------
    axis : str
    unit : str
        ``"m"`` or ``"rad"``.
    rms, peak : float
        RMS and largest |e| of the error e = i − i_ref.
    amplitudes : dict
        Error amplitude at every disturbance frequency (rad/s → unit).
    attenuation_db : dict
        20·log10(baseline amplitude / amplitude) per frequency, when a baseline
        (absorbers removed) was given, at the frequencies of the disturbances acting over
        the whole window (:func:`window_frequencies`).
    """

    axis: str
    unit: str
    rms: float
    peak: float
    amplitudes: dict[float, float] = field(default_factory=dict)
    attenuation_db: dict[float, float] = field(default_factory=dict)

    def own_attenuation_db(self, own: list[float]) -> float | None:
        """The smallest attenuation (dB) at the frequencies in ``own`` (None if none)."""
        vals = [self.attenuation_db[w] for w in own if w in self.attenuation_db]
        return min(vals) if vals else None


@dataclass
class Metrics:
    """Metrics of one run.

    Attributes
    ----------
    scenario, mode : str
    window : tuple of float
        [t0, t1], s.
    axes : dict
        :class:`AxisMetrics` per axis.
    own_frequencies : dict
        Frequencies (rad/s) of the disturbances acting on each axis.
    peak_inputs : dict
        max |u|, |τ_φ|, |τ_θ|, |τ_ψ| over the whole run: N, N·m.
    peak_tilt : float
        Largest angle between the thrust axis and the vertical, arccos(cos φ cos θ), rad.
    peak_phi, peak_theta : float
        Largest |φ|, |θ| over the run, rad.
    limits : dict
        The controller's limits, which the run applied and how often each acted
        (:func:`limit_summary`).
    status_bits : dict
        Every status bit the controller raised, how often and when (:func:`status_summary`).
    """

    scenario: str
    mode: str
    window: tuple[float, float]
    axes: dict[str, AxisMetrics]
    own_frequencies: dict[str, list[float]]
    peak_inputs: dict[str, float]
    peak_tilt: float
    peak_phi: float
    peak_theta: float
    has_baseline: bool = False
    limits: dict = field(default_factory=dict)
    status_bits: dict = field(default_factory=dict)

    def attenuation(self, axis: str) -> float | None:
        """Attenuation (dB) of ``axis`` at its own disturbance frequencies (worst one)."""
        return self.axes[axis].own_attenuation_db(self.own_frequencies[axis])

    def to_dict(self) -> dict:
        """A JSON-ready mapping (frequencies as strings, units in the keys)."""
        def freq_map(d):
            return {f"{w:g}": json_number(v) for w, v in d.items()}

        axes = {}
        for a, m in self.axes.items():
            entry = {"unit": m.unit, "rms": m.rms, "peak": m.peak,
                     "amplitude_at_rad_s": freq_map(m.amplitudes),
                     "disturbance_rad_s": self.own_frequencies[a]}
            if self.has_baseline:
                entry["attenuation_db_at_rad_s"] = freq_map(m.attenuation_db)
                entry["attenuation_db"] = json_number(self.attenuation(a))
            axes[a] = entry
        return {"scenario": self.scenario, "mode": self.mode,
                "window_s": list(self.window), "axes": axes,
                "peak_inputs": {"u_N": self.peak_inputs["u"],
                                "tau_phi_Nm": self.peak_inputs["tau_phi"],
                                "tau_theta_Nm": self.peak_inputs["tau_theta"],
                                "tau_psi_Nm": self.peak_inputs["tau_psi"]},
                "peak_tilt_rad": self.peak_tilt, "peak_phi_rad": self.peak_phi,
                "peak_theta_rad": self.peak_theta, "limits": self.limits,
                "status_bits": self.status_bits,
                "baseline": "same scenario, absorbers removed" if self.has_baseline else None}


def compute_metrics(result: SimulationResult, *, window: tuple[float, float] | None = None,
                    baseline: SimulationResult | None = None) -> Metrics:
    """Metrics of ``result`` over ``window`` (default: the scenario's metrics window).

    Parameters
    ----------
    result : SimulationResult
    window : (t0, t1), optional
        s.
    baseline : SimulationResult, optional
        The same scenario with all absorbers removed; gives the attenuation.

    Returns
    -------
    Metrics
    """
    t0, t1 = window if window is not None else result.scenario.window()
    mask = result.window(t0, t1)
    if mask.sum() < 8:
        raise ValueError(f"the window [{t0:g}, {t1:g}] s holds fewer than 8 samples")
    omegas = disturbance_frequencies(result)
    errors = _errors(result, mask)
    amps = harmonic_amplitudes(result.t[mask], errors, omegas)    # one fit of the six axes
    acting = window_frequencies(result.scenario, t0)
    if baseline is not None:
        base_mask = baseline.window(t0, t1)
        base = harmonic_amplitudes(baseline.t[base_mask], _errors(baseline, base_mask), omegas)
    axes = {}
    for i, a in enumerate(AXES):
        e = errors[:, i]
        m = AxisMetrics(axis=a, unit="m" if a in POSITION_AXES else "rad",
                        rms=float(np.sqrt(np.mean(e**2))), peak=float(np.max(np.abs(e))),
                        amplitudes=dict(zip(omegas, map(float, amps[:, i]), strict=True)))
        if baseline is not None:       # where a disturbance acts over the whole window
            m.attenuation_db = {w: _db(bw, aw) for w, aw, bw in zip(omegas, amps[:, i],
                                                                     base[:, i], strict=True)
                                if w in acting}
        axes[a] = m
    phi, theta = result.state[:, 3], result.state[:, 4]
    tilt = np.arccos(np.clip(np.cos(phi) * np.cos(theta), -1.0, 1.0))
    peaks = np.max(np.abs(result.inputs), axis=0)
    own = {a: disturbance_frequencies(result, a) for a in AXES}
    return Metrics(scenario=result.scenario.name, mode=result.mode, window=(float(t0), float(t1)),
                   axes=axes, own_frequencies=own,
                   peak_inputs=dict(zip(("u", "tau_phi", "tau_theta", "tau_psi"),
                                        map(float, peaks), strict=True)),
                   peak_tilt=float(tilt.max()), peak_phi=float(np.abs(phi).max()),
                   peak_theta=float(np.abs(theta).max()), has_baseline=baseline is not None,
                   limits=limit_summary(result), status_bits=status_summary(result, (t0, t1)))


def status_summary(result: SimulationResult, window: tuple[float, float]) -> dict:
    """Every status bit (:data:`~vdva_design.model.status_word.STATUS_WORD`) set at some
    recorded step of ``result``: how often, when, and over the metrics ``window`` (s).

    Returns
    -------
    dict
        JSON-ready, by the bit's short name: ``bit``, ``meaning``, ``fault``; ``fraction``
        (of the recorded steps), ``window_fraction`` (of the steps in ``window``),
        ``first_s``, ``last_s`` (s) and ``at_end`` (set at the last recorded step). Bits
        never set are left out.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> run = SimpleNamespace(t=np.arange(4.0), status=np.array([0, 1 << 13, 1 << 13, 0]))
    >>> s = status_summary(run, (2.0, 3.0))["frequency_unlocked"]
    >>> s["fraction"], s["window_fraction"], s["first_s"], s["at_end"]
    (0.5, 0.5, 1.0, False)
    """
    status = np.asarray(result.status, dtype=np.int64)
    t = np.asarray(result.t, dtype=float)[:status.size]
    inside = (t >= window[0]) & (t <= window[1])
    out = {}
    for b in STATUS_WORD:
        on = (status >> b.bit & 1).astype(bool)
        if not on.any():
            continue
        out[b.name] = {"bit": b.bit, "meaning": b.meaning, "fault": b.fault,
                       "fraction": float(on.mean()),
                       "window_fraction": float(on[inside].mean()) if inside.any() else 0.0,
                       "first_s": float(t[on][0]), "last_s": float(t[on][-1]),
                       "at_end": bool(on[-1])}
    return out


def status_window_findings(summary: dict) -> list[str]:
    """The verdict's lines of a :func:`status_summary`: an estimator not locked over more
    than :data:`UNLOCKED_WINDOW_MAX` of the metrics window, never locked while its
    disturbance acts (the run's end alone misses one that locks only at the end).

    >>> status_window_findings({"frequency_unlocked": {"window_fraction": 1.0}})[0][-45:]
    'not locked 100 % of the time (at most 99.9 %)'

    """
    name = next(b.name for b in STATUS_WORD if b.bit == UNLOCKED_STATUS_BIT)
    share = summary.get(name, {}).get("window_fraction", 0.0)
    if share <= UNLOCKED_WINDOW_MAX:
        return []
    meaning = next(b.meaning for b in STATUS_WORD if b.bit == UNLOCKED_STATUS_BIT)
    return [f"the controller status over the metrics window: {meaning} {100 * share:.4g} % of the "
            f"time (at most {100 * UNLOCKED_WINDOW_MAX:.4g} %)"]


def limit_summary(result: SimulationResult) -> dict:
    """The controller's limits in ``result``: which its mode applied, their values, how often
    each acted.

    Read from the status word of every recorded step (bits
    :data:`~vdva_design.model.status_word.LIMIT_BITS`; in continuous mode a step's word
    holds the limits that acted at any of its RK4 stages), and for the thrust and torque
    limits also from the recorded inputs (a step whose input is at its limit). A run that
    stopped early counts the steps it made.

    Returns
    -------
    dict
        JSON-ready: ``applied`` and ``not_applied`` (limit names, :data:`LIMITS_APPLIED`);
        ``tilt_limit_rad``; ``thrust_N`` [0, max_thrust]; ``max_torque_Nm`` (φ, θ, ψ);
        ``vertical_force_floor_N`` (0.1 m g, the floor of Eqs. 15–16's denominator);
        ``reached`` (the names of the limits that acted at some step); ``fraction`` (name →
        the fraction of recorded steps where it acted); ``first_s`` (name → the time of the
        first such step, s, or null).

    Examples
    --------
    >>> from vdva_design.scenarios.parse import get_scenario
    >>> from vdva_design.sim.simulate import scenario_design, simulate
    >>> s = get_scenario("paper-2.4", duration=0.5)
    >>> lim = limit_summary(simulate(scenario_design(s), s))
    >>> lim["not_applied"], lim["max_torque_Nm"], "torque" in lim["reached"]
    ([], [5.0, 5.0, 5.0], True)
    """
    c, v = result.design.controller, result.design.vehicle
    applied = LIMITS_APPLIED.get(result.mode, ())
    status = np.asarray(result.status, dtype=np.int64)
    # the recorded inputs at a limit count too (a saturated value is the limit exactly)
    at_limit = {"thrust": (result.inputs[:, 0] <= 0.0) | (result.inputs[:, 0] >= c.max_thrust),
                "torque": np.any(np.abs(result.inputs[:, 1:]) >= np.asarray(c.max_torque), axis=1)}
    fraction, first = {}, {}
    for name, bit in LIMIT_BITS.items():
        acted = (status >> bit & 1).astype(bool)
        if name in at_limit:
            acted = acted | at_limit[name][:acted.size]
        fraction[name] = float(acted.mean()) if acted.size else 0.0
        first[name] = float(result.t[np.argmax(acted)]) if acted.any() else None
    return {"applied": list(applied), "not_applied": [n for n in LIMIT_BITS if n not in applied],
            "tilt_limit_rad": float(c.tilt_limit), "thrust_N": [0.0, float(c.max_thrust)],
            "max_torque_Nm": [float(x) for x in c.max_torque],
            "vertical_force_floor_N": 0.1 * v.mass * v.g,
            "reached": [n for n in LIMIT_BITS if fraction[n] > 0.0],
            "fraction": fraction, "first_s": first}


def _errors(result: SimulationResult, mask: np.ndarray) -> np.ndarray:
    """The (n, 6) tracking errors of the rows ``mask``, in :data:`AXES` order."""
    return result.state[mask, :6] - result.pose_ref[mask]


def attenuation_db(result: SimulationResult, baseline: SimulationResult, *,
                   window: tuple[float, float] | None = None) -> dict[str, float | None]:
    """Attenuation (dB) of every axis at its own disturbance frequencies (worst one).

    ``None`` for an axis without a disturbance.
    """
    m = compute_metrics(result, window=window, baseline=baseline)
    return {a: m.attenuation(a) for a in AXES}


def _db(baseline_amp: float, amp: float) -> float:
    if amp <= 0.0 or baseline_amp <= 0.0:
        return math.nan
    return float(20.0 * math.log10(baseline_amp / amp))

