"""Moving absorbers in the design (issue 13): the source fields, their validation and TOML form."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.config import design_from_dict, design_to_dict, design_to_toml, load_design
from vdva_design.design import ConfigError, paper_design
from vdva_design.tuning.resolve import design_fingerprint
from vdva_design.validation import adaptive_frequency_limit

ROTOR_X = {"omega": 5.0, "mass": 0.49, "source": "rotor", "harmonic": 2.0,
           "omega_min": 3.5, "omega_max": 6.5}


def _with_x(*absorbers):
    return design_from_dict({"axes": {"x": {"beta0": 25.0, "beta1": 1.0,
                                            "absorbers": list(absorbers)}}})


def test_fixed_is_the_default_and_leaves_the_design_unchanged():
    d = paper_design()
    ab = d.axes["x"].absorbers[0]
    assert (ab.source, ab.harmonic, ab.omega_min, ab.omega_max, ab.stiffness_law) == (
        "fixed", None, None, None, "constant-ma")
    assert not d.adaptive_absorbers()
    # the dict form of a fixed absorber has only omega and mass: the fingerprint is today's
    assert design_to_dict(d)["axes"]["x"]["absorbers"] == [{"omega": 5.0, "mass": 0.49}]
    assert design_fingerprint(design_from_dict(design_to_dict(d))) == design_fingerprint(d)


def test_rotor_absorber_round_trips(tmp_path):
    d = _with_x(ROTOR_X)
    ab = d.axes["x"].absorbers[0]
    assert ab.adaptive and ab.harmonic == 2.0 and (ab.omega_min, ab.omega_max) == (3.5, 6.5)
    assert d.adaptive_absorbers() == [("x", 0, ab)]
    path = tmp_path / "d.toml"
    path.write_text(design_to_toml(d))
    assert load_design(path) == d
    assert design_fingerprint(d) != design_fingerprint(paper_design())


def test_the_range_limit_is_half_nyquist():
    assert adaptive_frequency_limit(1000.0) == pytest.approx(0.5 * 3141.592653589793)
    top = adaptive_frequency_limit(1000.0)
    _with_x({**ROTOR_X, "omega_max": top})                     # the bound itself is allowed
    with pytest.raises(ConfigError, match=r"omega_max: must satisfy .* ≤ 1570.8 rad/s"):
        _with_x({**ROTOR_X, "omega_max": top * 1.001})


@pytest.mark.parametrize(("change", "field", "text"), [
    ({"source": "rpm"}, "source", "must be one of 'fixed', 'rotor'"),
    ({"harmonic": 0.0}, "harmonic", "must be > 0"),
    ({"harmonic": 65.0}, "harmonic", "must be ≤ 64"),
    ({"harmonic": "two"}, "harmonic", "must be a number"),
    ({"omega_min": 5.5}, "omega_min", "omega_min ≤ omega = 5"),
    ({"omega_min": 0.0}, "omega_min", "0.001 ≤ omega_min"),
    ({"omega_max": 4.0}, "omega_max", "omega = 5 ≤ omega_max"),
    ({"omega_max": float("nan")}, "omega_max", "must be finite"),
    ({"stiffness_law": "constant-c"}, "stiffness_law", "'constant-ma', 'constant-ka'"),
])
def test_bad_rotor_fields_name_the_field_and_the_range(change, field, text):
    with pytest.raises(ConfigError) as info:
        _with_x({**ROTOR_X, **change})
    assert info.value.field == f"axes.x.absorbers[0].{field}"
    assert text in info.value.message


@pytest.mark.parametrize("missing", ["harmonic", "omega_min", "omega_max"])
def test_rotor_fields_are_required(missing):
    ab = {k: v for k, v in ROTOR_X.items() if k != missing}
    with pytest.raises(ConfigError, match=rf"absorbers\[0\]\.{missing}: is required with source"):
        _with_x(ab)


@pytest.mark.parametrize("extra", [{"harmonic": 1.0}, {"omega_min": 4.0}, {"omega_max": 6.0},
                                   {"stiffness_law": "constant-ka"}])
def test_fixed_absorbers_refuse_the_rotor_fields(extra):
    with pytest.raises(ConfigError, match="only for a moving absorber"):
        _with_x({"omega": 5.0, "mass": 0.49, **extra})


def test_ranges_on_one_axis_must_not_overlap():
    with pytest.raises(ConfigError, match=r"absorbers\[1\]\.omega: duplicates .* 3.5..6.5 rad/s"):
        _with_x(ROTOR_X, {"omega": 6.0, "mass": 0.49})
    d = _with_x(ROTOR_X, {"omega": 8.0, "mass": 0.49})        # disjoint: fine
    assert len(d.axes["x"].absorbers) == 2


def test_constant_ma_bounds_the_stiffness_at_omega_max():
    # m_a = 1e4·m: √(k_a/m) = Ω·100 is 500 rad/s at Ω = 5 but 1.5e5 at omega_max = 1500,
    # beyond 10·ω_s = 62832 rad/s; with constant k_a the stiffness stays the one at Ω
    heavy = {**ROTOR_X, "mass": 9800.0, "omega_max": 1500.0}
    with pytest.raises(ConfigError, match=r"absorbers\[0\]\.mass: gives √\(k_a/M\)"):
        _with_x(heavy)
    assert _with_x({**heavy, "stiffness_law": "constant-ka"}).axes["x"].absorbers[0].mass == 9800.0


def test_cli_exits_2_and_writes_nothing(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[axes.x]\nbeta0 = 25.0\nbeta1 = 1.0\n[[axes.x.absorbers]]\nomega = 5.0\n"
                   "mass = 0.49\nsource = \"rotor\"\nharmonic = 1.0\nomega_min = 4.0\n"
                   "omega_max = 3000.0\n")
    out = tmp_path / "out.toml"
    result = CliRunner().invoke(main, ["design", str(cfg), "--out", str(out)],
                                catch_exceptions=False)
    assert result.exit_code == 2
    assert result.stderr.strip().startswith("error: axes.x.absorbers[0].omega_max: must satisfy")
    assert not out.exists()
