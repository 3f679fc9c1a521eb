"""A simulated run as a PX4 ULog: PX4's topic and field names, so flight tools open it.

:func:`run_topics` maps a :class:`~vdva_design.sim.simulate.SimulationResult` to PX4's
topics and :func:`write_run_ulog` writes them with :func:`~vdva_design.sim.ulog_writer.write_ulog`.
What is logged is what ``trajectory.csv`` holds (the true pose, the applied inputs) plus the
true rates and velocities, in PX4's frames:

* **Frames.** vdva's world frame has z up and its body frame z along the thrust; PX4's are
  NED and FRD. Both are turned by π about x: (x, y, z) → (x, −y, −z), for positions,
  velocities, body rates and torques (:data:`FLIP`); the attitude quaternion (body to world,
  :func:`~vdva_design.model.attitude.quaternion_from_angles`) becomes (w, x, −y, −z).
  Reading back: undo the flip and take
  :func:`~vdva_design.model.attitude.measurement_from_quaternion`.
* **Setpoints, normalised as PX4's.** ``vehicle_thrust_setpoint.xyz = (0, 0, −u/max_thrust)``,
  ``vehicle_torque_setpoint.xyz = FLIP·τ / max_torque``, ``actuator_motors.control[i] =
  F_i / F_ref`` with F_i the rotor forces of Eq. 1 (:func:`~vdva_design.model.rotors.rotor_forces`)
  and F_ref the per-rotor limit, or max_thrust/4 without one. The scales are the log's
  parameters ``VDVA_MAX_THR``, ``VDVA_MAX_TQ_R/P/Y``, ``VDVA_F_REF`` (N, N·m), with the
  vehicle's ``VDVA_MASS``, ``VDVA_JX/JY/JZ``, ``VDVA_ARM``, ``VDVA_DRAG`` and ``VDVA_TAU_M``:
  what ``vdva identify`` reads when no CONFIG is given.
* **Rotor speed.** ``esc_status.esc[i].esc_rpm``: the rigid-body plant's rotor speeds, or
  the ``rotor_speed`` given (rad/s, one value per row, the same for the four ESCs), or, for a
  design with absorbers that follow the rotor speed (``rotor_design``, default the run's), the
  speed the loop prescribes them (:func:`scenario_rotor_speed`); else the topic is not written
  (Eq. 3's ideal plant has no rotors).
* **Rate.** Every row of the result, or every k-th for ``rate`` = 1/(k·step) Hz; optional
  white sensor noise (``noise_std``, seeded) on the logged rates and velocities only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vdva_design.model.attitude import body_rates_from_euler_rates, quaternion_from_angles
from vdva_design.model.rotors import rotor_forces
from vdva_design.sim.disturbance_signals import disturbance_parameters
from vdva_design.sim.loop_controller import rotor_speed_function
from vdva_design.sim.rigid_body import STATE_NAMES
from vdva_design.sim.ulog_writer import UlogTopic, write_ulog

__all__ = ["FLIP", "RPM_PER_RAD_S", "log_parameters", "run_topics", "scenario_rotor_speed", "write_run_ulog"]

#: vdva's frames (z up) to PX4's (NED, FRD): a turn by π about x.
FLIP = np.array([1.0, -1.0, -1.0])

#: rpm per rad/s.
RPM_PER_RAD_S = 60.0 / (2.0 * np.pi)

_T = ("uint64_t", "timestamp", 1)
_TS = ("uint64_t", "timestamp_sample", 1)
_ESC_REPORT = (_T, ("uint32_t", "esc_errorcount", 1), ("int32_t", "esc_rpm", 1),
               ("float", "esc_voltage", 1), ("float", "esc_current", 1),
               ("float", "esc_temperature", 1), ("float", "esc_setpoint", 1),
               ("uint16_t", "esc_address", 1), ("uint8_t", "esc_state", 1))


def log_parameters(design) -> dict[str, float]:
    """The ULog parameters a run carries: the design's scales and vehicle (N, N·m, kg, kg·m², m, s)."""
    v, c = design.vehicle, design.controller
    f_ref = v.max_rotor_force if np.isfinite(v.max_rotor_force) else c.max_thrust / 4.0
    return {"VDVA_MASS": float(v.mass), "VDVA_JX": float(v.inertia[0]), "VDVA_JY": float(v.inertia[1]),
            "VDVA_JZ": float(v.inertia[2]), "VDVA_ARM": float(v.arm_length),
            "VDVA_DRAG": float(v.drag_coefficient), "VDVA_TAU_M": float(v.motor_time_constant),
            "VDVA_G": float(v.g), "VDVA_MAX_THR": float(c.max_thrust),
            "VDVA_MAX_TQ_R": float(c.max_torque[0]), "VDVA_MAX_TQ_P": float(c.max_torque[1]),
            "VDVA_MAX_TQ_Y": float(c.max_torque[2]), "VDVA_F_REF": float(f_ref)}


