"""The Design value, its TOML round trip and its validation."""

import math
import tomllib
from dataclasses import replace

import pytest

from vdva_design.config import (
    AXES,
    Absorber,
    AxisLoop,
    ConfigError,
    design_from_dict,
    design_to_toml,
    paper_design,
    validate_design,
)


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
