"""The rigid-body flights of the verdict and the actuators' authority.

Two defects made these: a CONFIG's declared rigid body (``[plant] model = "rigid-body"``, a
10 ms motor lag) was flown by ``vdva build`` only, where it failed with Eq. 3's singularity as
its reason; and a build whose scenarios are not paper-1 flew no rigid body at all.
:func:`rigid_body_flights` flies every disturbed scenario on the rigid body and names the
cause of a divergence; :func:`authority_check` says which disturbances no controller holds.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vdva_design.analysis.authority import (
    authority_check,
    axis_authority,
    within_authority,
    yaw_authority,
)
from vdva_design.design import paper_design
from vdva_design.pipeline.rigid_check import rigid_body_flights, rigid_plant
from vdva_design.pipeline.rotor_limits import first_rotor_limit, rotor_force_history
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.tuning.resolve import resolve, resolve_preset

VEHICLES = Path(__file__).resolve().parents[1] / "examples"

#: The defect's CONFIG: the paper's vehicle with a 10 ms motor lag, tuned ``optimal``, flown on
#: the rigid body, the disturbed hover with its yaw torque cut to 0.05 N·m (inside the authority).
DEFECT_CONFIG = """
[vehicle]
motor_time_constant = 0.01

[tuning]
method = "optimal"

[plant]
model = "rigid-body"

[scenarios.hover-yaw-005]
base = "paper-1-disturbed"
disturbances = [
    { axis = "x", amplitude = 1.0, omega = 5.0, start = 20.0 },
    { axis = "y", amplitude = 1.0, omega = 5.0, start = 20.0 },
    { axis = "z", amplitude = 1.0, omega = 20.0, start = 20.0 },
    { axis = "phi", amplitude = 0.3, omega = 100.0, start = 5.0 },
    { axis = "theta", amplitude = 0.3, omega = 80.0, start = 20.0 },
    { axis = "psi", amplitude = 0.05, omega = 30.0, start = 16.0 },
]