def scenario_rotor_speed(design, scenario, t: np.ndarray) -> np.ndarray | None:
    """The rotor speed (rad/s) the loop feeds ``design``'s rotor-driven absorbers at times ``t`` on
    ``scenario`` (:func:`~vdva_design.sim.loop_controller.rotor_speed_function`), or None when it
    has none."""
    speed = rotor_speed_function(design, scenario)
    if speed is None or t.size == 0:
        return None
    t = np.asarray(t, dtype=float)
    return np.asarray(speed.map(t.size)(t[None, :], disturbance_parameters(scenario))).ravel()


def _rows(t: np.ndarray, rate: float | None) -> np.ndarray:
    if rate is None or t.size < 2:
        return np.arange(t.size)
    dt = float(t[1] - t[0])
    k = round(1.0 / (rate * dt))
    if k < 1 or abs(k * rate * dt - 1.0) > 1e-6:
        raise ValueError(f"log rate must be 1/(k·step) for a whole k ≥ 1 (step {dt:g} s), got {rate:g} Hz")
    return np.arange(0, t.size, k)


def _rotor_rpm(result, rows, rotor_speed) -> np.ndarray | None:
    if result.plant_state is not None and result.plant_state.shape[1] == len(STATE_NAMES):
        k = STATE_NAMES.index("rotor1")
        return result.plant_state[rows, k:k + 4] * RPM_PER_RAD_S
    if rotor_speed is None:
        return None
    w = np.asarray(rotor_speed, dtype=float)[rows]
    return np.repeat(w[:, None], 4, axis=1) * RPM_PER_RAD_S


