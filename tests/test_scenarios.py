"""Scenarios: the corrected Bézier step, Table 2 derived by SymPy, Eq. 21, presets, noise, TOML."""

import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest
import sympy as sp

from vdva_design.design import ConfigError
from vdva_design.scenarios import parse as scenario_parse
from vdva_design.scenarios.parse import (
    get_scenario,
    list_scenarios,
    scenario_from_dict,
    scenarios_from_config,
    validate_scenario,
)
from vdva_design.scenarios.presets import PRESETS
from vdva_design.scenarios.references import TIME, AxisReference, Bezier, Cosine, Lissajous
from vdva_design.scenarios.scenario import (
    Disturbance,
    Noise,
    disturbance_values,
    noise_samples,
    reference_expressions,
    reference_values,
)


def test_bezier_step_is_smooth_and_monotone():
    tau = sp.Symbol("tau")
    from vdva_design.scenarios.references import bezier_polynomial

    b = bezier_polynomial(tau)
    assert sp.Poly(b, tau).degree() == 10
    for k in range(5):   # B(0)=0, B(1)=1, derivatives 1–4 vanish at both ends
        assert sp.diff(b, tau, k).subs(tau, 0) == 0
        assert sp.diff(b, tau, k).subs(tau, 1) == (1 if k == 0 else 0)
    # B' = 1260 τ⁴(1 − τ)⁵ ≥ 0: monotone, so the step never overshoots
    assert sp.expand(sp.diff(b, tau) - 1260 * tau**4 * (1 - tau) ** 5) == 0


def test_bezier_reference_values_and_derivatives():
    ref = AxisReference("z", (Bezier(0.0, 10.0, 1.0, 7.0),))
    p, dp, ddp = ref.derivatives(TIME, 2)
    assert float(p.subs(TIME, 0.5)) == 0.0
    assert float(p.subs(TIME, 9.0)) == 10.0
    assert float(dp.subs(TIME, 8.0)) == 0.0
    # Horner form in τ against SymPy's direct derivative of the expanded step
    direct = sp.diff(Bezier(0.0, 10.0, 1.0, 7.0).expression(TIME), TIME, 2)
    for tv in (1.3, 2.9, 4.0, 6.4):
        assert float(ddp.subs(TIME, tv)) == pytest.approx(float(direct.subs(TIME, tv)), rel=1e-12)


def test_bezier_midpoint_is_319_over_512():
    from vdva_design.scenarios.references import bezier_polynomial

    assert bezier_polynomial(sp.Rational(1, 2)) == sp.Rational(319, 512)
    p = AxisReference("z", (Bezier(0.0, 10.0, 1.0, 7.0),)).expression()
    assert float(p.subs(TIME, 4.0)) == pytest.approx(10 * 319 / 512)


def test_lissajous_derivatives_are_sympy_not_table_2():
    s = PRESETS["paper-2.1"]
    t = np.linspace(10.0, 35.0, 2001)
    r = reference_values(s, t)
    big_t = t / 2
    a, k = 10.0, 1.0 / 3.0
    assert np.allclose(r[0], a * np.cos(k * big_t) * np.cos(big_t))
    assert np.allclose(r[3], a * np.cos(k * big_t) * np.sin(big_t))
    # independent check of the SymPy derivatives: central differences of x*, y*
    h = 1e-5
    for row in (0, 3):
        lo = reference_values(s, t - h)[row]
        hi = reference_values(s, t + h)[row]
        assert np.allclose((hi - lo) / (2 * h), r[row + 1], atol=1e-7)
        dlo = reference_values(s, t - h)[row + 1]
        dhi = reference_values(s, t + h)[row + 1]
        assert np.allclose((dhi - dlo) / (2 * h), r[row + 2], atol=1e-7)
    # Table 2 as printed (dT read as the chain-rule factor 1/2) has sign slips:
    dt = 0.5
    table_dx = (a * dt * np.cos(k * big_t) * np.sin(big_t)
                - a * dt * k * np.sin(k * big_t) * np.cos(big_t))
    assert not np.allclose(table_dx, r[1], atol=1e-3)
    assert np.allclose(-table_dx - 2 * a * dt * k * np.sin(k * big_t) * np.cos(big_t), r[1])


