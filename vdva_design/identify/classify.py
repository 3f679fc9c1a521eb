"""Each peak of a residual classified: fixed, rotor-locked k× or other; harmonics grouped; aliases flagged.

**Fixed or rotor-locked.** With the rotor speed logged, a residual is analysed twice: its
spectrum in Hz and its order spectrum (resampled uniformly in rotor revolutions,
:func:`~vdva_design.identify.spectra.order_resample`). A rotor-locked tone is sharp in orders
and smeared in Hz when the speed moves, a fixed tone the reverse; the domain whose peak bin is
higher (its :attr:`~vdva_design.identify.spectra.Peak.sharpness`, by :data:`SHARPER`) names the
class, the other peak is dropped. An order within
:data:`ORDER_TOLERANCE` of a whole number k ≥ 1 is ``rotor-locked`` with harmonic k, another
order is ``other``. When the rotor speed moved by less than three frequency bins at the peak's
order, the two cannot be told apart: a whole order is reported ``rotor-locked`` with that said,
else the peak stays ``fixed``. With only the motor commands' relative rotor speed
(:func:`~vdva_design.identify.analyse.rotor_speed`), a peak sharper in orders is ``other``, said to
maybe follow the rotors: the commands carry the loop's answer to the disturbances too. Without
a rotor speed every peak is ``fixed``.

**Harmonics.** Fixed peaks at whole multiples (within 1 %) of a lower fixed peak of the same
axis (up to :data:`MAX_HARMONIC`) are grouped under it; rotor-locked peaks are grouped by
their rotor.

**Aliases.** A peak at f in a signal sampled at f_s may come from any of
:func:`~vdva_design.identify.spectra.alias_candidates`. It is ``in band`` when confirmed: a
rotor-locked whole order that tracked a moving rotor speed (an alias would move against it),
a peak at f in a signal of the log about the same axis sampled at another rate whose band
holds f, or ``sensor_gyro_fft``'s onboard peaks (computed at the gyro's full rate) at f. It
is ``alias`` when such a signal shows no peak at f but one at another candidate inside its
own band. Otherwise a peak in the upper half of the band
(f > f_N/2, where the nearest fold source f_s − f is below 1.5 f_N, as plausible as f) is a
``possible alias``; below f_N/2 it is ``in band (assumed)``, its candidates listed.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from vdva_design.identify.spectra import Peak, alias_candidates, find_peaks, order_resample, segment_length

__all__ = ["MAX_HARMONIC", "ORDER_TOLERANCE", "SHARPER", "Finding", "alias_status", "classify_peaks",
           "group_harmonics"]

#: |k − round(k)| within this (× max(1, k)) is a whole order.
ORDER_TOLERANCE = 0.03

#: Fixed peaks are grouped as harmonics up to this multiple.
MAX_HARMONIC = 8

#: One domain's peak must hold this many times the other's amplitude to name the class.
SHARPER = 1.25


@dataclass(frozen=True)
class Finding:
    """One classified peak of one signal.

    Attributes
    ----------
    signal : str
        The axis of a residual (``phi``, …) or a sensor signal (``gyro x``, …).
    kind : str
        ``"fixed"``, ``"rotor-locked"`` or ``"other"``.
    frequency : float
        Hz: the peak's (a rotor-locked one: k × the median rotor speed).
    amplitude : float
        In the signal's unit.
    unit : str
    confidence : float
        0..1, of the domain the class was read in.
    snr_db : float
    resolution : float
        Hz (orders for a rotor-locked one).
    harmonic : float or None
        The order k of a rotor-locked or ``other`` peak found in orders.
    frequency_range : tuple or None
        Hz: k × the rotor speed's 1st and 99th percentiles (rotor-locked).
    rate : float
        The signal's sample rate, Hz.
    alias : str
        ``"in band"``, ``"in band (assumed)"``, ``"possible alias"`` or ``"alias"``.
    candidates : tuple of float
        The frequencies it may come from, Hz.
    group : str
        The harmonic group it belongs to ("" if none).
    notes : tuple of str
    """

    signal: str
    kind: str
    frequency: float
    amplitude: float
    unit: str
    confidence: float
    snr_db: float
    resolution: float
    rate: float
    harmonic: float | None = None
    frequency_range: tuple | None = None
    alias: str = "in band (assumed)"
    candidates: tuple = ()
    group: str = ""
    notes: tuple = field(default_factory=tuple)


def _whole(k: float) -> bool:
    return round(k) >= 1 and abs(k - round(k)) <= ORDER_TOLERANCE * max(1.0, k)


def _within(peaks: list[Peak], lo: float, hi: float) -> set[int]:
    return {i for i, p in enumerate(peaks) if lo <= p.frequency <= hi}


def classify_peaks(signal: str, t: np.ndarray, x: np.ndarray, rate: float, unit: str, *,
                   rotor_hz: np.ndarray | None = None, gain=None, relative: bool = False) -> list[Finding]:
    """The :class:`Finding` s of one uniformly sampled signal ``x`` (``rate`` Hz; ``rotor_hz``
    the rotor speed on ``t``, rev/s, or None); aliases not yet checked. With ``relative`` the
    speed is only known up to a factor (ω/ω_max, from the motor commands): a peak sharper in
    orders than in Hz is ``other`` (it may follow the rotors; no harmonic is named)."""
    peaks = find_peaks(x, rate, gain=gain)
    out: list[Finding] = []
    used: set[int] = set()
    if rotor_hz is not None and np.all(np.isfinite(rotor_hz)) and np.median(rotor_hz) > 0:
        f_med = float(np.median(rotor_hz))
        p5, p95 = np.percentile(rotor_hz, [5, 95])
        p1, p99 = np.percentile(rotor_hz, [1, 99])
        xo, per_rev = order_resample(t, x, rotor_hz)
        ogain = (lambda k: gain(k * f_med)) if gain else None
        nper = min(xo.size, segment_length(x.size, rate))
        orders = find_peaks(xo, per_rev, gain=ogain, nperseg=nper) if per_rev > 2 else []
        df = peaks[0].resolution if peaks else rate / max(16, x.size)
        for o in orders:
            k = o.frequency
            if k * p99 >= 0.95 * rate / 2:
                continue                                   # at or beyond the record's Nyquist
            f_eq = k * f_med
            tol = max(0.5 * k * (p95 - p5), 2 * df)
            match = next((i for i, p in enumerate(peaks) if i not in used and abs(p.frequency - f_eq) <= tol),
                         None)
            fp: Peak | None = peaks[match] if match is not None else None
            moving = k * (p95 - p5) >= 3 * df
            notes = [f"order {k:.3f} of the rotor speed (median {f_med:.3g} Hz, "
                     f"5–95 % {p5:.3g}–{p95:.3g} Hz)"]
            if relative:
                if not moving or (fp is not None and o.sharpness <= SHARPER * fp.sharpness):
                    continue                               # cannot tell, or fixed: the Hz peak stays
                used.update(_within(peaks, k * p1 - 2 * df, k * p99 + 2 * df))
                notes = [f"sharper against the rotor speed the motor commands give (5–95 % "
                         f"{p5 / f_med:.3g}–{p95 / f_med:.3g} of its median) than in Hz: it may follow the "
                         "rotors; the commands also carry the loop's answer, so only esc_status can confirm "
                         "it and name its harmonic"]
                out.append(Finding(signal, "other", f_eq, o.amplitude, unit, o.confidence, o.snr_db,
                                   o.resolution, rate, frequency_range=(k * p1, k * p99), notes=tuple(notes)))
                continue
            if not moving:
                if not _whole(k):
                    continue
                notes.append("the rotor speed moved by less than three bins here: a fixed tone at this "
                             "frequency is not excluded")
            elif fp is not None and fp.sharpness > SHARPER * o.sharpness:
                continue                                   # sharper in Hz: a fixed tone
            elif fp is not None and o.sharpness <= SHARPER * fp.sharpness:
                notes.append(f"as sharp in Hz ({fp.sharpness:.3g}) as in orders ({o.sharpness:.3g})")
                out.append(Finding(signal, "other", fp.frequency, fp.amplitude, unit, fp.confidence,
                                   fp.snr_db, fp.resolution, rate, harmonic=k, notes=tuple(notes)))
                used.add(match)
                continue
            if match is not None:
                used.add(match)
            if moving:                                     # the smeared tone's other local maxima in Hz
                used.update(_within(peaks, k * p1 - 2 * df, k * p99 + 2 * df))
            kind = "rotor-locked" if _whole(k) else "other"
            harmonic = float(round(k)) if kind == "rotor-locked" else k
            locked = kind == "rotor-locked"
            out.append(Finding(signal, kind, harmonic * f_med if locked else f_eq, o.amplitude,
                               unit, o.confidence, o.snr_db, o.resolution, rate, harmonic=harmonic,
                               frequency_range=(harmonic * p1, harmonic * p99) if locked else None,
                               notes=tuple(notes)))
    for i, p in enumerate(peaks):
        if i not in used:
            out.append(Finding(signal, "fixed", p.frequency, p.amplitude, unit, p.confidence, p.snr_db,
                               p.resolution, rate))
    return out


def alias_status(f: Finding, cross: list[tuple[float, list[float], float]]) -> Finding:
    """``f`` with its alias status and candidates.

    ``cross``: (rate Hz, peak frequencies Hz, tolerance Hz) of every other signal of the log
    it can be checked against (``sensor_gyro_fft``: rate inf, its onboard peaks)."""
    cands = tuple(alias_candidates(f.frequency, f.rate))
    if f.kind == "rotor-locked" and not any("not excluded" in n for n in f.notes):
        return replace(f, alias="in band", candidates=cands,
                       notes=(*f.notes, "tracked the moving rotor speed at a whole order: not an alias"))
    tol_own = 2 * f.resolution + 0.01 * f.frequency
    for rate, freqs, tol in cross:
        if abs(rate - f.rate) <= 0.02 * f.rate or not (f.frequency < rate / 2):
            continue                                   # the same rate, or f outside its band

        def seen(c, rate=rate, freqs=freqs, tol=tol):
            folded = c if not np.isfinite(rate) else abs(c - rate * round(c / rate))
            return any(abs(folded - g) <= tol + tol_own for g in freqs)
        what = "sensor_gyro_fft (onboard, at the gyro's rate)" if not np.isfinite(rate) else \
            f"a signal of the same axis at {rate:.4g} Hz"
        if seen(f.frequency):
            return replace(f, alias="in band", candidates=cands,
                           notes=(*f.notes, f"also seen at {f.frequency:.4g} Hz by {what}"))
        other = [c for c in cands if c != round(f.frequency, 9) and c < rate / 2 and seen(c)]
        if other:
            return replace(f, alias="alias", candidates=cands,
                           notes=(*f.notes, f"not seen at {f.frequency:.4g} Hz by {what}, which sees "
                                            f"a peak at {other[0]:.4g} Hz: an alias of it"))
    upper = f.frequency > f.rate / 4
    return replace(f, alias="possible alias" if upper else "in band (assumed)", candidates=cands)


def group_harmonics(findings: list[Finding]) -> list[Finding]:
    """Name each finding's harmonic group: fixed peaks at whole multiples (1 %) of a lower fixed
    peak of the same signal; rotor-locked ones by their rotor."""
    out = []
    for f in findings:
        group = ""
        if f.kind == "rotor-locked":
            group = "rotor"
        elif f.kind == "fixed":
            for g in sorted((g for g in findings if g.signal == f.signal and g.kind == "fixed"
                             and g.frequency < f.frequency), key=lambda g: g.frequency):
                n = f.frequency / g.frequency
                if 2 <= round(n) <= MAX_HARMONIC and abs(n - round(n)) <= 0.01 * n:
                    group = f"{round(n)}× {g.frequency:.4g} Hz"
                    break
        out.append(replace(f, group=group))
    return out
