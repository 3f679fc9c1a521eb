r"""Disturbances whose frequency moves: ramp, step, sweep, and their exact phase.

A moving disturbance is a :class:`~vdva_design.scenarios.scenario.Disturbance` with a
``frequency`` profile: A·sin θ(t) for t > start, where θ is the exact integral of the
instantaneous frequency ω(t),

.. math:: θ(t) = Ω t + φ \quad (t < t_0), \qquad θ(t) = θ_0 + \int_{t_0}^{t} ω(s)\,ds,

so θ is continuous everywhere (also where ω jumps) and the signal has no phase jump.
Before the profile begins, ω = Ω (the disturbance's ``omega``) and the signal is the
fixed one, sin(Ω t + φ), in absolute time.

Every profile is, in closed form, a piecewise-linear ω: a list of *segments*
(t_k, θ_k, ω_k, s_k), k = 0 … K − 1, with ω(t) = ω_k + s_k (t − t_k) and
θ(t) = θ_k + ω_k (t − t_k) + ½ s_k (t − t_k)² for t_k ≤ t < t_{k+1} (segment 0 also for
t < t_1). θ_{k+1} is θ_k's segment evaluated at t_{k+1} (:func:`frequency_segments`), so
the phase is continuous at every breakpoint by construction. The simulator's loop takes
the segments' numbers as its runtime parameters ``p`` and only their count K as its
structure (:func:`frequency_structure`).

Kinds (the ``frequency`` table of a disturbance in a ``[scenarios.NAME]`` table):

``ramp``  ``{kind = "ramp", start, rate, range, bounce = false, stop}``
    From ``start`` (s) ω moves at ``rate``·Ω per second (``rate`` a signed fraction of Ω
    per s, 0 < |rate| ≤ 10), clamped to Ω(1 ± ``range``) (0 < range ≤ 0.9). Without
    ``bounce`` it stops at the bound (or at ``stop``, s) and holds; with ``bounce`` it
    reverses at each bound (a triangle between Ω(1 − range) and Ω(1 + range)) until
    ``stop`` (required), then holds.
``step``  ``{kind = "step", time, final}``
    ω jumps from Ω to ``final`` (rad/s) at ``time`` (s); θ stays continuous.
``sweep`` ``{kind = "sweep", start, stop, final}``
    A linear chirp: ω goes linearly from Ω at ``start`` to ``final`` (rad/s) at ``stop``
    (s), then holds.

Examples
--------
>>> seg = frequency_segments(Ramp(start=1.0, rate=0.2, range=0.3), 10.0, 0.0)
>>> [tuple(round(float(v), 9) for v in row) for row in seg]
[(1.0, 10.0, 10.0, 0.0), (1.0, 10.0, 10.0, 2.0), (2.5, 27.25, 13.0, 0.0)]
>>> float(phase_values(Sweep(0.0, 2.0, 3.0), 1.0, 0.0, [2.0])[0])   # ∫₀² (1 + t) dt
4.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, fields
from typing import Any

import numpy as np

from vdva_design.config import reject_unknown_keys
from vdva_design.config_schema.schema import schema_key
from vdva_design.design import ConfigError

__all__ = [
    "FREQUENCY_KINDS",
    "MAX_RANGE",
    "MAX_RATE",
    "MAX_SEGMENTS",
    "FrequencyStep",
    "Ramp",
    "Segments",
    "Sweep",
    "frequency_bounds",
    "frequency_from_dict",
    "frequency_segments",
    "frequency_structure",
    "frequency_text",
    "frequency_values",
    "phase_values",
    "segment_count",
    "validate_frequency",
]

#: Largest |rate| of a ramp, fraction of Ω per s.
MAX_RATE = schema_key("scenarios.NAME.disturbances[].frequency.rate").high
#: Largest range of a ramp, fraction of Ω (ω stays ≥ 0.1 Ω > 0).
MAX_RANGE = schema_key("scenarios.NAME.disturbances[].frequency.range").high
#: Most segments of one profile (each is four runtime parameters and a select per stage).
MAX_SEGMENTS = 256


@dataclass(frozen=True)
class Ramp:
    """ω moves at ``rate``·Ω per s from ``start``, clamped to Ω(1 ± ``range``).

    Attributes
    ----------
    start : float
        s.
    rate : float
        Signed, fraction of Ω per s (0.2: +20 %/s).
    range : float
        Fraction of Ω.
    bounce : bool
        Reverse at each bound (a triangle) instead of holding there.
    stop : float or None
        s; the frequency holds from then on. Required with ``bounce``.
    """

    start: float
    rate: float
    range: float
    bounce: bool = False
    stop: float | None = None


@dataclass(frozen=True)
class FrequencyStep:
    """ω jumps from Ω to ``final`` (rad/s) at ``time`` (s), the phase continuous."""

    time: float
    final: float


@dataclass(frozen=True)
class Sweep:
    """A linear chirp: ω from Ω at ``start`` to ``final`` (rad/s) at ``stop`` (s), then held."""

    start: float
    stop: float
    final: float


@dataclass(frozen=True)
class Segments:
    """The structure of a profile: its number of segments only (what a compiled loop builds in)."""

    count: int


#: ``kind`` names of the ``frequency`` table.
FREQUENCY_KINDS = {"ramp": Ramp, "step": FrequencyStep, "sweep": Sweep}


# --------------------------------------------------------------------------- segments

def _breakpoints(profile, omega: float) -> list[tuple[float, float, float]]:
    """(t_k, ω_k, s_k) of every segment of ``profile`` on a disturbance of Ω = ``omega``."""
    if isinstance(profile, FrequencyStep):
        return [(profile.time, omega, 0.0), (profile.time, profile.final, 0.0)]
    if isinstance(profile, Sweep):
        slope = (profile.final - omega) / (profile.stop - profile.start)
        return [(profile.start, omega, 0.0), (profile.start, omega, slope),
                (profile.stop, profile.final, 0.0)]
    if not isinstance(profile, Ramp):
        raise TypeError(f"not a frequency profile: {profile!r}")
    slope = profile.rate * omega
    lo, hi = omega * (1.0 - profile.range), omega * (1.0 + profile.range)
    stop = math.inf if profile.stop is None else profile.stop
    out = [(profile.start, omega, 0.0)]
    t, w = profile.start, omega
    while t < stop and len(out) <= MAX_SEGMENTS:
        target = hi if slope > 0 else lo
        t_hit = t + (target - w) / slope
        out.append((t, w, slope))
        if t_hit >= stop:
            out.append((stop, w + slope * (stop - t), 0.0))
            break
        t, w = t_hit, target
        if not profile.bounce:
            out.append((t, w, 0.0))
            break
        slope = -slope
    return out


def frequency_segments(profile, omega: float, phase: float) -> np.ndarray:
    """The segments (t_k, θ_k, ω_k, s_k) of ``profile``: array (K, 4) in s, rad, rad/s, rad/s².

    θ_0 = Ω t_0 + φ (the fixed signal's phase at t_0); θ_{k+1} = θ_k + ω_k Δ + ½ s_k Δ²
    with Δ = t_{k+1} − t_k: the exact integral of ω, continuous at every breakpoint.
    """
    rows = _breakpoints(profile, float(omega))
    out = np.zeros((len(rows), 4))
    theta = float(omega) * rows[0][0] + float(phase)
    for k, (t, w, s) in enumerate(rows):
        if k:
            tp, _, wp, sp_ = out[k - 1]
            dt = t - tp
            theta = out[k - 1, 1] + wp * dt + 0.5 * sp_ * dt * dt
        out[k] = (t, theta, w, s)
    return out


def segment_count(profile) -> int:
    """K, the number of segments of ``profile`` (a :class:`Segments` gives its own count)."""
    if isinstance(profile, Segments):
        return profile.count
    return len(_breakpoints(profile, 1.0))


def frequency_structure(profile) -> Segments | None:
    """What a compiled loop builds in of ``profile``: its segment count (None: a fixed frequency)."""
    return None if profile is None else Segments(segment_count(profile))


def _active(seg: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the segment of every time of ``t`` (the last with t_k ≤ t; 0 before t_1)."""
    idx = np.zeros(t.shape, dtype=int)
    for k in range(1, seg.shape[0]):
        idx = np.where(t >= seg[k, 0], k, idx)
    return idx


def phase_values(profile, omega: float, phase: float, t) -> np.ndarray:
    """θ(t), rad, on times ``t`` (s): the exact integral of the instantaneous frequency."""
    t = np.asarray(t, dtype=float)
    seg = frequency_segments(profile, omega, phase)
    k = _active(seg, t)
    tau = t - seg[k, 0]
    return seg[k, 1] + seg[k, 2] * tau + 0.5 * seg[k, 3] * tau * tau


def frequency_values(profile, omega: float, t) -> np.ndarray:
    """ω(t) = dθ/dt, rad/s, on times ``t`` (s)."""
    t = np.asarray(t, dtype=float)
    seg = frequency_segments(profile, omega, 0.0)
    k = _active(seg, t)
    return seg[k, 2] + seg[k, 3] * (t - seg[k, 0])


def frequency_bounds(profile, omega: float) -> tuple[float, float]:
    """The smallest and largest instantaneous frequency of ``profile``, rad/s."""
    seg = frequency_segments(profile, omega, 0.0)
    ends = [omega, *seg[:, 2]]
    for k in range(seg.shape[0] - 1):
        ends.append(seg[k, 2] + seg[k, 3] * (seg[k + 1, 0] - seg[k, 0]))
    return float(min(ends)), float(max(ends))


def frequency_text(profile) -> str:
    """One line describing ``profile`` (for the scenario table).

    Examples
    --------
    >>> frequency_text(Ramp(25.0, 0.2, 0.3, bounce=True, stop=45.0))
    'ramp ±20 %/s over ±30 % from 25 s, reversing at the bounds, until 45 s'
    """
    if isinstance(profile, FrequencyStep):
        return f"step to {profile.final:g} rad/s at {profile.time:g} s"
    if isinstance(profile, Sweep):
        return f"linear sweep to {profile.final:g} rad/s over [{profile.start:g}, {profile.stop:g}] s"
    sign = "±" if profile.bounce else ("+" if profile.rate > 0 else "−")
    text = (f"ramp {sign}{abs(profile.rate) * 100:g} %/s over ±{profile.range * 100:g} % "
            f"from {profile.start:g} s")
    if profile.bounce:
        text += ", reversing at the bounds"
    return text + ("" if profile.stop is None else f", until {profile.stop:g} s")


# --------------------------------------------------------------------------- validation, TOML

def _number(where: str, value: Any, lo: float = -math.inf, hi: float = math.inf, *,
            open_lo: bool = False, text: str | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(where, f"must be a finite number, got {value!r}")
    value = float(value)
    if value < lo or value > hi or (open_lo and value == lo):
        raise ConfigError(where, f"must be in {text}, got {value:g}")
    return value


def validate_frequency(profile, omega: float, where: str, *, nyquist: float = math.inf) -> None:
    """Check a profile on a disturbance of Ω = ``omega`` rad/s; :class:`ConfigError` naming the field.

    Ω > 0; ramp: start finite, 0 < |rate| ≤ :data:`MAX_RATE`, 0 < range ≤ :data:`MAX_RANGE`,
    stop > start (required with bounce); step: time finite, 0 < final; sweep: start < stop,
    0 < final; at most :data:`MAX_SEGMENTS` segments; every instantaneous frequency below
    ``nyquist`` (rad/s: π over the integration step).
    """
    if not isinstance(profile, tuple(FREQUENCY_KINDS.values())):
        raise ConfigError(where, f"must be a frequency profile ({', '.join(FREQUENCY_KINDS)})")
    if not omega > 0.0:
        raise ConfigError(f"{where.rsplit('.', 1)[0]}.omega",
                          f"must be > 0 for a moving frequency, got {omega:g}")
    if isinstance(profile, Ramp):
        _number(f"{where}.start", profile.start)
        rate = _number(f"{where}.rate", profile.rate, -MAX_RATE, MAX_RATE,
                       text=f"[-{MAX_RATE:g}, {MAX_RATE:g}] fraction of omega per s, not 0")
        if rate == 0.0:
            raise ConfigError(f"{where}.rate", f"must be in [-{MAX_RATE:g}, {MAX_RATE:g}] "
                              "fraction of omega per s, not 0")
        _number(f"{where}.range", profile.range, 0.0, MAX_RANGE, open_lo=True,
                text=f"(0, {MAX_RANGE:g}] fraction of omega")
        if not isinstance(profile.bounce, bool):
            raise ConfigError(f"{where}.bounce", "must be true or false")
        if profile.stop is None and profile.bounce:
            raise ConfigError(f"{where}.stop", "is required with bounce = true")
        if profile.stop is not None:
            _number(f"{where}.stop", profile.stop, profile.start, open_lo=True,
                    text=f"(start = {profile.start:g}, ∞) s")
    elif isinstance(profile, FrequencyStep):
        _number(f"{where}.time", profile.time)
        _number(f"{where}.final", profile.final, 0.0, nyquist, open_lo=True,
                text=f"(0, {nyquist:g}) rad/s")
    else:
        start = _number(f"{where}.start", profile.start)
        _number(f"{where}.stop", profile.stop, start, open_lo=True, text=f"(start = {start:g}, ∞) s")
        _number(f"{where}.final", profile.final, 0.0, nyquist, open_lo=True,
                text=f"(0, {nyquist:g}) rad/s")
    count = segment_count(profile)
    if count > MAX_SEGMENTS:
        raise ConfigError(f"{where}.stop", f"gives {count} segments; at most {MAX_SEGMENTS} "
                          "(shorten [start, stop] or lower the rate)")
    top = frequency_bounds(profile, omega)[1]
    if top >= nyquist:
        raise ConfigError(where, f"reaches {top:g} rad/s, must stay below π/step = {nyquist:g} rad/s")


def frequency_from_dict(data: Any, where: str):
    """A profile from its TOML table ``{kind = "ramp" | "step" | "sweep", …}`` (not yet validated).

    Examples
    --------
    >>> frequency_from_dict({"kind": "step", "time": 3.0, "final": 6.0}, "f")
    FrequencyStep(time=3.0, final=6.0)
    """
    if not isinstance(data, Mapping):
        raise ConfigError(where, "must be a table {kind = ..., ...}")
    data = dict(data)
    kind = data.pop("kind", None)
    if kind not in FREQUENCY_KINDS:
        raise ConfigError(f"{where}.kind", f"must be one of {', '.join(FREQUENCY_KINDS)}, "
                          f"got {kind!r}")
    cls = FREQUENCY_KINDS[kind]
    reject_unknown_keys(data, {f.name for f in fields(cls)}, where)
    missing = [f.name for f in fields(cls) if f.name not in data and f.default is MISSING]
    if missing:
        raise ConfigError(f"{where}.{missing[0]}", "is required")
    return cls(**data)
