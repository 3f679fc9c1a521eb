"""The Design value, its TOML round trip and its validation."""

import math
import tomllib
from dataclasses import replace

import pytest

from vdva_design.config import design_from_dict, design_to_toml
from vdva_design.design import AXES, Absorber, AxisLoop, ConfigError, paper_design
from vdva_design.validation import validate_design


def test_paper_preset_matches_section_4():
    d = paper_design(1)
    assert d.vehicle.mass == 0.98 and d.vehicle.inertia == (0.012450, 0.012450, 0.024752)
    expected = {"x": (25.0, 1.0, 5.0), "y": (25.0, 1.0, 5.0), "z": (100.0, 10.0, 20.0),
                "phi": (900.0, 6.0, 100.0), "theta": (2500.0, 10.0, 80.0), "psi": (1600.0, 40.0, 30.0)}
    for a, (b0, b1, w) in expected.items():
        loop = d.axes[a]
        assert (loop.beta0, loop.beta1) == pytest.approx((b0, b1))
        assert loop.absorbers[0].omega == w
        assert loop.absorbers[0].mass == pytest.approx(d.vehicle.axis_inertia(a) / 2)
    d2 = paper_design(2)
    assert [d2.axes[a].absorbers[0].omega for a in AXES] == [5.0, 5.0, 10.0, 30.0, 50.0, 40.0]


@pytest.mark.parametrize("scenario", [1, 2])
def test_toml_round_trip(scenario):
    d = paper_design(scenario)
    assert design_from_dict(tomllib.loads(design_to_toml(d))) == d


def test_natural_frequency_form_equals_beta_form():
    a = design_from_dict({"axes": {"x": {"omega_n": 5.0, "zeta": 0.1}}})
    b = design_from_dict({"axes": {"x": {"beta0": 25.0, "beta1": 1.0}}})
    assert a.axes["x"].beta0 == b.axes["x"].beta0 and a.axes["x"].beta1 == pytest.approx(1.0)


def test_pd_baseline_has_no_absorbers():
    assert paper_design().without_absorbers().absorber_counts() == (0,) * 6


def test_absorber_stiffness_is_m_omega_squared():
    assert Absorber(omega=20.0, mass=0.49).stiffness == pytest.approx(196.0)


def test_frequency_above_nyquist_rejected():
    d = paper_design()
    axes = dict(d.axes)
    axes["phi"] = AxisLoop(900.0, 6.0, (Absorber(omega=4000.0, mass=0.006),))
    with pytest.raises(ConfigError, match=r"axes.phi.absorbers\[0\].omega: must be < 3141.59"):
        validate_design(d.with_axes(axes))


def test_both_gain_forms_rejected():
    with pytest.raises(ConfigError, match=r"axes\.x: give either"):
        design_from_dict({"axes": {"x": {"beta0": 1.0, "beta1": 1.0, "zeta": 0.1}}})


@pytest.mark.parametrize("value", [math.nan, math.inf, "heavy", True])
def test_non_numbers_rejected(value):
    d = paper_design()
    with pytest.raises(ConfigError, match=r"vehicle\.mass"):
        validate_design(replace(d, vehicle=replace(d.vehicle, mass=value)))


def test_unknown_tuning_method_rejected():
    with pytest.raises(ConfigError, match=r"tuning\.method: unknown method 'fastest'"):
        design_from_dict({"tuning": {"method": "fastest"}})