[build]
scenarios = ["hover-yaw-005"]
"""


# --------------------------------------------------------------------------- authority

def test_authority_of_the_paper_hover():
    """paper-1-disturbed on the paper's vehicle: only the 1 N·m yaw torque is beyond its
    authority, c m g (the comparison's sentence, word for word); the tilt torques are within
    l m g / 2, the thrust within m g; every ratio is amplitude over authority."""
    d, s = paper_design(), get_scenario("paper-1-disturbed")
    check = authority_check(d, s)
    v = d.vehicle
    mg = v.mass * v.g
    assert check.entry("psi").authority == pytest.approx(v.drag_coefficient * mg) == yaw_authority(d)
    assert check.entry("phi").authority == pytest.approx(v.arm_length * mg / 2)
    assert check.entry("z").authority == pytest.approx(mg)
    for e in check.entries:
        assert e.ratio == pytest.approx(e.amplitude / e.authority)
    assert [e.disturbance.axis for e in check.beyond()] == ["psi"]
    [line] = check.expected_failures()
    assert "is 6.5 times the rotors' yaw authority at hover thrust (drag ratio × m g = 0.154 N·m" in line
    assert check.entry("phi").reason == ""


def test_limits_bound_the_authority():
    """A per-rotor limit F_max below twice the hover force, or the controller's torque limit,
    lowers the authority; a vehicle that cannot lift its weight has none on z."""
    d = paper_design()
    mg = d.vehicle.mass * d.vehicle.g
    f_max = 0.3 * mg                                          # swing F_max − m g/4 = 0.05 m g
    low = replace(d, vehicle=replace(d.vehicle, max_rotor_force=f_max))
    assert yaw_authority(low) == pytest.approx(d.vehicle.drag_coefficient * (4 * f_max - mg))
    capped = replace(d, controller=replace(d.controller, max_torque=(0.1, 5.0, 5.0)))
    have, why = axis_authority(capped, "phi")
    assert have == 0.1 and "torque limit" in why
    weak = replace(d, controller=replace(d.controller, max_thrust=0.5 * mg))
    assert axis_authority(weak, "z")[0] < 0
    assert not authority_check(weak, get_scenario("paper-1-disturbed")).entry("z").holdable


def test_within_authority_scales_only_what_is_beyond():
    """The scaled scenario keeps every disturbance within its authority as it was and puts the
    others at a third of theirs; scaling it again changes nothing."""
    d, s = paper_design(), get_scenario("paper-1-disturbed")
    scaled = within_authority(d, s)
    assert scaled.name == "paper-1-disturbed" and "scaled to 0.0513" in scaled.description
    for a, b in zip(s.disturbances, scaled.disturbances, strict=True):
        if a.axis == "psi":
            assert b.amplitude == pytest.approx(yaw_authority(d) / 3)
        else:
            assert b == a
    assert authority_check(d, scaled).holdable and within_authority(d, scaled) is None


# --------------------------------------------------------------------------- Eq. 1's limits

def test_first_rotor_limit_names_the_rotor_and_the_term():
    """A wrench whose yaw torque exceeds c·u drives rotors 1 and 3 negative (Eq. 1's τ_ψ term);
    a roll torque beyond l u/2 drives rotor 4 negative; a thrust beyond 4 F_max saturates;
    the forces of every row reproduce the wrench through Eq. 1."""
    d = paper_design()
    v = d.vehicle
    rng = np.random.default_rng(7)
    w = rng.normal(size=(20, 4)) * [1.0, 0.1, 0.1, 0.01] + [9.81, 0, 0, 0]
    F = rotor_force_history(d, w)
    l, c = v.arm_length, v.drag_coefficient
    back = np.column_stack([F.sum(1), l * (F[:, 1] - F[:, 3]), l * (F[:, 2] - F[:, 0]),
                            c * (-F[:, 0] + F[:, 1] - F[:, 2] + F[:, 3])])
    assert np.allclose(back, w)
    t = [0.0, 0.01, 0.02]
    yaw = first_rotor_limit(d, t, [[9.81, 0, 0, 0], [9.81, 0, 0, 0], [9.81, 0, 0, 1.2 * c * 9.81]])
    assert (yaw.time, yaw.channel, yaw.kind) == (0.02, "psi", "negative") and yaw.rotor in (1, 3)
    roll = first_rotor_limit(d, t[:1], [[9.81, 1.2 * l * 9.81 / 2, 0, 0]])
    assert (roll.rotor, roll.channel) == (4, "phi") and roll.force < 0
    sat = first_rotor_limit(d, t[:1], [[20.0, 0, 0, 0]], max_force=4.0)
    assert (sat.kind, sat.channel) == ("saturated", "z")
    assert first_rotor_limit(d, t, [[9.81, 0, 0, 0]] * 3) is None


# --------------------------------------------------------------------------- flights

@pytest.mark.slow
def test_a_user_scenario_is_flown_on_the_rigid_body_with_the_designs_parameters():
    """A scenario that is not paper-1 (a user's hover with its own disturbances, no [plant])
    is flown on the rigid body with the design's parameters; the paper's design holds it, and
    the attenuation at each tuned frequency is measured (or None, no disturbance there)."""
    resolved = resolve_preset("paper")
    raw = {"scenarios": {"hover-disturbed": {
        "base": "paper-1", "duration": 30.0, "metrics_window": [25.0, 30.0],
        "disturbances": [{"axis": "phi", "amplitude": 0.3, "omega": 100.0, "start": 5.0},
                         {"axis": "theta", "amplitude": 0.3, "omega": 80.0, "start": 20.0}]}}}
    s = get_scenario("hover-disturbed", raw)
    check = rigid_body_flights(resolved, [s, get_scenario("paper-1")])
    [f] = check.flights                                      # paper-1 has no disturbance
    assert f.scenario == "hover-disturbed" and f.plant == PlantSpec("rigid-body")
    assert f.plant_source == "the design's parameters" and f.mode == "continuous"
    assert f.completed and check.failures() == [] and check.expected_failures() == []
    assert set(f.attenuation) == {a for a in resolved.design.axes if resolved.design.axes[a].absorbers}
    assert f.attenuation["phi"][100.0] is not None and f.attenuation["phi"][100.0] > 20.0
    assert f.attenuation["x"][5.0] is None                   # no x disturbance in this scenario
    assert f.baseline_plant in ("rigid-body", "ideal")


def test_a_disturbance_beyond_authority_is_expected_not_the_designs():
    """paper-1-disturbed (yaw 1 N·m): the yaw is an expected failure with its reason; the
    flight tests the design with it scaled within the authority."""
    resolved = resolve_preset("paper")
    s = replace(get_scenario("paper-1-disturbed"), duration=22.0, metrics_window=(21.0, 22.0))
    check = rigid_body_flights(resolved, [s])
    [f] = check.flights
    assert f.flown == "`paper-1-disturbed` with the yaw torque disturbance scaled to 0.0513 N·m"
    [line] = check.expected_failures()
    assert "yaw authority" in line and "no controller can hold" in line
    assert all("flown as paper-1-disturbed-yaw-" in x for x in check.failures())


def test_rigid_plant_is_the_declared_one():
    """A scenario's rigid-body [plant] table is the one flown; an ideal one is replaced."""
    raw = {"plant": {"model": "rigid-body", "motor_time_constant": 0.01, "mass_error": 0.05}}
    spec, source = rigid_plant(get_scenario("paper-1-disturbed", raw))
    assert spec.motor_time_constant == 0.01 and spec.mass_error == 0.05 and "[plant]" in source
    assert rigid_plant(get_scenario("paper-1-disturbed"))[0] == PlantSpec("rigid-body")


@pytest.mark.slow
def test_the_defect_config_completes_or_names_its_cause(tmp_path):
    """Acceptance: paper vehicle, optimal, τ_m = 10 ms, the declared rigid body, disturbed hover
    with a 0.05 N·m yaw torque. Every disturbance is within its authority; either the flight
    completes with ≥ 40 dB at every tuned frequency on the rigid body, or its failure names
    the cause: a negative rotor force (Eq. 1), the wrench there, the disturbance acting, and
    what the undisturbed flight says (not Eq. 3's singularity)."""
    cfg = tmp_path / "defect.toml"
    cfg.write_text(DEFECT_CONFIG)
    resolved = resolve(cfg)
    s = get_scenario("hover-yaw-005", resolved.raw)
    check = rigid_body_flights(resolved, [s])
    [f] = check.flights
    assert f.plant.model == "rigid-body" and f.motor_time_constant == 0.01      # the vehicle's lag
    assert check.expected_failures() == [] and f.authority.holdable
    if f.completed:
        assert f.attenuation_floor() is not None and check.holds(40.0)
        return
    [line] = check.failures()
    assert "hover-yaw-005 on the rigid-body plant (its [plant] table, τ_m = 10 ms" in line
    assert "negative force" in line and "u = " in line and "τ = (" in line
    assert "sin(" in line and "authority" in line                   # the disturbance acting
    assert "singular" not in line
    assert f.undisturbed is not None and ("Without any disturbance" in line
                                          or "Without its disturbances" in line)
    assert f.limit is not None and f.limit.time <= f.stop_time


@pytest.mark.slow
def test_a_config_without_paper_1_flies_its_disturbed_scenario():
    """quad-500g.toml's build runs only ``hover-disturbed`` (base paper-1, its own disturbances):
    it is flown on the rigid body (the design's parameters, the vehicle's 20 ms lag), and the
    result is a completion with attenuations or a failure with its cause."""
    resolved = resolve(VEHICLES / "quad-500g.toml")
    s = get_scenario("hover-disturbed", resolved.raw)
    check = rigid_body_flights(resolved, [s])
    [f] = check.flights
    assert f.scenario == "hover-disturbed" and f.motor_time_constant == pytest.approx(0.02)
    if f.completed:
        assert f.attenuation
    else:
        [line] = check.failures()
        assert "hover-disturbed on the rigid-body plant" in line and math.isfinite(f.stop_time)
        assert "rotor" in line and "Without" in line