def test_lissajous_switch_at_3pi():
    s = PRESETS["paper-2.1"]
    t_s = 3 * math.pi
    before, after = reference_values(s, [t_s - 1e-9, t_s + 1e-9]).T
    assert abs(before[0] - after[0]) < 1e-6 and abs(before[3] - after[3]) < 1e-6  # x*, y* continuous
    assert abs(before[1] - after[1]) < 1e-6                                         # so is ẋ* (= 0)
    assert after[4] - before[4] == pytest.approx(10.0 * (1 / 3) * 0.5, rel=1e-6)   # ẏ* jumps: A k/2


def test_scenario_1_yaw_eq_21():
    s = PRESETS["paper-1"]
    t = np.array([20.0, 25.0, 39.0])
    r = reference_values(s, t)
    assert np.allclose(r[9], 0.5 * np.cos(0.25 * t))
    assert np.allclose(r[10], -0.125 * np.sin(0.25 * t))
    assert np.allclose(r[11], -0.03125 * np.cos(0.25 * t))
    t_s = 6 * math.pi   # the Bézier 0.5 → 0 ends where 0.5 cos(0.25 t) = 0
    lo, hi = reference_values(s, [t_s - 1e-9, t_s + 1e-9])[9]
    assert abs(lo) < 1e-8 and abs(hi) < 1e-8
    assert reference_values(s, [0.0])[9, 0] == 0.5


def test_presets_follow_the_paper():
    assert set(PRESETS) == {"paper-1", "paper-1-disturbed", "paper-2.1", "paper-2.2", "paper-2.3",
                            "paper-2.4", "paper-1-moving"}     # the last: issue 13's ramp
    assert PRESETS["paper-1"].disturbances == ()
    d1 = {d.axis: (d.amplitude, d.omega, d.start)
          for d in PRESETS["paper-1-disturbed"].disturbances}
    assert d1 == {"x": (1.0, 5.0, 20.0), "y": (1.0, 5.0, 20.0), "z": (1.0, 20.0, 20.0),
                  "phi": (0.3, 100.0, 5.0), "theta": (0.3, 80.0, 20.0), "psi": (1.0, 30.0, 16.0)}
    d2 = {d.axis: (d.amplitude, d.omega, d.start) for d in PRESETS["paper-2.3"].disturbances}
    assert d2 == {"x": (0.5, 5.0, 20.0), "y": (0.5, 5.0, 20.0), "z": (1.0, 10.0, 20.0),
                  "phi": (0.3, 30.0, 5.0), "theta": (0.5, 50.0, 20.0), "psi": (1.0, 40.0, 16.0)}
    assert all(PRESETS[f"paper-2.{k}"].design == "paper-2" for k in (1, 2, 3, 4))
    assert PRESETS["paper-1-disturbed"].design == "paper"
    assert not PRESETS["paper-2.2"].absorbers and PRESETS["paper-2.3"].absorbers
    assert PRESETS["paper-2.4"].noise == Noise(0.25, ("phi", "theta", "psi"), 23)
    assert PRESETS["paper-2.3"].noise is None
    assert PRESETS["paper-2.3"].reference("psi").segments == (Bezier(0.0, 0.72, 1.0, 7.0),)
    assert PRESETS["paper-1"].initial_state()[5] == 0.5


def test_disturbances_start_strictly_after_their_time():
    s = PRESETS["paper-1-disturbed"]
    d = disturbance_values(s, [20.0, 20.001])
    assert d[0, 0] == 0.0 and d[0, 1] == pytest.approx(math.sin(5 * 20.001))
    assert d[3, 0] == pytest.approx(0.3 * math.sin(100 * 20.0))


