"""``vdva identify``: honest about what a log can show (rates, Nyquist, aliases, warnings), its peaks
classified, and a CONFIG the other commands accept; on synthetic logs and the three real PX4 logs
of tests/data/px4-logs (trimmed copies, see its README)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.cli.identify import _target
from vdva_design.config import design_from_dict
from vdva_design.identify.classify import classify_peaks
from vdva_design.identify.design_out import Decision
from vdva_design.identify.page import NO_PEAK
from vdva_design.sim.ulog_writer import UlogTopic, write_ulog

DATA = Path(__file__).parent / "data" / "px4-logs"
REAL_LOGS = ("sample.ulg", "motor_failure.ulg", "gps_interference.ulg")
_PARAMS = {"VDVA_MASS": 1.0, "VDVA_JX": 0.01, "VDVA_JY": 0.01, "VDVA_JZ": 0.02, "VDVA_MAX_THR": 40.0,
           "VDVA_MAX_TQ_R": 1.0, "VDVA_MAX_TQ_P": 1.0, "VDVA_MAX_TQ_Y": 1.0, "VDVA_G": 9.81}


def _tone_log(path: Path, f_tone: float, rate: float, seconds: float = 40.0,
              fft_peak: float | None = None) -> Path:
    """A log whose roll rate carries a torque tone at ``f_tone`` Hz, sampled at ``rate`` Hz (and,
    with ``fft_peak``, an onboard sensor_gyro_fft topic reporting a peak there, Hz)."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, seconds, 1.0 / rate)
    stamps = np.round(t * 1e6).astype(np.uint64)
    w = np.zeros((t.size, 3))
    w[:, 0] = 0.02 * np.sin(2 * np.pi * f_tone * t)           # rad/s: a 0.01·2πf·0.02 N·m tone
    w += 1e-4 * rng.standard_normal(w.shape)
    fields = (("uint64_t", "timestamp", 1), ("float", "xyz", 3))
    topics = [UlogTopic("vehicle_angular_velocity", fields, {"timestamp": stamps, "xyz": w}),
              UlogTopic("vehicle_torque_setpoint", fields,
                        {"timestamp": stamps, "xyz": np.zeros((t.size, 3))})]
    if fft_peak is not None:
        n = 40
        fft = (("uint64_t", "timestamp", 1), ("float", "peak_frequencies_x", 3))
        topics.append(UlogTopic("sensor_gyro_fft", fft,
                                {"timestamp": stamps[:: t.size // n][:n],
                                 "peak_frequencies_x": np.tile([fft_peak, np.nan, np.nan], (n, 1))}))
    write_ulog(path, topics, info={"sys_name": "test"}, parameters=_PARAMS)
    return path


def _identify(log: Path, out: Path, *config: str):
    res = CliRunner().invoke(main, ["identify", str(log), *config, "--out", str(out)])
    peaks = json.loads((out / "identify.json").read_text()) if (out / "identify.json").exists() else None
    return res, peaks


def test_a_130_hz_tone_logged_at_220_hz_is_a_possible_alias_not_a_90_hz_vibration(tmp_path):
    res, data = _identify(_tone_log(tmp_path / "alias.ulg", 130.0, 220.0), tmp_path / "out")
    assert res.exit_code == 1, res.output                    # a named warning: possible-alias
    phi = [p for p in data["peaks"] if p["signal"] == "phi"]
    assert phi, "the tone is seen"
    seen = phi[0]
    assert seen["frequency"] == pytest.approx(90.0, abs=0.5)
    assert seen["alias"] == "possible alias"
    assert any(abs(c - 130.0) < 0.5 for c in seen["candidates"])
    assert seen["target"] != "absorber"
    assert "possible-alias" in {w["name"] for w in data["warnings"]}
    config = tomllib.loads((tmp_path / "out" / "identified.toml").read_text())
    assert config["axes"]["phi"]["absorbers"] == []          # no absorber at 90 Hz
    line = next(ln for ln in res.output.splitlines() if ln.strip().startswith("phi") and "Hz" in ln
                and "residual" not in ln)
    assert "seen at 90" in line and "possible alias" in line and "130" in line
    assert "fixed" not in line                               # never "a 90 Hz (fixed) vibration"
    page = (tmp_path / "out" / "identify.md").read_text()
    assert "| 110 |" in page                                 # the topic's Nyquist frequency
    assert "| phi | possible alias (seen as fixed) | seen at 90" in page


def test_the_onboard_fft_names_the_true_frequency(tmp_path):
    _res, data = _identify(_tone_log(tmp_path / "fft.ulg", 130.0, 220.0, fft_peak=130.0), tmp_path / "out")
    seen = next(p for p in data["peaks"] if p["signal"] == "phi")
    assert seen["frequency"] == pytest.approx(90.0, abs=0.5)
    assert seen["alias"] == "alias"
    assert any("sensor_gyro_fft" in n and "130" in n for n in seen["notes"])
    assert seen["target"] == "sensor-side filter"


def test_the_same_tone_well_inside_the_band_gets_an_absorber(tmp_path):
    """The control of the alias test: at 20 Hz in a 220 Hz log the tone is taken as in band."""
    res, data = _identify(_tone_log(tmp_path / "band.ulg", 20.0, 220.0), tmp_path / "out")
    assert res.exit_code == 1, res.output
    assert {w["name"] for w in data["warnings"]} == {"no-rotor-speed"}   # the log has no esc_status
    seen = next(p for p in data["peaks"] if p["signal"] == "phi")
    assert seen["frequency"] == pytest.approx(20.0, rel=0.01)
    assert seen["amplitude"] == pytest.approx(0.01 * 2 * np.pi * 20.0 * 0.02, rel=0.1)
    assert seen["target"] == "absorber"
    config = tomllib.loads((tmp_path / "out" / "identified.toml").read_text())
    (absorber,) = config["axes"]["phi"]["absorbers"]
    assert absorber["omega"] == pytest.approx(2 * np.pi * 20.0, rel=0.01)
    design_from_dict(config)


def test_rotor_locked_and_fixed_tones_are_told_apart():
    rate = 250.0
    t = np.arange(0.0, 40.0, 1.0 / rate)
    rotor = 40.0 + 10.0 * np.abs(((t / 10.0) % 2.0) - 1.0)            # a triangle, 40..50 rev/s
    phase = 2 * np.pi * np.concatenate([[0.0], np.cumsum(0.5 * (rotor[1:] + rotor[:-1]) / rate)])
    rng = np.random.default_rng(7)
    x = 0.5 * np.sin(2 * phase) + 0.3 * np.sin(2 * np.pi * 13.0 * t) + 0.01 * rng.standard_normal(t.size)
    found = classify_peaks("phi", t, x, rate, "N·m", rotor_hz=rotor)
    locked = [f for f in found if f.kind == "rotor-locked"]
    fixed = [f for f in found if f.kind == "fixed"]
    assert [f.harmonic for f in locked][:1] == [2.0]
    assert locked[0].amplitude == pytest.approx(0.5, rel=0.1)
    assert locked[0].frequency_range[0] <= 2 * 40.5 and locked[0].frequency_range[1] >= 2 * 49.5
    assert fixed[0].frequency == pytest.approx(13.0, rel=0.01)
    assert fixed[0].amplitude == pytest.approx(0.3, rel=0.1)
    blind = classify_peaks("phi", t, x, rate, "N·m")                  # no rotor speed: no order
    assert all(f.kind == "fixed" for f in blind)


def test_without_esc_status_the_motor_commands_say_a_tone_moves_but_name_no_harmonic(tmp_path):
    rate, seconds = 250.0, 40.0
    t = np.arange(0.0, seconds, 1.0 / rate)
    stamps = np.round(t * 1e6).astype(np.uint64)
    command = 0.3 + 0.1 * np.abs(((t / 10.0) % 2.0) - 1.0)               # slow, 0.3..0.4
    speed = 60.0 * np.sqrt(command / 0.35)                                # rev/s ∝ √thrust
    phase = 2 * np.pi * np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) / rate)])
    w = np.zeros((t.size, 3))
    w[:, 0] = 2e-3 * np.sin(phase) + 2e-3 * np.sin(2 * np.pi * 20.0 * t)  # moving ~60 Hz and fixed 20 Hz
    fields = (("uint64_t", "timestamp", 1), ("float", "xyz", 3))
    topics = [UlogTopic("vehicle_angular_velocity", fields, {"timestamp": stamps, "xyz": w}),
              UlogTopic("vehicle_torque_setpoint", fields,
                        {"timestamp": stamps, "xyz": np.zeros((t.size, 3))}),
              UlogTopic("actuator_motors", (fields[0], ("float", "control", 4)),
                        {"timestamp": stamps, "control": np.repeat(command[:, None], 4, axis=1)})]
    write_ulog(tmp_path / "motors.ulg", topics, parameters=_PARAMS)
    res, data = _identify(tmp_path / "motors.ulg", tmp_path / "out")
    assert res.exit_code == 1, res.output
    assert any("actuator_motors" in w["text"] for w in data["warnings"] if w["name"] == "no-rotor-speed")
    phi = [p for p in data["peaks"] if p["signal"] == "phi"]
    moving = [p for p in phi if p["kind"] == "other"]
    assert moving and moving[0]["harmonic"] is None and moving[0]["target"] == "none"
    assert 55.0 < moving[0]["frequency"] < 65.0
    assert "esc_status" in moving[0]["reason"]
    fixed = [p for p in phi if p["kind"] == "fixed"]
    assert fixed and fixed[0]["frequency"] == pytest.approx(20.0, rel=0.01)