def run_topics(result, *, rate: float | None = None, rotor_speed=None, noise_std: float = 0.0,
               seed: int = 0) -> list[UlogTopic]:
    """The PX4 topics of ``result`` (see the module's docstring for every mapping).

    Parameters
    ----------
    result : SimulationResult
    rate : float, optional
        Log rate, Hz (1/(k·step)); default every row.
    rotor_speed : array (n,), optional
        Rotor speed per row of the result, rad/s, when the plant has no rotors.
    noise_std : float
        Standard deviation of white noise added to the logged body rates (rad/s) and
        velocities (m/s); 0: none.
    seed : int
        Seed of that noise.
    """
    rows = _rows(result.t, rate)
    stamps = np.round(result.t[rows] * 1e6).astype(np.uint64)
    design = result.design
    state = result.state[rows]
    ang = state[:, 3:6]
    rates = np.array([body_rates_from_euler_rates(a, r) for a, r in zip(ang, state[:, 9:12], strict=True)])
    rng = np.random.default_rng(seed)
    vel = state[:, 6:9] + noise_std * rng.standard_normal((rows.size, 3))
    rates = rates + noise_std * rng.standard_normal((rows.size, 3))
    quat = np.array([quaternion_from_angles(*a) for a in ang]) * np.array([1.0, 1.0, -1.0, -1.0])
    inputs = result.inputs[rows]
    par = log_parameters(design)
    v = design.vehicle
    forces = np.array(rotor_forces(inputs[:, 0], inputs[:, 1], inputs[:, 2], inputs[:, 3],
                                   v.arm_length, v.drag_coefficient)).T
    pos = state[:, :3] * FLIP
    torque = inputs[:, 1:4] * FLIP / np.array(design.controller.max_torque)
    thrust = np.zeros((rows.size, 3))
    thrust[:, 2] = -inputs[:, 0] / design.controller.max_thrust
    motors = np.zeros((rows.size, 12))
    motors[:, :4] = forces / par["VDVA_F_REF"]
    base = {"timestamp": stamps, "timestamp_sample": stamps}
    topics = [
        UlogTopic("vehicle_attitude", (_T, _TS, ("float", "q", 4)), {**base, "q": quat}),
        UlogTopic("vehicle_angular_velocity", (_T, _TS, ("float", "xyz", 3)),
                  {**base, "xyz": rates * FLIP}),
        UlogTopic("vehicle_local_position",
                  (_T, _TS, *(("float", n, 1) for n in ("x", "y", "z", "vx", "vy", "vz", "heading")),
                   *(("bool", n, 1) for n in ("xy_valid", "z_valid", "v_xy_valid", "v_z_valid"))),
                  {**base, "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2],
                   **{n: (vel * FLIP)[:, k] for k, n in enumerate(("vx", "vy", "vz"))},
                   "heading": -ang[:, 2], **{n: np.ones(rows.size, dtype=np.uint8) for n in
                                              ("xy_valid", "z_valid", "v_xy_valid", "v_z_valid")}}),
        UlogTopic("vehicle_torque_setpoint", (_T, _TS, ("float", "xyz", 3)), {**base, "xyz": torque}),
        UlogTopic("vehicle_thrust_setpoint", (_T, _TS, ("float", "xyz", 3)), {**base, "xyz": thrust}),
        UlogTopic("actuator_motors", (_T, _TS, ("float", "control", 12)), {**base, "control": motors}),
    ]
    rpm = _rotor_rpm(result, rows, rotor_speed)
    if rpm is not None:
        esc = {"timestamp": np.repeat(stamps[:, None], 8, axis=1),
               "esc_rpm": np.pad(np.round(rpm).astype(np.int32), ((0, 0), (0, 4)))}
        topics.append(UlogTopic(
            "esc_status", (_T, ("uint16_t", "counter", 1), ("uint8_t", "esc_count", 1),
                           ("uint8_t", "esc_online_flags", 1), ("esc_report", "esc", 8)),
            {"timestamp": stamps, "counter": np.arange(rows.size) % 65536,
             "esc_count": np.full(rows.size, 4), "esc_online_flags": np.full(rows.size, 15),
             "esc": esc},
            nested={"esc_report": _ESC_REPORT}))
    return topics


def write_run_ulog(result, path: str | Path, *, rate: float | None = None, rotor_speed=None,
                   noise_std: float = 0.0, seed: int = 0, rotor_design=None) -> Path:
    """Write ``result`` as a ULog at ``path`` (:func:`run_topics`; info ``sys_name = "vdva"``,
    the design's name, the scenario's name and the mode; :func:`log_parameters`).

    ``rotor_design``: the design whose rotor-driven absorbers name the rotor speed logged when
    the plant has no rotors and ``rotor_speed`` is not given (default: the run's design; the
    CLI passes the design before a scenario's ``absorbers = false`` removed them)."""
    path = Path(path)
    if rotor_speed is None:
        rotor_speed = scenario_rotor_speed(rotor_design or result.design, result.scenario, result.t)
    info = {"sys_name": "vdva", "ver_hw": "SIM", "vdva_design": result.design.name,
            "vdva_scenario": result.scenario.name, "vdva_mode": result.mode,
            "vdva_plant": result.plant.model,
            "vdva_frames": "NED world, FRD body (vdva's turned by pi about x)"}
    write_ulog(path, run_topics(result, rate=rate, rotor_speed=rotor_speed, noise_std=noise_std, seed=seed),
               info=info, parameters=log_parameters(result.design))
    return path
