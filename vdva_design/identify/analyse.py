"""`identify`: a flight log → classified disturbances per axis, with what the log can show.

:func:`identify` reads the log (:mod:`~vdva_design.identify.log_data`), computes each axis'
residual (:mod:`~vdva_design.identify.residuals`), the rotor speed (``esc_status``), every
residual's and the gyro's peaks classified (:mod:`~vdva_design.identify.classify`), and the
named warnings: ``short-log``, ``gap``, ``clipping``, ``unsynchronised`` (a residual mixing
topics logged at different rates or instants, interpolated onto one grid), ``no-rotor-speed``,
``no-setpoints`` and ``possible-alias``.

The rotor speed is the median over the ESCs reporting a positive ``esc_rpm`` (the log's
``esc_status``), interpolated onto each signal's grid. Without ``esc_status`` it is taken,
relative to the speed at full command, from ``actuator_motors``' normalised commands c through
the stated map ω/ω_max = √T(c), T(c) = (1 − f)·c + f·c² (PX4's thrust model, f =
``THR_MDL_FAC``, 0 when not logged; thrust ∝ ω²), the median over the first four motors, the
samples with T > 1 % only, averaged over :data:`COMMAND_SMOOTHING` (the commands also carry
the loop's answer to each disturbance; the rotors' speed moves slowly). A peak that moves with
it is reported, not classified rotor-locked: the commands are not the speed, and ω_max is not
in a log, so no harmonic is named. ``actuator_outputs`` are not used:
their units (PWM µs, DShot, …) and limits depend on the output driver.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vdva_design.identify.classify import Finding, alias_status, classify_peaks, group_harmonics
from vdva_design.identify.log_data import FlightLog, log_warnings, read_log
from vdva_design.identify.residuals import Residual, VehicleScales, residuals, vehicle_scales
from vdva_design.identify.spectra import segment_length
from vdva_design.sim.ulog_run import FLIP

__all__ = ["COMMAND_SMOOTHING", "Identification", "RotorSpeed", "identify", "rotor_speed"]

_GYRO = ("gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]")

#: The window (s) the motor commands are averaged over when they stand for the rotor speed.
COMMAND_SMOOTHING = 1.0


@dataclass(frozen=True)
class RotorSpeed:
    """The logged rotor speed: ``t`` (s), ``hz`` (rev/s; with ``relative``, ω/ω_max), its
    ``source`` in words."""

    t: np.ndarray
    hz: np.ndarray
    source: str
    relative: bool = False

    def on(self, t: np.ndarray) -> np.ndarray:
        """The speed interpolated at ``t`` (rev/s; held at the ends)."""
        return np.interp(t, self.t, self.hz)


def _command_speed(log: FlightLog) -> RotorSpeed | None:
    data = log.topics.get("actuator_motors")
    keys = [f"control[{i}]" for i in range(4)]
    if data is None or data["t"].size < 2 or not all(k in data for k in keys):
        return None
    c = np.clip(np.column_stack([np.asarray(data[k], float) for k in keys]), 0.0, 1.0)
    f = float(log.parameters.get("THR_MDL_FAC", 0.0))
    thrust = (1.0 - f) * c + f * c * c
    ok = np.all(np.isfinite(thrust), axis=1) & (np.nanmedian(thrust, axis=1) > 0.01)
    if np.count_nonzero(ok) < 2:
        return None
    rate = log.rates["actuator_motors"].rate
    t = data["t"][ok]
    # the rotors' speed moves slowly; the commands also carry the loop's answer to every
    # disturbance, so they are averaged over COMMAND_SMOOTHING seconds (a centred mean)
    width = max(1, round(COMMAND_SMOOTHING * rate))
    raw = np.sqrt(np.median(thrust[ok], axis=1))
    rel = np.convolve(np.pad(raw, (width // 2, width - 1 - width // 2), mode="edge"),
                      np.ones(width) / width, mode="valid")
    return RotorSpeed(t, rel, f"actuator_motors at {rate:.3g} Hz through ω/ω_max = √T(c), "
                              f"T = (1 − f)·c + f·c², f = THR_MDL_FAC = {f:g}, averaged over "
                              f"{COMMAND_SMOOTHING:g} s (relative: the speed at full command is not "
                              "in the log)",
                      relative=True)


def rotor_speed(log: FlightLog) -> RotorSpeed | None:
    """The rotor speed of ``esc_status`` (median of the ESCs with a positive rpm), else the
    relative one of ``actuator_motors``' commands (see the module's docstring), or None."""
    data = log.topics.get("esc_status")
    if data is None or data["t"].size < 2:
        return _command_speed(log)
    keys = [k for k in data if k.startswith("esc[") and k.endswith(".esc_rpm")]
    count = int(np.median(data["esc_count"])) if "esc_count" in data else len(keys)
    keys = sorted(keys, key=lambda k: int(k[4:k.index("]")]))[:max(1, count)]
    rpm = np.column_stack([np.asarray(data[k], float) for k in keys])
    rpm[rpm <= 0] = np.nan
    ok = np.any(np.isfinite(rpm), axis=1)
    if np.count_nonzero(ok) < 2:
        return _command_speed(log)
    hz = np.nanmedian(rpm[ok], axis=1) / 60.0
    rate = log.rates["esc_status"].rate
    return RotorSpeed(data["t"][ok], hz,
                      f"esc_status: median esc_rpm of {len(keys)} ESCs, logged at {rate:.3g} Hz")


@dataclass
class Identification:
    """What :func:`identify` found.

    Attributes
    ----------
    log : FlightLog
    scales : VehicleScales
    residuals : list of Residual
    rotor : RotorSpeed or None
    findings : list of Finding
        Every classified peak, residual axes first, then the gyro.
    warnings : list of (name, text)
    notes : list of str
    sensor_rate : float or None
        The gyro's rate, Hz (sensor_combined), when logged.
    gyro : tuple or None
        (t s, body rates (n, 3) rad/s on vdva's axes, rate Hz) of sensor_combined's gyro on a
        uniform grid, when logged.
    """

    log: FlightLog
    scales: VehicleScales
    residuals: list
    rotor: RotorSpeed | None
    findings: list
    warnings: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    sensor_rate: float | None = None
    gyro: tuple | None = None

    def axis_findings(self, axis: str) -> list[Finding]:
        """The findings of the residual of ``axis``."""
        return [f for f in self.findings if f.signal == axis]


def _gain(rate: float):
    return lambda f: float(np.cos(np.pi * f / rate))


def _gyro(log: FlightLog) -> tuple | None:
    if not log.has("sensor_combined", *_GYRO):
        return None
    t, w = log.series("sensor_combined", *_GYRO)
    rate = log.rates["sensor_combined"].rate
    if rate <= 0:
        return None
    grid = np.linspace(t[0], t[-1], t.size)
    w = np.column_stack([np.interp(grid, t, w[:, k]) for k in range(3)]) * FLIP
    return grid, w, rate


def _gyro_fft(log: FlightLog) -> list[float]:
    data = log.topics.get("sensor_gyro_fft")
    if data is None:
        return []
    keys = [k for k in data if k.startswith("peak_frequencies")]
    vals = np.concatenate([np.asarray(data[k], float) for k in keys]) if keys else np.zeros(0)
    vals = vals[np.isfinite(vals) & (vals > 0)]
    return sorted(set(np.round(vals, 1))) if vals.size else []


def _cross(signal: str, found: list[Finding], res: list[Residual], gyro, fft: list[float]) -> list:
    """The signals a peak of ``signal`` is checked against: the same body axis only (a torque
    residual and the gyro about that axis), and sensor_gyro_fft's onboard peaks."""
    pairs = {"phi": "gyro x", "theta": "gyro y", "psi": "gyro z"}
    partner = pairs.get(signal) or {v: k for k, v in pairs.items()}.get(signal)
    out = [(float("inf"), fft, 0.03 * max(fft))] if fft else []
    if partner is None:
        return out
    if partner.startswith("gyro") and gyro is not None:
        t, _w, rate = gyro
    else:
        r = next((r for r in res if r.axis == partner), None)
        if r is None:
            return out
        t, rate = r.t, r.rate
    freqs = [f.frequency for f in found if f.signal == partner]
    return [*out, (rate, freqs, 2 * rate / segment_length(t.size, rate))]


def _unsynchronised(log: FlightLog, res: Residual) -> str | None:
    rates = {n: log.rates[n].rate for n in dict.fromkeys(res.topics) if n in log.rates}
    if not rates:
        return None
    lo, hi = min(rates.values()), max(rates.values())
    stamps = [log.topics[n]["t"] for n in rates]
    period = 1.0 / hi if hi > 0 else 0.0
    offset = max((float(np.abs(s - stamps[0]).max()) for s in stamps if s.size == stamps[0].size),
                 default=0.0)
    if hi <= 1.02 * lo and all(s.size == stamps[0].size for s in stamps) and offset <= 0.05 * period:
        return None
    what = ", ".join(f"{n} {r:.3g} Hz" for n, r in rates.items())
    why = "rates differ" if hi > 1.02 * lo else f"sample instants differ by up to {1e3 * offset:.3g} ms"
    return (f"{res.axis}: {what} interpolated linearly onto the {res.topics[0]} grid ({why}; content "
            f"near the slowest one's Nyquist {lo / 2:.3g} Hz is attenuated)")


def identify(path, design=None) -> Identification:
    """Identify the disturbances of the log at ``path``.

    Parameters
    ----------
    path : str or Path
        A PX4 ULog.
    design : Design, optional
        The vehicle's design (CONFIG): its m, J and setpoint scales when the log carries none.
    """
    log = read_log(path)
    scales = vehicle_scales(log, design)
    notes: list[str] = []
    res = residuals(log, scales, notes)
    rotor = rotor_speed(log)
    warnings = []
    if rotor is None:
        warnings.append(("no-rotor-speed", "no esc_status rpm and no actuator_motors: orders not tracked, "
                                           "rotor-locked disturbances cannot be told from fixed ones"))
    elif rotor.relative:
        warnings.append(("no-rotor-speed", f"no esc_status rpm: rotor speed from {rotor.source}; a peak "
                                           "that moves with it is reported as other, no harmonic named"))
    if not res:
        warnings.append(("no-setpoints", "no torque/thrust setpoint with rates or velocities: no force or "
                                         "torque residual; only the gyro's spectrum is analysed"))
    for r in res:
        msg = _unsynchronised(log, r)
        if msg:
            warnings.append(("unsynchronised", msg))
        notes.extend(r.notes)
    gyro = _gyro(log)
    found: list[Finding] = []
    for r in res:
        hz = rotor.on(r.t) if rotor is not None else None
        found.extend(classify_peaks(r.axis, r.t, r.value, r.rate, r.unit, rotor_hz=hz, gain=_gain(r.rate),
                                    relative=bool(rotor and rotor.relative)))
    if gyro is not None:
        t, w, rate = gyro
        hz = rotor.on(t) if rotor is not None else None
        for k, name in enumerate(("gyro x", "gyro y", "gyro z")):
            found.extend(classify_peaks(name, t, w[:, k], rate, "rad/s", rotor_hz=hz,
                                        relative=bool(rotor and rotor.relative)))
    fft = _gyro_fft(log)
    checked = [alias_status(f, _cross(f.signal, found, res, gyro, fft)) for f in found]
    if fft:
        listed = ", ".join(f"{v:g}" for v in fft)
        notes.append(f"sensor_gyro_fft peaks (onboard, full gyro rate): {listed} Hz")
    checked = group_harmonics(checked)
    alias = [f for f in checked if f.alias in ("possible alias", "alias")]
    if alias:
        warnings.append(("possible-alias", "; ".join(
            f"{f.signal} {f.frequency:.4g} Hz ({f.alias}; may be "
            f"{', '.join(f'{c:.4g}' for c in f.candidates[:4])} Hz)"
            for f in alias)))
    used = sorted({n for r in res for n in r.topics} | ({"sensor_combined"} if gyro else set()))
    warnings = log_warnings(log, used) + warnings
    return Identification(log, scales, res, rotor, checked, warnings, notes,
                          sensor_rate=gyro[2] if gyro else None, gyro=gyro)

