"""Issue 13's comparison: fixed absorbers, rotor-driven absorbers, and a sensor-side dynamic notch."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner
from scipy import signal

from vdva_design.analysis.baseline_compare import VdvaAxis
from vdva_design.cli import main
from vdva_design.design import AXES, EstimatorSettings, paper_design
from vdva_design.model.dynamic_notch import (
    NOTCH_Q,
    analog_notch,
    biquad_step,
    notch_coefficients,
    notch_controller,
    notch_response,
)
from vdva_design.model.status_word import ADAPTIVE_STATUS_BIT
from vdva_design.pipeline.adaptive_comparison import (
    CONTROLLERS,
    AxisAttenuation,
    _where_lost,
    adaptive_comparison,
    adaptive_json,
    adaptive_lines,
    estimated_flight,
    fixed_variant,
    moving_span,
    rotor_driven_variant,
)
from vdva_design.pipeline.baseline_stage import build_adaptive_section
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.moving_metrics import BELOW_DB
from vdva_design.tuning.resolve import resolve_loaded
from vdva_design.tuning.tune import tune
from vdva_design.validation import validate_design

T = 1e-3


@pytest.mark.parametrize("omega", [5.0, 30.0, 100.0, 1000.0])
def test_the_notch_zeroes_its_frequency_and_passes_far_from_it(omega):
    h = notch_response(omega, T, [omega, 1e-3 * omega, math.pi / T * 0.999])
    assert abs(h[0]) < 1e-9                  # rounding of 1 − 2 cos ΩT + 1 at small ΩT
    assert abs(abs(h[1]) - 1.0) < 1e-6 and abs(abs(h[2]) - 1.0) < 1e-3
    # against scipy: the same coefficients' response, and the analog prototype N(s) mapped by
    # the bilinear transform prewarped at Ω (RBJ's notch is exactly that map)
    b0, b1, b2, a1, a2 = notch_coefficients(omega, T)
    w = omega * np.geomspace(0.05, min(20.0, 0.99 * math.pi / (T * omega)), 301)
    _, h_scipy = signal.freqz([b0, b1, b2], [1.0, a1, a2], worN=w * T)
    assert np.allclose(notch_response(omega, T, w), h_scipy, atol=1e-9)
    bz, az = signal.bilinear(*analog_notch(omega, NOTCH_Q), fs=omega / (2.0 * math.tan(omega * T / 2)))
    assert np.allclose(np.array([b0, b1, b2]), bz / az[0], atol=1e-12)
    assert np.allclose(np.array([1.0, a1, a2]), az / az[0], atol=1e-12)


def test_the_biquad_step_is_lfilter_and_removes_a_sine_at_its_frequency():
    rng = np.random.default_rng(13)
    x = rng.standard_normal(2000)
    coeffs = notch_coefficients(30.0, T)
    state, y = (0.0, 0.0), []
    for v in x:
        out, state = biquad_step(coeffs, state, v)
        y.append(out)
    b0, b1, b2, a1, a2 = coeffs
    assert np.allclose(y, signal.lfilter([b0, b1, b2], [1.0, a1, a2], x), atol=1e-12)
    t = np.arange(20000) * T                                   # 20 s of sin 30t
    tail = signal.lfilter([b0, b1, b2], [1.0, a1, a2], np.sin(30.0 * t))[-2000:]
    assert np.abs(tail).max() < 1e-3                          # the notch's transient (Ω/2Q = 3/s) gone


def _rotor_design():
    return rotor_driven_variant(tune(paper_design(), "optimal").design, 0.3)


def test_the_step_notches_the_measurement_at_the_rotor_speed_harmonic():
    """φ measured as sin(ω t) with ω the rotor speed's φ harmonic (20 × 4 rad/s): the PD's v_φ
    dies out once the notch settles (its transient decays at Ω/2Q = 8/s); the same sine 30 %
    off the notch frequency still drives v_φ."""
    design = _rotor_design()
    ctrl = notch_controller(design)
    assert ctrl.rotor_input and ctrl.axes == AXES
    step = ctrl.signals

    def late_vx(omega_meas, w):
        xi, out = ctrl.initial_state, []
        for k in range(3000):
            y = np.zeros(12)
            y[3], y[9] = np.sin(omega_meas * k * T), omega_meas * np.cos(omega_meas * k * T)
            _, xi, status, v, *_ = step(y, np.zeros(12), xi, ctrl.parameters, w)
            out.append(float(v[3]))
            assert int(status) >> ADAPTIVE_STATUS_BIT & 1 == 0
        return np.abs(out[-1000:]).max()

    hit, miss = late_vx(80.0, 4.0), late_vx(104.0, 4.0)        # φ: harmonic 100/5 = 20
    assert hit < 1e-2 * miss and miss > 1.0


def test_the_step_guards_the_rotor_speed_and_the_measurement():
    ctrl = notch_controller(_rotor_design())
    xi = ctrl.initial_state + 0.0
    xi[-4:] = [0.1, 0.2, 0.3, 0.4]
    y = np.zeros(12)
    _, xi_nan_w, status, *_ = ctrl.signals(y, np.zeros(12), xi, ctrl.parameters, math.nan)
    _, xi_nominal, status_ok, *_ = ctrl.signals(y, np.zeros(12), xi, ctrl.parameters, 5.0)
    assert int(status) >> ADAPTIVE_STATUS_BIT & 1 == 1 and int(status_ok) >> ADAPTIVE_STATUS_BIT & 1 == 0
    assert np.allclose(np.array(xi_nan_w), np.array(xi_nominal), atol=1e-15)   # w0 = 5: nominal Ω
    y[3] = math.nan
    out, xi_next, status, *_ = ctrl.signals(y, np.zeros(12), xi, ctrl.parameters, 5.0)
    assert int(status) & 1 and np.array_equal(np.array(xi_next).ravel(), xi)    # held
    m, g = ctrl.design.vehicle.mass, ctrl.design.vehicle.g
    assert np.allclose(np.array(out).ravel(), [m * g, 0.0, 0.0, 0.0])


def test_a_fixed_design_gives_fixed_notches_and_the_variants_round_trip():
    design = tune(paper_design(), "optimal").design
    ctrl = notch_controller(design)
    assert not ctrl.rotor_input and ctrl.step.n_in() == 4
    assert fixed_variant(rotor_driven_variant(design, 0.3)) == design
    validate_design(fixed_variant(rotor_driven_variant(design, 0.3)))
    assert moving_span(get_scenario("paper-1-moving")) == pytest.approx(0.3, abs=1e-12)


@pytest.fixture(scope="module")
def comparison():
    return adaptive_comparison(tune(paper_design(), "optimal").design, get_scenario("paper-1-moving"))


def test_the_rotor_driven_absorber_keeps_the_rejection_the_fixed_one_loses(comparison):
    assert not comparison.errors and set(comparison.attenuation) == set(CONTROLLERS)
    fixed, rotor = comparison.attenuation["fixed"], comparison.attenuation["rotor"]
    lost = [a for a in AXES if fixed[a].below_fraction > 0.0]
    assert len(lost) >= 4                                      # z, φ, θ, ψ fall below 6 dB
    for a in AXES:
        assert rotor[a].minimum_db > fixed[a].minimum_db, a
        assert rotor[a].below_fraction == 0.0, a
        if a in lost:
            assert rotor[a].minimum_db > BELOW_DB + 10.0, a



def test_on_the_rigid_body_too_the_rotor_driven_absorber_keeps_20_db_where_fixed_loses_it(comparison):
    """The issue's acceptance on the plant that is not the controller's model: ≥ 20 dB on every
    axis where the fixed absorbers fall below 6 dB. The rigid body's own coupling is in the
    error (φ·θ products on ψ, the attitude loop tracking the x/y loop's command on φ and θ),
    so this holds only if the demodulation keeps that coupling out of the disturbance's
    component (:mod:`vdva_design.sim.moving_metrics`: with a flat three-period window it read
    14–15 dB on φ, θ, ψ for a disturbance rejected by 67 dB)."""
    assert "fixed" not in comparison.rigid_errors and "rotor" not in comparison.rigid_errors
    fixed, rotor = comparison.rigid_attenuation["fixed"], comparison.rigid_attenuation["rotor"]
    lost = [a for a in AXES if fixed[a].below_fraction > 0.0]
    assert len(lost) >= 4                                      # z, φ, θ, ψ fall below 6 dB
    for a in lost:
        assert rotor[a].minimum_db >= 20.0, a

def test_the_notch_run_completes_and_its_margin_is_below_the_pd_loops(comparison):
    """The notch flight completes the ramp (no divergence in its 45 s); linearly, its frozen
    loop is weakly unstable below the PD's crossover (the report says so: max Re > 0, ρ > 1)."""
    notch = comparison.attenuation["pd-notch"]
    for a in AXES:
        margins = {m.name: m for m in comparison.margins[a]}
        assert margins["pd-notch"].phase_margin < margins["pd"].phase_margin - 30.0, a
        assert margins["pd-notch"].phase_margin < margins["rotor"].phase_margin, a
        for name in ("pd", "fixed", "rotor"):
            assert margins[name].stable and margins[name].sampled_radius < 1.0, (a, name)
        # the continuous verdict (with the T/2 lag) and the sampled one agree on the notch loop
        assert margins["pd-notch"].stable == (margins["pd-notch"].sampled_radius < 1.0), a
        # the notch hides the force from the loop: the vehicle moves more than under the PD
        assert notch[a].median_db < 0.0, a


def test_the_notch_hides_the_force_instead_of_rejecting_it():
    """Linearly, at the notch frequency the PD + notch loop's E/F is the open-loop axis's
    1/(M s²) (the loop sees nothing there): more error than the PD's 1/(M s² + β0 + β1 s)
    wherever |1 + L_PD| > 1, as on every axis of the tuned design at every Ω' of the ramp."""
    design = tune(paper_design(), "optimal").design
    for a in AXES:
        M = design.vehicle.axis_inertia(a)
        num, den = VdvaAxis(design, a, True).polynomials()
        for lam in (0.7, 1.0, 1.3):
            w = lam * design.axes[a].absorbers[0].omega
            nn, nd = analog_notch(w)
            q = np.polymul(den, nd)
            char = np.polyadd(np.polymul([M, 0.0, 0.0], q), np.polymul(num, nn))
            s = 1j * w
            ef = np.polyval(q, s) / np.polyval(char, s)
            assert abs(ef * M * s * s - 1.0) < 1e-9, (a, lam)
            assert abs(ef) > abs(1.0 / (M * s * s + np.polyval(num, s))), (a, lam)


def test_the_section_renders_every_row_and_the_json_is_stable(comparison):
    lines = adaptive_lines(comparison)
    text = "\n".join(lines)
    for label in ("| fixed absorbers |", "| rotor-driven absorbers |", "| PD + dynamic notch |",
                  "| PD alone (absorbers off) |"):
        assert label in text
    # the attenuation tables (ideal and rigid-body plants) and the margin table
    assert text.count("| fixed absorbers |") == 3 and "on the rigid-body plant" in text
    assert "continuous" in text and "dB" in text and "degrees" in text
    doc = adaptive_json(comparison)
    once, twice = (json.dumps(adaptive_json(comparison), sort_keys=True) for _ in range(2))
    assert once == twice and list(doc["attenuation"]) == list(CONTROLLERS)
    assert set(doc["phase_margin"]["psi"]) == {"pd", "fixed", "rotor", "pd-notch"}
    rigid = doc["rigid_body"]
    assert rigid["scenario"] == "paper-1-moving"          # flown within the yaw authority, name kept
    assert set(rigid["attenuation"]) | set(rigid["errors"]) == set(CONTROLLERS)


def test_the_build_section_runs_on_a_moving_scenario_only(tmp_path):
    """A rotor-driven CONFIG: its own absorbers are the adaptive row, their fixed variant the
    fixed one (a valid design: the stiffness law reset)."""
    resolved = resolve_loaded(rotor_driven_variant(paper_design(), 0.3), {"tuning": {"method": "optimal"}})
    quiet = [get_scenario("paper-1-disturbed")]
    alone = build_adaptive_section(resolved, quiet, "paper-1-disturbed", lambda m: None)
    assert alone[0] == "## Absorbers that follow the disturbance"      # the design's own section
    assert not any(line.startswith("### Fixed") for line in alone)      # no comparison
    short = replace(get_scenario("paper-1-moving"), duration=30.0, metrics_window=(25.0, 30.0))
    said = []
    lines = build_adaptive_section(resolved, [*quiet, short], "paper-1-disturbed", said.append, tmp_path)
    assert lines[:len(alone)] == alone and lines[len(alone)].startswith("### Fixed, adaptive") and said
    doc = json.loads((tmp_path / "paper-1-moving" / "adaptive_comparison.json").read_text())
    assert doc["scenario"] == "paper-1-moving" and "own rotor-driven" in doc["variant"]
    assert not doc["errors"] and sorted(doc["attenuation"]) == sorted(CONTROLLERS)


@pytest.mark.slow
def test_vdva_build_reports_the_comparison_on_a_moving_scenario(tmp_path):
    """``vdva build`` of a fixed-absorber CONFIG with ``paper-1-moving`` among its scenarios:
    the report has the section (the rotor-driven variant named), the JSON is written."""
    cfg = tmp_path / "fixed.toml"
    cfg.write_text('name = "fixed"\n[tuning]\nmethod = "optimal"\n[build]\n'
                   'scenarios = ["paper-1-moving"]\ncomparisons = []\nrobust_runs = 0\n')
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["build", str(cfg), "--out", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    report = (out / "reports" / "README.md").read_text()
    assert "### Fixed, adaptive and a sensor-side notch on `paper-1-moving`" in report
    assert "made rotor-driven" in report and "| PD + dynamic notch |" in report
    doc = json.loads((out / "simulations" / "paper-1-moving" / "adaptive_comparison.json").read_text())
    assert sorted(doc["attenuation"]) == sorted(CONTROLLERS) and not doc["errors"]


def test_the_estimated_row_estimates_every_axis_keeping_the_designs_own_estimators():
    """A design with its own estimator on z only: the comparison's estimated flight keeps z's
    (its settings) and estimates every other absorber with the defaults (before, the row flew
    the design as given, its fixed absorbers on the other axes included in the row's summary)."""
    base = paper_design()
    own = replace(base.axes["z"].absorbers[0], source="estimate", omega_min=15.0, omega_max=25.0,
                  estimator=EstimatorSettings(gain=4.0))
    design = base.with_axes({**base.axes, "z": replace(base.axes["z"], absorbers=(own,))})
    flight = estimated_flight(design, 0.3)
    assert flight.axes["z"].absorbers[0] == own
    for a in AXES:
        for ab, nominal in zip(flight.axes[a].absorbers, base.axes[a].absorbers, strict=True):
            assert ab.source == "estimate"
            if a != "z":
                want = (0.7 * nominal.omega, 1.3 * nominal.omega)
                assert (ab.omega_min, ab.omega_max) == pytest.approx(want)
                assert ab.estimator is None


def test_the_section_states_the_acceptance_on_each_plant_in_bold_when_it_fails():
    """Where the fixed absorbers lose the ramp, the least the rotor-driven and the estimated
    ones keep, per plant; below 20 dB in bold (a plant where they do not is said, not hidden
    in the table). A notch that diverged does not suppress it."""
    def att(fixed_below, rotor, est):
        return {"fixed": {"psi": AxisAttenuation("psi", 4.8, 9.0, fixed_below)},
                "rotor": {"psi": AxisAttenuation("psi", rotor, 60.0, 0.0)},
                "estimate": {"psi": AxisAttenuation("psi", est, 30.0, 0.0)},
                "pd-notch": {}}
    bad = _where_lost(["psi"], att(0.1, 35.4, 16.5), {"pd-notch": "diverged at 5 s"})
    assert bad[-1] == ("Where the fixed absorbers fall below 6 dB (ψ) the least kept: rotor-driven "
                       "absorbers 35.4 dB (on ψ); **estimated absorbers (SOGI-FLL) 16.5 dB (on ψ), "
                       "below 20 dB**.")
    good = _where_lost(["psi"], att(0.1, 35.4, 26.7), {})
    assert "**" not in good[-1] and "26.7 dB (on ψ)" in good[-1]
    assert _where_lost(["psi"], att(0.0, 35.4, 16.5), {}) == []       # fixed never lost it
    assert _where_lost(["psi"], att(0.1, 35.4, 16.5), {"estimate": "diverged"}) == []