@pytest.mark.parametrize("name", REAL_LOGS)
def test_real_logs_are_read_honestly(tmp_path, name):
    res, data = _identify(DATA / name, tmp_path / "out")
    assert res.exit_code in (0, 1), res.output
    assert data["residuals"], "every log has rates and torque setpoints"
    for r in data["residuals"]:
        assert r["nyquist_hz"] == pytest.approx(r["rate_hz"] / 2)
        assert f"Nyquist {r['nyquist_hz']:.4g} Hz" in res.output
    page = (tmp_path / "out" / "identify.md").read_text()
    assert "## What the log can show" in page and "## Warnings" in page
    residual_axes = {r["axis"] for r in data["residuals"]}
    if not any(p["signal"] in residual_axes for p in data["peaks"]):
        assert NO_PEAK in page and NO_PEAK in res.output
    for p in data["peaks"]:
        assert 0 < p["frequency"] < p["rate"] / 2
        assert p["alias"] in ("in band", "in band (assumed)", "possible alias", "alias")
        assert p["reason"]
    assert (res.exit_code == 1) == bool(data["warnings"])
    design_from_dict(tomllib.loads((tmp_path / "out" / "identified.toml").read_text()))


@pytest.mark.slow
@pytest.mark.parametrize("name", REAL_LOGS)
def test_the_configs_of_the_real_logs_are_accepted_by_vdva_design(tmp_path, name):
    res, _ = _identify(DATA / name, tmp_path / "out")
    assert res.exit_code in (0, 1), res.output
    design = CliRunner().invoke(main, ["design", str(tmp_path / "out" / "identified.toml"),
                                       "--out", str(tmp_path / "design")])
    assert design.exit_code in (0, 1), design.output


@pytest.mark.parametrize(("make", "message"), [
    (lambda p: p / "missing.ulg", "no such file"),
    (lambda p: (p / "text.ulg").write_text("not a log") and p / "text.ulg", "not a ULog"),
    (lambda p: (p / "flight.bin").write_bytes(b"\xa3\x95") and p / "flight.bin", "only PX4 ULog"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, make, message):
    res = CliRunner().invoke(main, ["identify", str(make(tmp_path)), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2
    assert message in res.output
    assert not (tmp_path / "out").exists()


def test_a_peak_given_no_absorber_says_why_on_the_console():
    """The console line ends with where the peak goes; for none, the reason's first words."""
    why = "below the absorber threshold (7.7 dB over the floor, confidence 1.000, 55% of the axis' strongest)"
    assert _target(Decision(None, "none", why)) == "none (below the absorber threshold)"
    assert _target(Decision(None, "none", "its frequency moved with the motor commands: log esc_status")) \
        == "none (its frequency moved with the motor commands)"
    assert _target(Decision(None, "absorber", "Ω = 30 rad/s within ½·π·rate")) == "absorber"
