"""The ULog a run is written as (``vdva simulate --ulog``) reads back with pyulog to 1e-6 of
``trajectory.csv``, in PX4's topic names and frames."""

from __future__ import annotations

import io

import numpy as np
import pytest
from click.testing import CliRunner
from pyulog import ULog

from vdva_design.cli import main
from vdva_design.model.attitude import measurement_from_quaternion
from vdva_design.model.rotors import rotor_allocation
from vdva_design.sim.ulog_run import FLIP, RPM_PER_RAD_S
from vdva_design.sim.ulog_writer import UlogTopic, write_ulog

PX4_TOPICS = {"vehicle_attitude", "vehicle_angular_velocity", "vehicle_local_position",
              "vehicle_torque_setpoint", "vehicle_thrust_setpoint", "actuator_motors"}


def _close(a, b, what):
    a, b = np.asarray(a, float), np.asarray(b, float)
    err = np.abs(a - b) / np.maximum(1.0, np.abs(b))
    assert err.max() <= 1e-6, f"{what}: largest error {err.max():.3g}"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ulog")
    res = CliRunner().invoke(main, ["simulate", "-s", "paper-1-disturbed", "--duration", "2",
                                    "--no-baseline", "--no-plots", "--ulog", "--out", str(out)])
    assert res.exit_code == 0, res.output
    table = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    return ULog(str(out / "run.ulg")), table


def test_the_run_reads_back_to_the_trajectory(run):
    log, csv = run
    assert {d.name for d in log.data_list} >= PX4_TOPICS
    att = log.get_dataset("vehicle_attitude").data
    _close(att["timestamp"] * 1e-6, csv["t"], "time")
    q = np.column_stack([att[f"q[{i}]"] for i in range(4)]) * np.array([1.0, 1.0, -1.0, -1.0])
    ang = np.array([measurement_from_quaternion(qq, (0.0, 0.0, 0.0))[:3] for qq in q])
    for k, a in enumerate(("phi", "theta", "psi")):
        _close(ang[:, k], csv[a], a)
    pos = log.get_dataset("vehicle_local_position").data
    for k, a in enumerate(("x", "y", "z")):
        _close(pos[a] * FLIP[k], csv[a], a)
    p = log.initial_parameters
    thrust = log.get_dataset("vehicle_thrust_setpoint").data
    _close(-thrust["xyz[2]"] * p["VDVA_MAX_THR"], csv["u"], "u")
    tq = log.get_dataset("vehicle_torque_setpoint").data
    for k, (a, s) in enumerate(zip(("tau_phi", "tau_theta", "tau_psi"), ("R", "P", "Y"), strict=True)):
        _close(tq[f"xyz[{k}]"] * FLIP[k] * p[f"VDVA_MAX_TQ_{s}"], csv[a], a)
    mot = log.get_dataset("actuator_motors").data
    forces = np.column_stack([mot[f"control[{i}]"] for i in range(4)]) * p["VDVA_F_REF"]
    wrench = forces @ np.array(rotor_allocation(p["VDVA_ARM"], p["VDVA_DRAG"])).T
    _close(wrench[:, 0], csv["u"], "Eq. 1 mixer u")


def test_esc_rpm_and_nested_formats_read_back():
    n = 5
    esc = {"timestamp": np.zeros((n, 2), dtype=np.uint64), "esc_rpm": np.arange(2 * n).reshape(n, 2)}
    topic = UlogTopic("esc_status", (("uint64_t", "timestamp", 1), ("uint8_t", "esc_count", 1),
                                     ("esc_report", "esc", 2)),
                      {"timestamp": np.arange(n) * 4000, "esc_count": np.full(n, 2), "esc": esc},
                      nested={"esc_report": (("uint64_t", "timestamp", 1), ("int32_t", "esc_rpm", 1))})
    buf = io.BytesIO()
    write_ulog(buf, [topic], info={"sys_name": "vdva"}, parameters={"VDVA_MASS": 1.5})
    buf.seek(0)
    log = ULog(buf)
    d = log.get_dataset("esc_status").data
    assert d["esc[1].esc_rpm"].tolist() == [1, 3, 5, 7, 9]
    assert log.msg_info_dict["sys_name"] == "vdva"
    assert log.initial_parameters["VDVA_MASS"] == pytest.approx(1.5)
    assert pytest.approx(9.549296585513721) == RPM_PER_RAD_S


def test_a_format_must_start_with_the_timestamp():
    with pytest.raises(ValueError, match="timestamp"):
        UlogTopic("bad", (("float", "x", 1),), {"x": np.zeros(2)})


def test_the_rigid_body_logs_its_rotor_speeds(tmp_path):
    res = CliRunner().invoke(main, ["simulate", "-s", "paper-1", "--plant", "rigid-body", "--mode", "sampled",
                                    "--duration", "0.5", "--no-baseline", "--no-plots", "--ulog",
                                    "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    log = ULog(str(tmp_path / "run.ulg"))
    esc = log.get_dataset("esc_status").data
    rpm = np.column_stack([esc[f"esc[{i}].esc_rpm"] for i in range(4)])
    assert np.all(rpm > 0)
    # hover: four rotors sharing m g through k_f ω² (the rigid body's own parameters)
    assert np.ptp(rpm[0]) <= 1


def test_rotor_driven_absorbers_log_the_rotor_speed_they_are_fed(tmp_path):
    config = tmp_path / "rotor.toml"
    config.write_text('preset = "paper"\n[[axes.phi.absorbers]]\nomega = 100.0\nmass = 0.006225\n'
                      'source = "rotor"\nharmonic = 2.0\nomega_min = 70.0\nomega_max = 130.0\n')
    res = CliRunner().invoke(main, ["simulate", str(config), "-s", "paper-1-disturbed", "--mode", "sampled",
                                    "--duration", "0.5", "--no-baseline", "--no-plots", "--ulog",
                                    "--out", str(tmp_path / "out")])
    assert res.exit_code in (0, 1), res.output
    esc = ULog(str(tmp_path / "out" / "run.ulg")).get_dataset("esc_status").data
    # the roll disturbance, 100 rad/s, over the harmonic 2: 50 rad/s
    assert np.all(np.abs(esc["esc[0].esc_rpm"] - 50.0 * RPM_PER_RAD_S) <= 0.5)
