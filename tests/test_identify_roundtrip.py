"""From a log to a design and back: ``vdva identify`` on the ULog of a simulated flight with known
fixed and rotor-locked disturbances (logged at 250 Hz with sensor noise) finds each within 1 % in
frequency and 10 % in amplitude, names the rotor-locked harmonics, and writes a CONFIG whose
``vdva build`` exits 0 and rejects every disturbance of that flight by ≥ 20 dB."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.config import resolve_design
from vdva_design.scenarios.moving import frequency_values
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.simulate import simulate
from vdva_design.sim.ulog_run import write_run_ulog

_RAMP = '{kind = "ramp", start = 2.0, rate = 0.02, range = 0.1, bounce = true, stop = 40.0}'

#: The flight: a fixed yaw torque and z force, and a rotor at 50 rad/s ± 10 % whose 2nd
#: harmonic acts on roll and 1st on pitch; the rotor speed is the one logged in esc_status.
CONFIG = f"""preset = "paper"
name = "roundtrip"

[build]
scenarios = ["roundtrip"]
comparisons = []
robust_runs = 0
plant_compare_on = ""

[scenarios.roundtrip]
description = "hover: fixed yaw torque and z force, rotor-locked roll (2x) and pitch (1x) torques"
duration = 40.0
metrics_window = [20.0, 40.0]
noise = {{amplitude = 2e-5, axes = ["phi", "theta", "psi"], seed = 5}}

[[scenarios.roundtrip.disturbances]]
axis = "psi"
amplitude = 1.0
omega = 30.0
start = 0.5

[[scenarios.roundtrip.disturbances]]
axis = "z"
amplitude = 1.0
omega = 20.0
start = 0.5

[[scenarios.roundtrip.disturbances]]
axis = "phi"
amplitude = 0.3
omega = 100.0
start = 0.5
frequency = {_RAMP}

[[scenarios.roundtrip.disturbances]]
axis = "theta"
amplitude = 0.3
omega = 50.0
start = 0.5
frequency = {_RAMP}
"""

#: axis → (kind, Ω rad/s, amplitude, harmonic) of the truth.
TRUTH = {"psi": ("fixed", 30.0, 1.0, None), "z": ("fixed", 20.0, 1.0, None),
         "phi": ("rotor-locked", 100.0, 0.3, 2.0), "theta": ("rotor-locked", 50.0, 0.3, 1.0)}


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    root = tmp_path_factory.mktemp("roundtrip")
    (root / "roundtrip.toml").write_text(CONFIG)
    design, raw = resolve_design(root / "roundtrip.toml")
    scenario = get_scenario("roundtrip", raw)
    flight = simulate(design, replace(scenario, absorbers=False))       # the vehicle as it flies today
    roll = next(d for d in scenario.disturbances if d.axis == "phi")
    rotor = frequency_values(roll.frequency, roll.omega, flight.t) / 2.0   # rad/s
    write_run_ulog(flight, root / "flight.ulg", rate=250.0, rotor_speed=rotor, noise_std=0.002, seed=1)
    res = CliRunner().invoke(main, ["identify", str(root / "flight.ulg"), str(root / "roundtrip.toml"),
                                    "--out", str(root / "identify")])
    assert res.exit_code in (0, 1), res.output
    return root, json.loads((root / "identify" / "identify.json").read_text())


@pytest.mark.slow
def test_every_disturbance_is_found_with_its_class_and_harmonic(identified):
    _root, data = identified
    assert data["scales"]["source"] == "log"
    for r in data["residuals"]:
        assert r["rate_hz"] == pytest.approx(250.0)
    for axis, (kind, omega, amplitude, harmonic) in TRUTH.items():
        peaks = [p for p in data["peaks"] if p["signal"] == axis]
        assert peaks, f"{axis}: nothing found"
        p = max(peaks, key=lambda p: p["amplitude"])
        assert p["kind"] == kind, axis
        assert 2 * math.pi * p["frequency"] == pytest.approx(omega, rel=0.01), axis
        assert p["amplitude"] == pytest.approx(amplitude, rel=0.10), axis
        assert p["harmonic"] == harmonic, axis
        assert p["target"] == "absorber", (axis, p["reason"])
        if kind == "rotor-locked":
            lo, hi = (2 * math.pi * f for f in p["frequency_range"])
            assert lo <= 0.91 * omega and hi >= 1.09 * omega, axis        # the ±10 % the rotor moved


@pytest.mark.slow
def test_the_identified_config_builds_and_rejects_every_disturbance(identified):
    root, _data = identified
    res = CliRunner().invoke(main, ["build", str(root / "identify" / "identified.toml"),
                                    "--out", str(root / "build")])
    assert res.exit_code == 0, res.output
    metrics = json.loads((root / "build" / "simulations" / "roundtrip" / "metrics.json").read_text())
    for axis in ("psi", "z"):
        assert metrics["axes"][axis]["attenuation_db"] >= 20.0, axis
    moving = {m["axis"]: m for m in metrics["moving"]}
    for axis in ("phi", "theta"):
        assert moving[axis]["attenuation_db_min"] >= 20.0, axis          # during the whole change
    assert np.isfinite([metrics["axes"][a]["attenuation_db"] for a in TRUTH]).all()
