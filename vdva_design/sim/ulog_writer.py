"""A writer of PX4's ULog format (version 1): definitions, info, parameters, data.

pyulog (the maintained Python ULog package) reads but does not write, so the format is
written here, after PX4's specification ("ULog File Format", docs.px4.io): a 16-byte
header (magic ``ULog\\x01\\x12\\x35``, version 1, start time µs), a flag-bits message
``B``, then the definitions (``F`` formats, ``I`` info, ``M`` multi info, ``P`` initial
parameters), then ``A`` (add logged message: subscription id → format) and the ``D`` data
messages in time order. Every message is a little-endian header (uint16 size of the
payload, uint8 type) and its payload. A data message's payload is the uint16 subscription
id and the packed fields of its format, the first of which is ``uint64_t timestamp`` (µs).

Nested types (``esc_report[8] esc`` of ``esc_status``) are formats of their own, written
before the formats that use them.

Examples
--------
>>> import io, numpy as np
>>> t = UlogTopic("demo", (("uint64_t", "timestamp", 1), ("float", "xyz", 3)),
...               {"timestamp": np.array([0, 1000]), "xyz": np.ones((2, 3))})
>>> buf = io.BytesIO()
>>> write_ulog(buf, [t], info={"sys_name": "vdva"})
>>> from pyulog import ULog
>>> _ = buf.seek(0)
>>> ULog(buf).get_dataset("demo").data["xyz[2]"].tolist()
[1.0, 1.0]
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np

__all__ = ["ULOG_TYPES", "UlogTopic", "write_ulog"]

#: ULog's basic types and their little-endian NumPy codes.
ULOG_TYPES = {"int8_t": "<i1", "uint8_t": "<u1", "int16_t": "<i2", "uint16_t": "<u2",
              "int32_t": "<i4", "uint32_t": "<u4", "int64_t": "<i8", "uint64_t": "<u8",
              "float": "<f4", "double": "<f8", "bool": "<u1", "char": "S1"}

_MAGIC = b"ULog\x01\x12\x35"


@dataclass(frozen=True)
class UlogTopic:
    """One logged topic: its format and its samples.

    Attributes
    ----------
    name : str
        The format (message) name, e.g. ``"vehicle_attitude"``.
    fields : tuple of (type, name, count)
        The format's fields in order; ``type`` a key of :data:`ULOG_TYPES` or the name of
        a nested format of ``nested``; ``count`` 1 for a scalar, else an array length. The
        first must be ``("uint64_t", "timestamp", 1)``.
    data : mapping of name → array
        One array per field, of shape (n,) or (n, count); a nested field's value is a
        mapping of its own fields' arrays of shape (n, count) (or (n, count, k)). A field
        not given is written as zeros.
    multi_id : int
        The instance (``esc_status`` 0, ``actuator_outputs`` 1, ...).
    nested : mapping of name → fields
        The nested formats this topic uses, by type name.
    """

    name: str
    fields: tuple
    data: Mapping[str, object]
    multi_id: int = 0
    nested: Mapping[str, tuple] = field(default_factory=dict)

    def __post_init__(self):
        if not self.fields or tuple(self.fields[0]) != ("uint64_t", "timestamp", 1):
            raise ValueError(f"{self.name}: the first field must be uint64_t timestamp")

    @property
    def size(self) -> int:
        """The number of samples n."""
        return int(np.asarray(self.data["timestamp"]).shape[0])


def _dtype(fields, nested) -> np.dtype:
    parts = []
    for typ, name, count in fields:
        base = _dtype(nested[typ], nested) if typ in nested else np.dtype(ULOG_TYPES[typ])
        parts.append((name, base) if count == 1 else (name, base, (count,)))
    return np.dtype(parts)          # packed: no alignment, as ULog


def _format_text(name: str, fields) -> str:
    body = ";".join(f"{typ} {fname}" if count == 1 else f"{typ}[{count}] {fname}"
                    for typ, fname, count in fields)
    return f"{name}:{body};"


def _message(kind: bytes, payload: bytes) -> bytes:
    if len(payload) > 0xFFFF:
        raise ValueError(f"ULog message {kind!r} too long ({len(payload)} bytes)")
    return struct.pack("<HB", len(payload), kind[0]) + payload


def _typed_value(value) -> tuple[str, bytes]:
    if isinstance(value, bool | np.bool_):
        return "int32_t", struct.pack("<i", int(value))
    if isinstance(value, int | np.integer):
        return "int32_t", struct.pack("<i", int(value))
    if isinstance(value, float | np.floating):
        return "float", struct.pack("<f", float(value))
    text = str(value).encode("utf-8")
    return f"char[{len(text)}]", text


def _key_value(key: str, value) -> bytes:
    typ, raw = _typed_value(value)
    k = f"{typ} {key}".encode()
    return struct.pack("<B", len(k)) + k + raw


def _fill(record: np.ndarray, data: Mapping, fields, nested) -> None:
    for typ, name, _count in fields:
        if name not in data:
            continue
        value = data[name]
        if typ in nested:
            _fill(record[name], value, nested[typ], nested)
        else:
            record[name] = np.asarray(value)


def _records(topic: UlogTopic, msg_id: int) -> tuple[np.ndarray, np.ndarray]:
    """(timestamps, bytes of each ``D`` message as rows of uint8)."""
    body = _dtype(topic.fields, topic.nested)
    full = np.dtype([("size", "<u2"), ("type", "<u1"), ("msg_id", "<u2"), ("body", body)])
    rec = np.zeros(topic.size, dtype=full)
    rec["size"] = 2 + body.itemsize
    rec["type"] = ord("D")
    rec["msg_id"] = msg_id
    _fill(rec["body"], topic.data, topic.fields, topic.nested)
    stamps = rec["body"]["timestamp"].astype(np.uint64)
    return stamps, rec.view(np.uint8).reshape(topic.size, full.itemsize)


def write_ulog(target: str | Path | BinaryIO, topics: Sequence[UlogTopic], *,
               info: Mapping[str, object] | None = None,
               parameters: Mapping[str, float | int] | None = None,
               multi_info: Mapping[str, str] | None = None, start_us: int = 0) -> None:
    """Write ``topics`` as one ULog file (or into an open binary stream).

    Parameters
    ----------
    target : path or binary stream
    topics : sequence of UlogTopic
        One subscription each, in order (subscription ids 0, 1, ...).
    info : mapping, optional
        ``I`` messages: key → str, int (int32_t) or float (float).
    parameters : mapping, optional
        ``P`` initial parameters: name (≤ 16 characters, PX4's limit) → int32_t or float.
    multi_info : mapping, optional
        ``M`` messages (one part each): key → text.
    start_us : int
        The header's timestamp, µs.
    """
    out = [_MAGIC + bytes([1]) + struct.pack("<Q", int(start_us))]
    out.append(_message(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0)))
    written = set()
    for t in topics:
        for name, fields in t.nested.items():
            if name not in written:
                out.append(_message(b"F", _format_text(name, fields).encode()))
                written.add(name)
        if t.name not in written:
            out.append(_message(b"F", _format_text(t.name, t.fields).encode()))
            written.add(t.name)
    for key, value in (info or {}).items():
        out.append(_message(b"I", _key_value(key, value)))
    for key, text in (multi_info or {}).items():
        out.append(_message(b"M", b"\x00" + _key_value(key, str(text))))
    for key, value in (parameters or {}).items():
        if len(key) > 16:
            raise ValueError(f"parameter name {key!r} longer than 16 characters")
        out.append(_message(b"P", _key_value(key, value)))
    stamps, rows = [], []
    for msg_id, t in enumerate(topics):
        name = t.name.encode()
        out.append(_message(b"A", struct.pack("<BH", t.multi_id, msg_id) + name))
        s, r = _records(t, msg_id)
        stamps.append(s)
        rows.append(r)
    order = np.argsort(np.concatenate(stamps) if stamps else np.zeros(0), kind="stable")
    index = np.concatenate([np.full(len(s), k) for k, s in enumerate(stamps)]) if stamps else []
    local = np.concatenate([np.arange(len(s)) for s in stamps]) if stamps else []
    out.extend(rows[index[i]][local[i]].tobytes() for i in order)
    blob = b"".join(out)
    if isinstance(target, str | Path):
        Path(target).write_bytes(blob)
    else:
        target.write(blob)
