"""A flight log as timed series: PX4 ULog read by pyulog, every topic's rate and Nyquist frequency.

Only PX4's ULog (``.ulg``) is read. ArduPilot DataFlash (``.bin``) and Betaflight blackbox
logs are refused with a one-line error: their readers (pymavlink's DFReader, orangebox) are
not dependencies of vdva and no reader of them is written here.

What a log can show is stated per topic (:class:`TopicRate`): its mean rate over the
samples' timestamps, its Nyquist frequency (half of it), the largest gap and the jitter.
:func:`log_warnings` names what limits the analysis: ``short-log``, ``gap``, ``clipping``.

Examples
--------
>>> import numpy as np
>>> rate = topic_rate("demo", np.arange(0.0, 10.0, 0.004))
>>> round(rate.rate, 3), round(rate.nyquist, 3), rate.gaps
(250.0, 125.0, 0)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pyulog import ULog

from vdva_design.design import ConfigError

__all__ = ["MIN_DURATION", "FlightLog", "TopicRate", "log_warnings", "read_log", "topic_rate"]

#: A log shorter than this (s) gives coarse spectra: ``short-log`` warning.
MIN_DURATION = 20.0

#: A sample interval above this multiple of the median is a gap.
GAP_FACTOR = 5.0


@dataclass(frozen=True)
class TopicRate:
    """How often one topic was logged.

    Attributes
    ----------
    name : str
        ``topic`` or ``topic[multi_id]`` for an instance other than 0.
    samples : int
    duration : float
        Last minus first timestamp, s.
    rate : float
        Mean rate (samples − 1)/duration, Hz (0 with fewer than two samples).
    nyquist : float
        rate/2, Hz: content above it appears, if at all, folded below it.
    gaps : int
        Sample intervals above :data:`GAP_FACTOR` × the median interval.
    longest_gap : float
        The largest interval, s.
    jitter : float
        Standard deviation of the intervals over their median (0: uniform).
    """

    name: str
    samples: int
    duration: float
    rate: float
    nyquist: float
    gaps: int
    longest_gap: float
    jitter: float


def topic_rate(name: str, t: np.ndarray) -> TopicRate:
    """The :class:`TopicRate` of a topic sampled at times ``t`` (s, increasing)."""
    t = np.asarray(t, dtype=float)
    if t.size < 2 or t[-1] <= t[0]:
        return TopicRate(name, int(t.size), 0.0, 0.0, 0.0, 0, 0.0, 0.0)
    dt = np.diff(t)
    med = float(np.median(dt))
    dur = float(t[-1] - t[0])
    rate = (t.size - 1) / dur
    gaps = int(np.count_nonzero(dt > GAP_FACTOR * med)) if med > 0 else 0
    return TopicRate(name, int(t.size), dur, rate, rate / 2.0, gaps, float(dt.max()),
                     float(np.std(dt) / med) if med > 0 else 0.0)


@dataclass
class FlightLog:
    """The topics of one log as arrays.

    Attributes
    ----------
    path : str
        The file's name (no folder).
    topics : dict
        ``name`` (``topic`` or ``topic[k]``) → {field name → ndarray}; ``"t"`` the time, s
        from the log's first data sample.
    rates : dict
        ``name`` → :class:`TopicRate`.
    parameters : dict
        The log's initial parameters (name → number).
    info : dict
        The log's info messages (key → value).
    dropouts : float
        Time the logger lost (pyulog's dropouts), s.
    """

    path: str
    topics: dict = field(default_factory=dict)
    rates: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    dropouts: float = 0.0

    def has(self, name: str, *fields: str) -> bool:
        """Whether topic ``name`` is logged with at least two samples and every field of ``fields``."""
        data = self.topics.get(name)
        return data is not None and data["t"].size >= 2 and all(f in data for f in fields)

    def series(self, name: str, *fields: str) -> tuple[np.ndarray, np.ndarray]:
        """(t, values (n, len(fields))) of topic ``name``; s and the fields' units."""
        data = self.topics[name]
        return data["t"], np.column_stack([np.asarray(data[f], dtype=float) for f in fields])

    @property
    def duration(self) -> float:
        """The longest topic's span, s."""
        return max((r.duration for r in self.rates.values()), default=0.0)


def read_log(path: str | Path) -> FlightLog:
    """Read a PX4 ULog into a :class:`FlightLog`.

    Raises
    ------
    ConfigError
        The file is missing, is not a ULog, or is another autopilot's format (one line
        naming the file and what is read).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError("LOG", f"no such file: {path.name}")
    suffix = path.suffix.lower()
    if suffix in (".bin", ".log") or suffix in (".bbl", ".bfl", ".txt"):
        raise ConfigError("LOG", f"{path.name}: only PX4 ULog (.ulg) is read; ArduPilot DataFlash "
                                 "and Betaflight blackbox logs are not supported")
    with path.open("rb") as fh:
        if fh.read(7) != b"ULog\x01\x12\x35":
            raise ConfigError("LOG", f"{path.name}: not a ULog file (no ULog header)")
    try:
        ulog = ULog(str(path))
    except Exception as exc:          # pyulog raises many kinds on a corrupt file
        raise ConfigError("LOG", f"{path.name}: unreadable ULog ({exc})") from exc
    stamps = [int(d.data["timestamp"][0]) for d in ulog.data_list if len(d.data["timestamp"])]
    t0 = min(stamps, default=0)
    log = FlightLog(path=path.name, parameters=dict(ulog.initial_parameters),
                    info=dict(ulog.msg_info_dict.items()),
                    dropouts=sum(d.duration for d in ulog.dropouts) * 1e-3)
    for d in ulog.data_list:
        name = d.name if d.multi_id == 0 else f"{d.name}[{d.multi_id}]"
        t = (d.data["timestamp"].astype(np.int64) - t0) * 1e-6
        order = np.argsort(t, kind="stable")
        data = {k: v[order] for k, v in d.data.items() if not k.startswith("_padding")}
        data["t"] = t[order]
        log.topics[name] = data
        log.rates[name] = topic_rate(name, t[order])
    return log


def log_warnings(log: FlightLog, used: list[str]) -> list[tuple[str, str]]:
    """(name, text) of what limits the analysis of the topics ``used``.

    ``short-log``: shorter than :data:`MIN_DURATION`; ``gap``: a sample interval above
    :data:`GAP_FACTOR` × the median in a used topic, or the logger's dropouts; ``clipping``:
    sensor_combined's clipping counters, or a motor command at its end (≥ 0.999 of full
    scale) in ≥ 1 % of the samples.
    """
    out = []
    if log.duration < MIN_DURATION:
        out.append(("short-log", f"the log spans {log.duration:.1f} s (< {MIN_DURATION:g} s): "
                                 "coarse frequency resolution, few spectral averages"))
    for name in used:
        r = log.rates.get(name)
        if r is not None and r.gaps:
            out.append(("gap", f"{name}: {r.gaps} gap(s), the longest {r.longest_gap:.3f} s "
                               f"(median interval {1.0 / r.rate:.4f} s)"))
    if log.dropouts > 0:
        out.append(("gap", f"the logger dropped {log.dropouts:.3f} s of data"))
    sc = log.topics.get("sensor_combined", {})
    for key in ("gyro_clipping", "accelerometer_clipping"):
        if key in sc and np.count_nonzero(sc[key]):
            out.append(("clipping", f"sensor_combined.{key} is nonzero in "
                                    f"{np.count_nonzero(sc[key])} samples: the sensor saturated"))
    for name in ("actuator_motors", "actuator_controls_0"):
        data = log.topics.get(name)
        if data is None:
            continue
        cols = [k for k in data if k.startswith("control[")][:4]
        vals = np.column_stack([data[k] for k in cols]).astype(float) if cols else np.zeros((0, 0))
        frac = float(np.mean(np.any(np.abs(vals) >= 0.999, axis=1))) if vals.size else 0.0
        if frac >= 0.01:
            out.append(("clipping", f"{name}: a command at full scale in {100 * frac:.1f} % of the samples"))
    return out
