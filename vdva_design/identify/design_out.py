"""What the controller can take: each peak to an absorber or to a sensor-side filter, and the CONFIG.

:func:`decide` gives every :class:`~vdva_design.identify.classify.Finding` a target and its
reason:

* ``absorber``: a residual's (a force or torque's) ``fixed`` or ``rotor-locked`` peak, in band,
  strong enough (≥ :data:`ABSORBER_SNR_DB` over the floor, confidence ≥
  :data:`ABSORBER_CONFIDENCE`, ≥ :data:`ABSORBER_SHARE` of the axis' strongest peak), whose
  highest frequency Ω is inside the controller's band (Ω ≤ ½·π·rate, the declared range's
  limit of four samples per period) and the actuators' (Ω·τ_m ≤ 1: below the motor lag's
  corner, where the rotors still give ≥ 71 % of the force asked at ≤ 45° of lag). At most four
  per axis, the strongest.
* ``sensor-side filter``: a gyro peak (a vibration of the measurement, not a force the loop
  must cancel), a peak that may be an alias (its true frequency unknown), or one beyond the
  controller's or the actuators' band.
* ``none``: too weak, or ``other`` (neither fixed nor at a whole rotor order).

:func:`identified_config` writes those absorbers into the CONFIG (the one given, else the
paper's design): ``source = "fixed"`` at Ω = 2πf, or ``source = "rotor"`` with the harmonic k
and the declared range k × the rotor speed's 1st–99th percentiles widened by
:data:`RANGE_MARGIN`; each with the paper's mass m_a = M/2 (Section 4.1) as a start. An axis
whose residual was analysed and shows no such peak gets no absorber. The gains the CONFIG
gives were chosen for other absorbers, so a ``[tuning] method = "paper"`` (the default)
becomes ``"place"`` (each axis' poles placed at −Ω_1, the decay ceiling of one absorber;
``"optimal"`` is kept). The result is validated by :func:`~vdva_design.config.design_from_dict`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

from vdva_design.config import design_from_dict
from vdva_design.design import AXES, Design
from vdva_design.identify.classify import Finding

__all__ = ["ABSORBER_CONFIDENCE", "ABSORBER_SHARE", "ABSORBER_SNR_DB", "RANGE_MARGIN", "Decision", "decide",
           "identified_config"]

#: An absorber's peak is at least this far above the floor, dB.
ABSORBER_SNR_DB = 10.0

#: ... with at least this confidence.
ABSORBER_CONFIDENCE = 0.99

#: ... and at least this fraction of the axis' strongest peak's amplitude.
ABSORBER_SHARE = 0.05

#: A rotor absorber's declared range: the observed one widened by this fraction each way.
RANGE_MARGIN = 0.05

_PER_AXIS = 4


@dataclass(frozen=True)
class Decision:
    """Where one finding goes: ``target`` (``"absorber"``, ``"sensor-side filter"``, ``"none"``)
    and ``reason``."""

    finding: Finding
    target: str
    reason: str


def _omega_max(f: Finding) -> float:
    hi = f.frequency_range[1] if f.frequency_range else f.frequency
    return 2 * math.pi * hi * ((1 + RANGE_MARGIN) if f.frequency_range else 1.0)


def _decide_one(f: Finding, strongest: float, design: Design) -> tuple[str, str]:
    if f.signal not in AXES:
        if f.alias in ("possible alias", "alias"):
            return "sensor-side filter", (f"a vibration of the measured rate, {f.alias} (may be "
                                          f"{', '.join(f'{c:.4g}' for c in f.candidates[:4])} Hz): log the "
                                          "gyro faster or read sensor_gyro_fft before placing a notch")
        return ("sensor-side filter",
                "a vibration of the measured rate, not a force or torque the loop cancels")
    if f.alias in ("possible alias", "alias"):
        return "sensor-side filter", (f"{f.alias}: the true frequency may be any of "
                                      f"{', '.join(f'{c:.4g}' for c in f.candidates[:4])} Hz, so no absorber "
                                      "is tuned to the seen one; log faster or filter on the sensor side")
    if f.kind == "other":
        moved = f.harmonic is None and f.frequency_range is not None
        return "none", ("its frequency moved with the motor commands: log esc_status to place a "
                        "rotor-driven absorber" if moved else
                        "neither fixed nor at a whole order of the logged rotor speed")
    weak = f.amplitude < ABSORBER_SHARE * strongest
    if f.snr_db < ABSORBER_SNR_DB or f.confidence < ABSORBER_CONFIDENCE or weak:
        return "none", (f"below the absorber threshold ({f.snr_db:.1f} dB over the floor, confidence "
                        f"{f.confidence:.3f}, {f.amplitude / strongest:.0%} of the axis' strongest)")
    w = _omega_max(f)
    rate = design.controller.rate
    if w > 0.5 * math.pi * rate:
        return "sensor-side filter", (f"Ω = {w:.4g} rad/s above ½·π·rate = {0.5 * math.pi * rate:.4g} rad/s "
                                      "(the controller's band for an absorber)")
    tau = design.vehicle.motor_time_constant
    if tau > 0 and w * tau > 1:
        gain = 1 / math.sqrt(1 + (w * tau) ** 2)
        return "sensor-side filter", (f"beyond the motor lag's corner 1/τ_m = {1 / tau:.4g} rad/s: "
                                      "the rotors "
                                      f"give {gain:.0%} of the force asked, lagged "
                                      f"{math.degrees(math.atan(w * tau)):.0f}°")
    act = (f"Ω τ_m = {w * tau:.2f} ≤ 1" if tau > 0 else
           "τ_m not stated (vehicle.motor_time_constant = 0): the actuators taken as ideal")
    return "absorber", f"Ω = {w:.4g} rad/s within ½·π·rate = {0.5 * math.pi * rate:.4g} rad/s; {act}"


def decide(findings: list[Finding], design: Design) -> list[Decision]:
    """A :class:`Decision` for each finding (see the module's docstring), in the same order."""
    strongest = {s: max(f.amplitude for f in findings if f.signal == s) for s in {f.signal for f in findings}}
    out = [Decision(f, *_decide_one(f, strongest[f.signal], design)) for f in findings]
    for axis in AXES:
        chosen = sorted((d for d in out if d.finding.signal == axis and d.target == "absorber"),
                        key=lambda d: -d.finding.amplitude)
        kept: list[Decision] = []
        for d in chosen:
            f = d.finding.frequency
            close = any(abs(f - k.finding.frequency) <= 0.01 * k.finding.frequency for k in kept)
            if close or len(kept) >= _PER_AXIS:
                why = "within 1 % of a stronger peak's absorber" if close else "a fifth absorber on the axis"
                out[out.index(d)] = Decision(d.finding, "none", why)
            else:
                kept.append(d)
    return out


def _absorber(f: Finding, mass: float, rate: float) -> dict:
    omega = 2 * math.pi * f.frequency
    entry: dict = {"omega": omega, "mass": mass}
    if f.kind == "rotor-locked" and f.frequency_range is not None:
        lo = 2 * math.pi * f.frequency_range[0] * (1 - RANGE_MARGIN)
        hi = min(_omega_max(f), 0.5 * math.pi * rate)
        entry.update(source="rotor", harmonic=float(f.harmonic), omega_min=min(lo, omega),
                     omega_max=max(hi, omega))
    return entry


def identified_config(decisions: list[Decision], design: Design, raw: dict | None, analysed: list[str],
                      name: str) -> tuple[dict, Design]:
    """The CONFIG (a TOML mapping) with the absorbers of ``decisions`` on the ``analysed`` axes,
    over ``raw`` (the given CONFIG's mapping; None: the paper's design), and its validated design.

    Raises :class:`~vdva_design.design.ConfigError` if the result does not validate.
    """
    data = copy.deepcopy(dict(raw or {}))
    data["name"] = name
    tuning = data.setdefault("tuning", {})
    if tuning.get("method", "paper") == "paper":
        tuning["method"] = "place"          # the given gains were chosen for other absorbers
    axes = data.setdefault("axes", {})
    for axis in analysed:
        mass = design.vehicle.axis_inertia(axis) / 2.0
        chosen = [d.finding for d in decisions if d.target == "absorber" and d.finding.signal == axis]
        entry = dict(axes.get(axis, {}))
        entry["absorbers"] = [_absorber(f, mass, design.controller.rate) for f in chosen]
        axes[axis] = entry
    return data, design_from_dict(data)