@pytest.mark.parametrize(("table", "field", "text"), [
    ({"vehicle": {"mass": 1e308}}, "vehicle.mass", "0.001..10000 kg"),
    ({"vehicle": {"inertia": [1e-300, 0.01, 0.02]}}, "vehicle.inertia.Jx", "kg·m²"),
    ({"vehicle": {"arm_length": 1e5}}, "vehicle.arm_length", "0.001..100 m"),
    ({"vehicle": {"g": 1e308}}, "vehicle.g", "m/s²"),
    ({"vehicle": {"rotor_inertia": 1.0}}, "vehicle.rotor_inertia", "J_z"),
    ({"vehicle": {"rotor_speed": -1e9}}, "vehicle.rotor_speed", "rad/s"),
    ({"vehicle": {"max_rotor_force": 1.0}}, "vehicle.max_rotor_force", "m·g"),
    ({"controller": {"rate": 1e9}}, "controller.rate", "1..1e+06 Hz"),
    ({"controller": {"max_thrust": 5.0}}, "controller.max_thrust", "must exceed the weight m·g"),
    ({"controller": {"max_torque": [1e308, 1.0, 1.0]}}, "controller.max_torque.phi", "N·m"),
    ({"controller": {"tilt_limit": 1.5707}}, "controller.tilt_limit", "rad"),
    ({"controller": {"filter_zeta": 1e-300}}, "controller.filter_zeta", "0.01..100"),
    ({"axes": {"x": {"beta0": 1e308, "beta1": 1.0}}}, "axes.x.beta0", "√(β0/M)"),
    ({"axes": {"x": {"beta0": 25.0, "beta1": 1e-300}}}, "axes.x.beta1", "β1/M"),
    ({"axes": {"phi": {"beta0": 900.0, "beta1": 1e5}}}, "axes.phi.beta1", "β1/J"),
    ({"axes": {"x": {"omega_n": 1e308, "zeta": 0.1}}}, "axes.x.omega_n", "rad/s"),
    ({"axes": {"x": {"beta0": 25.0, "beta1": 1.0, "absorbers": [{"omega": 5.0, "mass": 1e9}]}}},
     "axes.x.absorbers[0].mass", "× M"),
    ({"axes": {"x": {"beta0": 25.0, "beta1": 1.0, "absorbers": [{"omega": 1e-300, "mass": 1.0}]}}},
     "axes.x.absorbers[0].omega", "rad/s"),
    ({"axes": {"x": {"beta0": 25.0, "beta1": 1.0,
                     "absorbers": [{"omega": 5.0, "mass": 0.5}, {"omega": 5.000001, "mass": 0.5}]}}},
     "axes.x.absorbers[1].omega", "distinct"),
    ({"axes": {"x": {"beta0": 25.0, "beta1": 1.0,
                     "absorbers": [{"omega": 1.0 + k, "mass": 0.5} for k in range(5)]}}},
     "axes.x.absorbers", "at most 4"),
    ({"vehicle": {"mass": 5.0}}, "controller.max_thrust", "49.05 N"),
])
def test_magnitudes_rejected_with_range_and_unit(table, field, text):
    with pytest.raises(ConfigError) as err:
        design_from_dict(table)
    assert err.value.field == field and text in err.value.message, str(err.value)


def test_light_and_heavy_vehicles_are_valid():
    small = design_from_dict({"vehicle": {"mass": 0.025, "inertia": [1.4e-5, 1.4e-5, 2.2e-5]},
                              "controller": {"max_thrust": 0.6},
                              "tuning": {"method": "optimal"},
                              "axes": {a: {"absorbers": [{"omega": 5.0}]} for a in AXES}})
    assert small.vehicle.mass == 0.025
    heavy = design_from_dict({"vehicle": {"mass": 8.0, "inertia": [0.3, 0.3, 0.5]},
                              "controller": {"max_thrust": 160.0}})
    assert heavy.vehicle.mass == 8.0


def test_placeholder_gain_out_of_range_says_so():
    with pytest.raises(ConfigError) as err:
        design_from_dict({"vehicle": {"inertia": [1e-8, 1e-8, 2e-8]}, "controller": {"rate": 100.0}})
    assert err.value.field.startswith("axes.phi.") and "this config does not set it" in \
        err.value.message and "[axes.phi]" in err.value.message


def test_method_override_decides_which_gains_are_required():
    """``vdva design --method optimal`` on a config that gives only absorber frequencies."""
    raw = {"axes": {"x": {"absorbers": [{"omega": 4.0}]}}}
    with pytest.raises(ConfigError, match="required with"):
        design_from_dict(raw)                              # [tuning] method defaults to paper
    design = design_from_dict(raw, method="optimal")
    assert design.tuning == "optimal" and design.axes["x"].absorbers[0].omega == 4.0
    with pytest.raises(ConfigError, match="--method"):
        design_from_dict(raw, method="fastest")


def test_motor_time_constant_default_round_trip_and_toml():
    assert paper_design().vehicle.motor_time_constant == 0.0     # not stated: ideal actuators
    d = design_from_dict({"vehicle": {"motor_time_constant": 0.02}})
    assert d.vehicle.motor_time_constant == 0.02
    again = design_from_dict(tomllib.loads(design_to_toml(d)))
    assert again == d and again.vehicle.motor_time_constant == 0.02


@pytest.mark.parametrize("value", [-1e-3, 1.5, math.inf, math.nan, "fast", True])
def test_motor_time_constant_out_of_range_names_the_field(value):
    with pytest.raises(ConfigError) as exc:
        design_from_dict({"vehicle": {"motor_time_constant": value}})
    assert exc.value.field == "vehicle.motor_time_constant"
    if isinstance(value, float) and math.isfinite(value):
        assert "0..1 s" in exc.value.message
