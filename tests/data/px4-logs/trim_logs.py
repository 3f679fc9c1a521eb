"""Write the trimmed copies of this folder from the original PX4 logs.

Usage: ``python3 tests/data/px4-logs/trim_logs.py ORIGINALS_DIR`` (the folder holding
``sample.ulg``, ``motor_failure.ulg``, ``gps_interference.ulg``). Each copy keeps, unchanged
(same timestamps, same float32 values), only the topics and fields ``vdva identify`` reads,
and every initial parameter and info message; the rest of the log is dropped to keep the
repository light. The copies are written by vdva's ULog writer and read by pyulog.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
from pyulog import ULog

from vdva_design.sim.ulog_writer import UlogTopic, write_ulog

#: topic → the field prefixes kept.
KEEP = {
    "vehicle_angular_velocity": ("xyz",),
    "vehicle_attitude": ("rollspeed", "pitchspeed", "yawspeed", "q"),
    "vehicle_torque_setpoint": ("xyz",),
    "vehicle_thrust_setpoint": ("xyz",),
    "actuator_controls_0": ("control",),
    "actuator_motors": ("control",),
    "vehicle_local_position": ("x", "y", "z", "vx", "vy", "vz"),
    "sensor_combined": ("gyro_rad", "gyro_clipping", "accelerometer_clipping"),
    "sensor_gyro_fft": ("peak_frequencies_x", "peak_frequencies_y", "peak_frequencies_z"),
}
_ARRAY = re.compile(r"^(\w+)\[(\d+)\]$")


def _topic(d) -> UlogTopic | None:
    types = {f.field_name: f.type_str for f in d.field_data}
    fields, data, seen = [("uint64_t", "timestamp", 1)], {"timestamp": d.data["timestamp"]}, set()
    if d.name == "esc_status":
        n = int(np.max(d.data["esc_count"])) if "esc_count" in d.data else 8
        n = max(1, min(n, 8))
        esc = {"timestamp": np.column_stack([d.data[f"esc[{i}].timestamp"] for i in range(n)]),
               "esc_rpm": np.column_stack([d.data[f"esc[{i}].esc_rpm"] for i in range(n)])}
        return UlogTopic("esc_status", (fields[0], ("uint8_t", "esc_count", 1), ("esc_report", "esc", n)),
                         {**data, "esc_count": d.data["esc_count"], "esc": esc}, d.multi_id,
                         nested={"esc_report": (("uint64_t", "timestamp", 1), ("int32_t", "esc_rpm", 1))})
    for name in types:
        m = _ARRAY.match(name)
        base = m.group(1) if m else name
        if base in seen or base == "timestamp" or base not in KEEP[d.name]:
            continue
        seen.add(base)
        if m:
            count = sum(1 for k in types if k.startswith(base + "["))
            fields.append((types[name], base, count))
            data[base] = np.column_stack([d.data[f"{base}[{i}]"] for i in range(count)])
        else:
            fields.append((types[name], base, 1))
            data[base] = d.data[name]
    return UlogTopic(d.name, tuple(fields), data, d.multi_id) if len(fields) > 1 else None


def trim(src: Path, dst: Path) -> None:
    """Write the trimmed copy of ``src`` at ``dst``."""
    log = ULog(str(src))
    topics = [t for d in log.data_list if d.name in KEEP or d.name == "esc_status"
              if (t := _topic(d)) is not None]
    info = {k: v for k, v in log.msg_info_dict.items() if isinstance(v, str | int | float)}
    write_ulog(dst, topics, info=info, parameters=log.initial_parameters, start_us=log.start_timestamp)


if __name__ == "__main__":
    here = Path(__file__).parent
    for name in ("sample.ulg", "motor_failure.ulg", "gps_interference.ulg"):
        trim(Path(sys.argv[1]) / name, here / name)
