"""Spectra a flight engineer reads: Welch spectra, peaks over the local floor, order spectra.

:func:`welch` estimates a one-sided power spectral density (scipy.signal.welch, Hann window,
50 % overlap, segments of :func:`segment_length`). :func:`find_peaks` takes every local maximum
at least :data:`PEAK_DB` above the local floor (a running median over :data:`FLOOR_BINS`
bins, as ArduPilot's filter review takes peaks ≥ 6 dB above it) and measures each:

* **amplitude** A of the tone: its power is the spectrum above the floor summed over the
  window's main lobe (± :data:`LOBE_BINS` bins), A = √(2 P), divided by ``gain(f)`` (the
  residual's cos(πf/f_s), :mod:`~vdva_design.identify.residuals`);
* **frequency**: the power-weighted centroid over the same bins;
* **confidence**: 1 − the probability that noise alone puts any bin of the spectrum that
  high above the floor, each bin's estimate being χ² with ν ≈ 2K/1.056 degrees of freedom
  for K Hann segments at 50 % overlap (Welch 1967).

:func:`order_resample` resamples a signal uniformly in rotor revolutions (computed order
tracking); the same :func:`find_peaks` on it gives peaks in orders (multiples of the rotor
speed), sharp for a rotor-locked disturbance however the speed moves, smeared for a fixed one.

:func:`alias_candidates` lists the frequencies a peak seen at f in a topic sampled at f_s may
come from: f and |n f_s ± f|, n = 1, 2, 3.

Examples
--------
>>> import numpy as np
>>> fs = 250.0
>>> t = np.arange(0, 40, 1 / fs)
>>> x = 0.5 * np.sin(2 * np.pi * 12.3 * t) + 0.01 * np.random.default_rng(0).standard_normal(t.size)
>>> p = find_peaks(x, fs)[0]
>>> round(p.frequency, 2), round(p.amplitude, 3), p.confidence > 0.99
(12.3, 0.5, True)
>>> alias_candidates(90.0, 220.0)[:3]
[90.0, 130.0, 310.0]
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import signal, stats
from scipy.ndimage import median_filter

__all__ = [
    "FLOOR_BINS",
    "LOBE_BINS",
    "MAX_PEAKS",
    "PEAK_DB",
    "Peak",
    "Spectrum",
    "alias_candidates",
    "find_peaks",
    "order_resample",
    "segment_length",
    "welch",
]

#: A peak is at least this far above the local floor, dB.
PEAK_DB = 6.0

#: Width of the running median that is the local floor, bins.
FLOOR_BINS = 31

#: Half-width of the Hann window's main lobe the tone's power is summed over, bins.
LOBE_BINS = 3

#: At most this many peaks per signal, the strongest (ArduPilot's filter review tracks 8 harmonics).
MAX_PEAKS = 8

#: Upsampling of :func:`order_resample` before its linear interpolation.
_UPSAMPLE = 4

#: Equivalent degrees of freedom per Hann segment at 50 % overlap (Welch 1967): 2/1.056.
_DOF_PER_SEGMENT = 2.0 / 1.056


@dataclass(frozen=True)
class Spectrum:
    """A one-sided PSD: ``f`` (Hz, or orders), ``psd`` (unit²/Hz, or per order), ``floor`` and
    the equivalent degrees of freedom ``dof`` of each bin."""

    f: np.ndarray
    psd: np.ndarray
    floor: np.ndarray
    dof: float

    @property
    def resolution(self) -> float:
        """Bin spacing, Hz (or orders)."""
        return float(self.f[1] - self.f[0]) if self.f.size > 1 else float("inf")


@dataclass(frozen=True)
class Peak:
    """One spectral peak.

    Attributes
    ----------
    frequency : float
        Hz (in an order spectrum: the order, a multiple of the rotor speed).
    amplitude : float
        Amplitude of the tone, the signal's unit (A of A sin(2πft)).
    snr_db : float
        Peak bin over the local floor, dB.
    confidence : float
        1 − the false-alarm probability over the spectrum's bins (0..1).
    resolution : float
        The spectrum's bin spacing, Hz (or orders).
    sharpness : float
        The amplitude a tone centred on the peak's bin would have for that bin's height alone,
        √(2·1.5·(PSD − floor)·Δf) (1.5: the Hann window's noise bandwidth in bins): equal to
        ``amplitude`` for a tone (within the window's 1.4 dB scalloping), smaller for a
        tone whose frequency moved over the segment (its power spread over bins).
    """

    frequency: float
    amplitude: float
    snr_db: float
    confidence: float
    resolution: float
    sharpness: float = float("nan")


def segment_length(n: int, fs: float) -> int:
    """Welch segment length: a quarter of the record (≥ 3 averages at 50 % overlap … 7), between
    2 s and 16 s of data, at most the record."""
    seconds = min(max(n / fs / 4.0, 2.0), 16.0)
    return int(min(n, max(16, round(seconds * fs))))


def welch(x: np.ndarray, fs: float, nperseg: int | None = None) -> Spectrum:
    """The Hann-window Welch PSD of ``x`` sampled at ``fs`` (Hz, or samples per revolution),
    mean removed, with its local floor."""
    x = np.asarray(x, dtype=float)
    nperseg = nperseg or segment_length(x.size, fs)
    f, p = signal.welch(x, fs=fs, window="hann", nperseg=nperseg, noverlap=nperseg // 2,
                        detrend="linear", scaling="density")
    segments = max(1, 1 + (x.size - nperseg) // (nperseg - nperseg // 2))
    floor = median_filter(p, size=min(FLOOR_BINS, max(3, p.size | 1)), mode="nearest")
    return Spectrum(f, p, np.maximum(floor, np.finfo(float).tiny), _DOF_PER_SEGMENT * segments)


def _measure(spec: Spectrum, i: int, gain: Callable[[float], float]) -> tuple[float, float]:
    lo, hi = max(0, i - LOBE_BINS), min(spec.f.size, i + LOBE_BINS + 1)
    excess = np.maximum(spec.psd[lo:hi] - spec.floor[lo:hi], 0.0)
    df = spec.resolution
    power = float(excess.sum() * df)
    f = float((spec.f[lo:hi] * excess).sum() / excess.sum()) if excess.sum() > 0 else float(spec.f[i])
    g = gain(f)
    return f, float(np.sqrt(2.0 * power)) / (g if g > 0 else 1.0)


def find_peaks(x: np.ndarray, fs: float, *, f_min: float | None = None, gain=None,
               spectrum: Spectrum | None = None, nperseg: int | None = None) -> list[Peak]:
    """The :class:`Peak` s of ``x`` (sampled at ``fs``), strongest first, at most :data:`MAX_PEAKS`.

    Parameters
    ----------
    x : array
    fs : float
        Sample rate, Hz (or samples per revolution).
    f_min : float, optional
        Lowest frequency searched (default: 4 bins, above the trend).
    gain : callable, optional
        f → the signal chain's gain at f, divided out of the amplitude (default 1).
    spectrum : Spectrum, optional
        A spectrum already computed by :func:`welch` for ``x``.
    nperseg : int, optional
        Welch segment length (default :func:`segment_length`; an order spectrum takes the
        time-domain signal's, so both resolve the same span of data).
    """
    spec = spectrum or welch(x, fs, nperseg)
    gain = gain or (lambda f: 1.0)
    if spec.f.size < 8:
        return []
    f_min = 4 * spec.resolution if f_min is None else f_min
    ratio = spec.psd / spec.floor
    thr = 10 ** (PEAK_DB / 10)
    idx, _ = signal.find_peaks(ratio, height=thr, distance=2 * LOBE_BINS + 1)
    idx = [i for i in idx if spec.f[i] >= f_min and spec.psd[i] >= spec.psd[max(0, i - 1):i + 2].max()]
    nu = spec.dof
    bins = spec.f.size
    out = []
    for i in idx:
        p_one = float(stats.chi2.sf(nu * ratio[i], nu))
        conf = float(np.clip(1.0 - (-np.expm1(bins * np.log1p(-min(p_one, 1 - 1e-16)))), 0.0, 1.0))
        f, amp = _measure(spec, int(i), gain)
        g = gain(f)
        height = max(spec.psd[i] - spec.floor[i], 0.0)
        sharp = float(np.sqrt(3.0 * height * spec.resolution)) / (g if g > 0 else 1.0)
        out.append(Peak(f, amp, float(10 * np.log10(ratio[i])), conf, spec.resolution, sharp))
    out.sort(key=lambda p: -p.amplitude)
    return out[:MAX_PEAKS]


def order_resample(t: np.ndarray, x: np.ndarray, rotor_hz: np.ndarray) -> tuple[np.ndarray, float]:
    """``x`` resampled uniformly in rotor revolutions: (samples, samples per revolution).

    The rotor phase is the trapezoidal integral of ``rotor_hz`` (rev/s, on ``t``, uniform);
    the step in revolutions is the record's sample interval at the lowest rotor speed (so no
    stretch of the record is sampled more sparsely than it was logged: no new aliasing).
    ``x`` is first upsampled :data:`_UPSAMPLE` times by a polyphase low-pass (band-limited,
    scipy.signal.resample_poly), then interpolated linearly at those phases, so a tone near
    the record's Nyquist frequency keeps its amplitude.
    """
    rev = np.concatenate([[0.0], np.cumsum(0.5 * (rotor_hz[1:] + rotor_hz[:-1]) * np.diff(t))])
    slowest = float(np.min(rotor_hz))
    per_rev = (t.size - 1) / (t[-1] - t[0]) / slowest if slowest > 0 and t[-1] > t[0] else 0.0
    if per_rev <= 0:
        return np.zeros(0), 0.0
    fine = signal.resample_poly(np.asarray(x, float), _UPSAMPLE, 1)[:(t.size - 1) * _UPSAMPLE + 1]
    rev_fine = np.interp(np.arange(fine.size) / _UPSAMPLE, np.arange(t.size), rev)
    grid = np.arange(0.0, rev[-1], 1.0 / per_rev)
    return np.interp(grid, rev_fine, fine), float(per_rev)


def alias_candidates(f: float, fs: float, folds: int = 3) -> list[float]:
    """f and the frequencies |n·fs ± f| (n = 1..``folds``) a peak seen at f (Hz) may come from, sorted."""
    cands = {round(f, 9)}
    for n in range(1, folds + 1):
        cands.update({round(abs(n * fs - f), 9), round(n * fs + f, 9)})
    return sorted(c for c in cands if c > 0)