def test_noise_eq_23_is_seeded_and_bounded():
    s = PRESETS["paper-2.4"]
    a, b = noise_samples(s, 5000), noise_samples(s, 5000)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, noise_samples(replace(s, noise=Noise(seed=24)), 5000))
    assert np.all(a[:3] == 0.0)                        # no noise on x, y, z
    mag = np.abs(a[3:])                                 # Γ·|U + sign(N) − 0.5| ∈ [Γ/2, 3Γ/2]
    assert mag.min() >= 0.125 and mag.max() <= 0.375
    assert abs(a[3:].mean()) < 0.01                     # zero mean: sign(N) is symmetric
    assert np.all(noise_samples(PRESETS["paper-2.3"], 10) == 0.0)


def test_reference_expressions_are_cached_and_complete():
    exprs = reference_expressions(PRESETS["paper-2.3"])
    assert len(exprs) == 12
    assert all(e.free_symbols <= {TIME} for e in exprs)
    assert reference_expressions(PRESETS["paper-2.3"]) is exprs


def test_toml_scenario_from_base_and_overrides():
    raw = {"scenarios": {"gust": {
        "base": "paper-1-disturbed", "duration": 12.0, "design": "config",
        "disturbances": [{"axis": "x", "amplitude": 0.2, "omega": 5.0, "start": 2.0}],
        "references": {"psi": [{"kind": "constant", "value": 0.1},
                               {"kind": "cosine", "amplitude": 0.1, "omega": 1.0, "start": 5.0}]},
        "noise": {"amplitude": 0.01, "seed": 3},
        "metrics_window": [8.0, 12.0]}}}
    sc = scenarios_from_config(raw)["gust"]
    assert sc.duration == 12.0 and sc.design is None and sc.window() == (8.0, 12.0)
    assert sc.disturbances == (Disturbance("x", 0.2, 5.0, 2.0),)
    assert sc.reference("psi").segments[1] == Cosine(0.1, 1.0, start=5.0)
    assert sc.reference("z") == PRESETS["paper-1-disturbed"].reference("z")
    assert sc.noise == Noise(amplitude=0.01, seed=3)
    assert "gust" in list_scenarios(raw) and "paper-2.4" in list_scenarios(raw)
    assert get_scenario("gust", raw, duration=10.0, metrics_window=(5.0, 10.0)).duration == 10.0


def test_lissajous_segment_in_toml():
    sc = scenario_from_dict("l", {"references": {"x": [{"kind": "lissajous", "amplitude": 2.0,
                                                        "start": 0.0}]}})
    assert sc.reference("x").segments == (Lissajous(amplitude=2.0, start=0.0),)
    assert sc.design is None


@pytest.mark.parametrize(("data", "field"), [
    ({"duration": -1.0}, "scenarios.bad.duration"),
    ({"duration": 1.0, "step": 2.0}, "scenarios.bad.step"),
    ({"step": float("nan")}, "scenarios.bad.step"),
    ({"disturbances": [{"axis": "x", "amplitude": 1.0, "omega": float("inf")}]},
     "scenarios.bad.disturbances[0].omega"),
    ({"disturbances": [{"axis": "x", "amplitude": 1.0, "omega": float("nan")}]},
     "scenarios.bad.disturbances[0].omega"),
    ({"disturbances": [{"axis": "w", "amplitude": 1.0, "omega": 1.0}]},
     "scenarios.bad.disturbances[0].axis"),
    ({"disturbances": [{"axis": "x", "omega": 1.0}]}, "scenarios.bad.disturbances[0].amplitude"),
    ({"references": {"x": [{"kind": "cosine", "amplitude": 1.0, "omega": float("inf")}]}},
     "scenarios.bad.references.x[0].omega"),
    ({"references": {"x": [{"kind": "bezier", "initial": 0, "final": 1, "t1": 3, "t2": 2}]}},
     "scenarios.bad.references.x[0].t2"),
    ({"references": {"x": [{"kind": "spline"}]}}, "scenarios.bad.references.x[0].kind"),
    ({"references": {"x": [{"kind": "bezier", "initial": 0}]}},
     "scenarios.bad.references.x[0].final"),
    ({"references": {"phi": [{"kind": "constant", "value": 0.1}]}}, "scenarios.bad.references.phi"),
    ({"noise": {"seed": -1}}, "scenarios.bad.noise.seed"),
    ({"noise": {"axes": ["q"]}}, "scenarios.bad.noise.axes"),
    ({"metrics_window": [30.0, 50.0]}, "scenarios.bad.metrics_window"),
    ({"initial_pose": [0, 0, 0, 2.0, 0, 0]}, "scenarios.bad.initial_pose"),
    ({"base": "paper-3"}, "scenarios.bad.base"),
    ({"colour": "red"}, "scenarios.bad.colour"),
    ({"absorbers": "yes"}, "scenarios.bad.absorbers"),
])
def test_bad_scenarios_name_the_field(data, field):
    with pytest.raises(ConfigError) as info:
        scenario_from_dict("bad", data)
    assert info.value.field == field


