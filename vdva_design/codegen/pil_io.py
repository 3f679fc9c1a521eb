"""The binary files of a processor-in-the-loop run: ``inputs.bin`` and ``outputs.bin``.

Both are written and read by the harness of :mod:`vdva_design.codegen.firmware_files`
through semihosting; :mod:`vdva_design.codegen.firmware` writes the one and reads the
other with these. ``inputs.bin``: N records of little-endian float32, the 12
measurements, the 12 setpoints and, for a step with moving absorbers, its rotor speed
(rad/s) (:func:`~vdva_design.codegen.firmware_files.record_reals`). ``outputs.bin``: the
uint32 header :data:`~vdva_design.codegen.firmware_files.HEADER_FIELDS`, then N outputs,
N status words and N states.

Examples
--------
>>> len(encode_records(np.zeros((2, 12)), np.zeros((2, 12)), np.full(2, 31.4)))
200
"""

from __future__ import annotations

import numpy as np

from vdva_design.codegen.firmware_files import HEADER_FIELDS, MAGIC, MAX_STEPS

__all__ = ["check_rotor_speed", "decode_outputs", "encode_records"]


def check_rotor_speed(takes_rotor_speed: bool, rotor_speed) -> None:
    """Raise ``ValueError`` unless ``rotor_speed`` (the vectors' rotor speeds, rad/s, or None)
    is given exactly when the step takes the rotor speed."""
    if takes_rotor_speed and rotor_speed is None:
        raise ValueError("the step takes the rotor speed (moving absorbers): the vectors need "
                         "rotor_speed")
    if not takes_rotor_speed and rotor_speed is not None:
        raise ValueError("the step takes no rotor speed, but the vectors carry one")


def encode_records(measurement, setpoint, rotor_speed=None) -> bytes:
    """``inputs.bin`` of (n, 12) measurements, (n, 12) setpoints and optionally n rotor speeds.

    Raises
    ------
    ValueError
        Shapes that do not fit, or n outside 1 … MAX_STEPS (the firmware's buffers).
    """
    y = np.asarray(measurement, float)
    r = np.asarray(setpoint, float)
    cols = [y, r]
    if y.ndim != 2 or y.shape[1] != 12 or r.shape != y.shape:
        raise ValueError(f"needs (n, 12) measurement and setpoint arrays, got {y.shape}, {r.shape}")
    if rotor_speed is not None:
        w = np.asarray(rotor_speed, float)
        if w.shape != (len(y),):
            raise ValueError(f"needs {len(y)} rotor speeds, one a row, got shape {w.shape}")
        cols.append(w[:, None])
    if not 0 < len(y) <= MAX_STEPS:
        raise ValueError(f"needs 1 to {MAX_STEPS} rows (the firmware's buffers), got {len(y)}")
    return np.hstack(cols).astype("<f4").tobytes()


def decode_outputs(blob: bytes) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray]:
    """The header (field → value), outputs (n, n_output), status words (n,) and states
    (n, n_state) of ``outputs.bin`` (float64 and int64).

    Raises
    ------
    ValueError
        Too short, a wrong magic, version or real size, or a size the header does not give.
    """
    nh = len(HEADER_FIELDS)
    if len(blob) < 4 * nh:
        raise ValueError(f"too short ({len(blob)} bytes)")
    head = dict(zip(HEADER_FIELDS, np.frombuffer(blob[:4 * nh], "<u4").tolist(), strict=True))
    n, n_out, nxs = head["n_records"], head["n_output"], head["n_state"]
    size = 4 * nh + n * ((n_out + nxs) * head["real_size"] + 4)
    if head["magic"] != MAGIC or head["version"] != 1 or head["real_size"] != 4 or len(blob) != size:
        raise ValueError(f"unexpected header {head} or size {len(blob)} (expected {size})")
    body = 4 * nh + 4 * n * n_out
    outputs = np.frombuffer(blob[4 * nh:body], "<f4").reshape(n, n_out).astype(np.float64)
    status = np.frombuffer(blob[body:body + 4 * n], "<u4").astype(np.int64)
    states = np.frombuffer(blob[body + 4 * n:], "<f4").reshape(n, nxs).astype(np.float64)
    return head, outputs, status, states