def test_unknown_scenario_and_bad_overrides():
    with pytest.raises(ConfigError, match="unknown scenario 'paper-3'"):
        get_scenario("paper-3")
    with pytest.raises(ConfigError) as info:
        get_scenario("paper-1", duration=-2.0)
    assert info.value.field == "scenario.duration"
    with pytest.raises(ConfigError, match="larger than the duration"):
        get_scenario("paper-1", duration=0.5, step=1.0)
    with pytest.raises(ConfigError):
        validate_scenario(replace(PRESETS["paper-1"], duration=math.inf))


def test_module_docstring_toml_example_parses():
    doc = scenario_parse.__doc__
    start = doc.index("    [scenarios.gusty-hover]")
    block = doc[start:doc.index("\n\n", start)]          # the indented literal block
    block = "\n".join(line.removeprefix("    ") for line in block.splitlines())
    sc = scenarios_from_config(tomllib.loads(block))["gusty-hover"]
    assert sc.design is None and sc.window() == (25.0, 30.0)
    assert sc.plant.model == "rigid-body" and sc.plant.mass_error == 0.1
    assert sc.description.startswith("based on paper-1")
    assert [d.omega for d in sc.disturbances] == [7.0, 40.0]


def test_describe_scenario_states_every_open_choice():
    from vdva_design.scenarios.scenario import describe_scenario

    text = describe_scenario(PRESETS["paper-1-disturbed"])
    assert "[7, 18.85] s; from 18.85 s: 0.5·cos(0.25 t) (Eq. 21)" in text
    assert "phi: 0.3·sin(100 t) for t > 5 s" in text and "[35, 40] s" in text
    text2 = describe_scenario(PRESETS["paper-2.4"])
    assert "from 9.425 s: Lissajous (Table 2)" in text2 and "seed 23" in text2
    assert describe_scenario(PRESETS["paper-2.2"]).count("| absorbers | removed |") == 1


def test_a_table_on_a_preset_says_what_it_replaced_and_flies_the_configs_design():
    """A scenario based on a preset keeps the preset's description only while it keeps what
    the description speaks of, and runs the CONFIG's design (no "names design" note)."""
    kept = scenario_from_dict("slow", {"base": "paper-1-disturbed", "duration": 30.0})
    assert kept.description.startswith("based on paper-1-disturbed: ")
    swapped = scenario_from_dict("mine", {"base": "paper-1-disturbed", "disturbances": [
        {"axis": "z", "amplitude": 0.1, "omega": 7.0, "start": 5.0}]})
    base = get_scenario("paper-1-disturbed").description
    assert base not in swapped.description and "its own disturbances" in swapped.description
    assert kept.design is None and swapped.design is None


@pytest.mark.parametrize(("table", "field", "message"), [
    ({"name": "other"}, "scenarios.mine.name", "unknown key"),
    ({"design": "papr"}, "scenarios.mine.design", "must be 'config', '' or a design preset"),
])
def test_a_scenario_table_names_no_other_scenario_or_design(table, field, message):
    """The table's own name is the scenario's, and ``design`` is a preset (or the CONFIG's)."""
    with pytest.raises(ConfigError) as err:
        scenario_from_dict("mine", {"base": "paper-1", **table})
    assert err.value.field.startswith(field) and message in str(err.value)
