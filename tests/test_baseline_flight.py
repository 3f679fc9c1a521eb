"""Baselines in the nonlinear loop (issue 14): the step, its discretisation, the simulated comparison."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from vdva_design.analysis.authority import yaw_authority
from vdva_design.analysis.baseline_compare import linear_comparison
from vdva_design.analysis.baseline_designs import BASELINES, tune_adrc
from vdva_design.analysis.baseline_retune import stable_baselines
from vdva_design.analysis.checks import check_design
from vdva_design.design import AXES, paper_design
from vdva_design.model.baseline_law import (
    ORDER,
    AxisStateSpace,
    baseline_controller,
    discrete_axis_law,
    sampled_radius,
)
from vdva_design.model.discrete_controller import discrete_controller
from vdva_design.pipeline.baseline_stage import baseline_section
from vdva_design.pipeline.comparison_section import (
    _transient_reason,
    acceptance_lines,
    simulated_json,
    simulated_lines,
    standing_lines,
)
from vdva_design.pipeline.simulated_comparison import (
    settling_times,
    simulated_comparison,
    within_yaw_authority,
)
from vdva_design.proofs.design_proofs import prove_design
from vdva_design.report.inputs import ReportInputs
from vdva_design.report.markdown import render_report
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.references import AxisReference, Bezier, Constant
from vdva_design.scenarios.scenario import Disturbance, Scenario
from vdva_design.sim.baseline_flight import (
    baseline_laws,
    flight_controller,
    step_operations,
)
from vdva_design.sim.metrics import compute_metrics
from vdva_design.sim.simulate import SimulationError, simulate

#: A level hover at z = 1 m with a disturbance on every axis from t = 0 (no yaw motion).
_DIST = (Disturbance("x", 1.0, 5.0), Disturbance("y", 1.0, 5.0), Disturbance("z", 1.0, 20.0),
         Disturbance("phi", 0.3, 100.0), Disturbance("theta", 0.3, 80.0),
         Disturbance("psi", 0.05, 30.0))
_HOVER = Scenario(name="hover", references=(AxisReference("z", (Constant(1.0),)),),
                  disturbances=_DIST, duration=12.0, metrics_window=(10.0, 12.0))


def _pd_laws(design):
    pd = design.without_absorbers()
    return {a: discrete_axis_law([pd.axes[a].beta1, pd.axes[a].beta0], [1.0], 1e-3, 5.0)
            for a in AXES}


def test_the_baseline_step_with_vdva_s_pd_is_vdva_s_absorbers_off_step():
    """The same feedback-linearising step: with Eq. 14's PD as its law it is vdva-pd, bit for bit."""
    design = paper_design()
    base, ref = baseline_controller(design, _pd_laws(design)), discrete_controller(
        design.without_absorbers())
    rng = np.random.default_rng(14)
    n = ORDER * len(AXES)
    for _ in range(20):
        y, r = rng.normal(scale=0.3, size=12), rng.normal(scale=0.3, size=12)
        filt = rng.normal(scale=0.1, size=4)
        got = base.signals(y, r, np.concatenate([np.zeros(n), filt]), base.parameters)
        want = ref.signals(y, r, filt, ref.parameters)
        for k in (0, 2, 3, 4, 5):
            assert np.array_equal(np.asarray(got[k]), np.asarray(want[k])), k
        assert np.array_equal(np.asarray(got[1])[n:], np.asarray(want[1]))


def test_the_guards_give_the_safe_output():
    design = paper_design()
    ctrl = flight_controller(design, "pid")
    y = np.zeros(12)
    y[3] = math.nan
    out, xi_next, status = ctrl.step(y, np.zeros(12), ctrl.initial_state + 1.0, ctrl.parameters)
    assert np.asarray(out).ravel().tolist() == [design.vehicle.mass * design.vehicle.g, 0, 0, 0]
    assert np.all(np.asarray(xi_next) == 1.0) and int(status) & 1     # state held, bit 0


@pytest.mark.parametrize("name", BASELINES)
def test_the_discrete_law_is_c_of_s(name):
    """H(e^{jωT}) of the discrete law against C(jω): 1 % off Ω; the jω-axis terms stay at Ω."""
    design = paper_design()
    laws = baseline_laws(design, name)
    T = 1.0 / design.controller.rate
    for a in AXES:
        law, omega = laws[a], design.axes[a].absorbers[0].omega
        num, den = stable_baselines(design, a, omega)[name].controller.polynomials()
        A = np.asarray(law.a, dtype=float).reshape(law.order, law.order)

        def H(w, law=law, A=A):
            z = np.exp(1j * w * T)
            x = np.linalg.solve(z * np.eye(law.order) - A, np.asarray(law.b)) if law.order else []
            return np.dot(law.c, x) + law.d + law.d_rate * 1j * w
        for w in (0.5 * omega, 1.3 * omega):
            C = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
            assert abs(H(w) - C) <= 1e-2 * abs(C), (a, w)
        if name == "pid-notch":           # the notch's zeros at e^{±jΩT}: |H(Ω)| ≪ the PID's
            assert abs(H(omega)) < 1e-6 * abs(np.polyval(num, 2j * omega) / np.polyval(den, 2j * omega))
        if name == "pr":                  # the resonant poles exactly at e^{±jΩT}
            eig = np.linalg.eigvals(A)
            assert np.min(np.abs(eig - np.exp(1j * omega * T))) < 1e-9
        assert law.hold == tuple(i == 0 and name != "pr" for i in range(law.order))


def test_an_improper_c_puts_its_s_on_the_rate():
    law = discrete_axis_law([2.0, 3.0, 4.0], [1.0, 0.0], 1e-3, 0.0)      # 2 s + 3 + 4/s
    assert law.d_rate == 2.0 and law.order == 1 and law.hold == (True,)
    assert law.d == pytest.approx(3.0 + 4.0 * 1e-3 / 2)
    with pytest.raises(ValueError, match="improper"):
        discrete_axis_law([1.0, 0.0, 0.0], [1.0], 1e-3, 0.0)
    with pytest.raises(ValueError, match="ORDER"):
        AxisStateSpace(a=((0.0,) * 5,) * 5, b=(0.0,) * 5, c=(0.0,) * 5).padded()


def test_the_sampled_radius_flags_what_sampling_breaks():
    """ADRC on ψ at the fair tuning (crossover 1.6·10³ rad/s at 1 kHz) is stable in continuous
    time, not sampled; the one flown (retuned to the nearest stable scale) is stable sampled."""
    design = paper_design()
    T, J = 1e-3, design.vehicle.axis_inertia("psi")
    fair = discrete_axis_law(*tune_adrc(design, "psi").polynomials(), T, 30.0)
    assert np.max(np.roots(np.polyadd(np.polymul([J, 0, 0], tune_adrc(design, "psi").polynomials()[1]),
                                      tune_adrc(design, "psi").polynomials()[0])).real) < 0
    assert sampled_radius(fair, J, T) > 1.1
    assert sampled_radius(flight_controller(design, "adrc").laws["psi"], J, T) < 1.0
    for a, law in flight_controller(design, "pid").laws.items():
        assert sampled_radius(law, design.vehicle.axis_inertia(a), T) < 1.0, a
    pd = _pd_laws(design)["x"]                 # the double integrator under a PD: |λ| < 1
    assert sampled_radius(pd, design.vehicle.mass, T) < 1.0
    assert sampled_radius(replace(pd, d=-pd.d), design.vehicle.mass, T) > 1.0


def test_simulated_pid_error_at_omega_is_the_linear_one():
    """A second, independent check: the nonlinear loop (ideal plant, level hover, sampled at
    1 kHz) against the linear |E/F(jΩ)|·F of the linear comparison: within 1 % on every axis
    with the command filter off. The linear axis omits that filter (150 rad/s): with it, x and
    y differ by ~6 % (the cascade), the attitude axes still by < 1 %."""
    design = paper_design()
    plain = replace(design, controller=replace(design.controller, attitude_reference="none"))
    for d, axes, tol in ((plain, AXES, 0.01), (design, ("phi", "theta", "psi"), 0.01),
                         (design, ("x", "y"), 0.1)):
        m = compute_metrics(simulate(d, _HOVER, "sampled", controller=flight_controller(d, "pid")))
        for dist in _DIST:
            if dist.axis not in axes:
                continue
            lin = next(r for r in linear_comparison(d, dist.axis, controllers=["pid"])
                       if r.name == "pid").gain * dist.amplitude
            assert m.axes[dist.axis].amplitudes[dist.omega] == pytest.approx(lin, rel=tol), dist.axis


def test_an_unstable_law_diverges_and_is_reported():
    design = paper_design()
    laws = _pd_laws(design)
    laws["phi"] = replace(laws["phi"], d=-laws["phi"].d)        # positive feedback on φ
    bad = baseline_controller(design, laws)
    with pytest.raises(SimulationError) as info:
        simulate(design, _HOVER, "sampled", controller=bad)
    assert 0.0 < info.value.time < _HOVER.duration
    with pytest.raises(Exception, match="sampled"):
        simulate(design, _HOVER, "continuous", controller=bad)


def test_the_comparison_reports_a_diverged_run_and_is_deterministic():
    """The paper's disturbed hover, cut short: on the rigid body the yaw disturbance (1 N·m)
    exceeds the rotors' authority and every controller stops; nothing raises; twice the same."""
    s = replace(get_scenario("paper-1-disturbed"), duration=17.0, metrics_window=(15.0, 16.0))
    design = paper_design()
    first = simulated_comparison(design, s, controllers=("pid", "pid-notch"))
    again = simulated_comparison(design, s, controllers=("pid", "pid-notch"))
    assert json.dumps(simulated_json(first), sort_keys=True) == json.dumps(simulated_json(again),
                                                                           sort_keys=True)
    assert [(r.controller, r.plant, r.completed) for r in first.runs if r.controller != "pid-notch"] == [
        ("vdva", "ideal", True), ("vdva-pd", "ideal", True), ("pid", "ideal", True),
        ("vdva", "rigid-body", False), ("vdva-pd", "rigid-body", False), ("pid", "rigid-body", False)]
    stopped = first.run("pid", "rigid-body")
    assert stopped.metrics is None and 16.0 < stopped.stop_time < 17.0 and stopped.error
    text = "\n".join(simulated_lines(first) + acceptance_lines(first))
    assert "diverged at" in text and "yaw authority" in text
    assert "| pid-notch | " in text and "linear loop unstable" not in text   # flown retuned: stable
    pid, vdva = first.run("pid", "ideal").amplitude("phi"), first.run("vdva", "ideal").amplitude("phi")
    assert first.against_vdva_db("pid", "ideal", "phi") == pytest.approx(20 * math.log10(pid / vdva))
    # where vdva wins, ties, loses against every baseline flown: one line per plant vdva completes
    standing = standing_lines(first)
    assert len(standing) == 1 and standing[0].startswith("- `ideal`: vdva ")
    db = first.against_vdva_db("pid", "ideal", "phi")
    word = "wins against" if db > 1.0 else "loses to" if db < -1.0 else "ties with"
    assert f"pid on φ ({db:.3g} dB)".replace("-", "−") in standing[0].split(word, 1)[1].split(";")[0]


def test_yaw_authority():
    design = paper_design()
    v = design.vehicle
    assert yaw_authority(design) == pytest.approx(v.drag_coefficient * v.mass * v.g)
    s = get_scenario("paper-1-disturbed")
    scaled = within_yaw_authority(design, s)
    yaw = [d.amplitude for d in scaled.disturbances if d.axis == "psi"]
    assert yaw == [pytest.approx(yaw_authority(design) / 3)]
    assert [d for d in scaled.disturbances if d.axis != "psi"] == [
        d for d in s.disturbances if d.axis != "psi"]
    assert within_yaw_authority(design, scaled) is None


def test_settling_times():
    """A Bézier step 0 → 2 m on [1, 2] s, an error decaying as 0.5 e^{−(t − 2)}: |e| ≤ 0.04 m
    (2 %) from t − 2 = ln 12.5; an axis that never leaves the band settles at 0."""
    s = Scenario(name="s", duration=10.0, references=(
        AxisReference("x", (Bezier(0.0, 2.0, 1.0, 2.0),)), AxisReference("z", (Bezier(0.0, 1.0, 1.0, 2.0),))),
        disturbances=(Disturbance("x", 1.0, 5.0, start=8.0),))
    t = np.arange(0.0, 10.0 + 1e-9, 1e-3)
    err = {"x": np.where(t >= 2.0, 0.5 * np.exp(-(t - 2.0)), 0.5), "z": np.zeros_like(t)}
    fake = SimpleNamespace(scenario=s, t=t, error=lambda a: err[a])
    got = settling_times(fake)
    assert got["x"] == pytest.approx(math.log(12.5), abs=2e-3) and got["z"] == 0.0
    err["x"] = np.full_like(t, 1.0)                        # never inside before the disturbance
    assert settling_times(fake)["x"] == math.inf


@pytest.mark.slow
def test_the_report_section(tmp_path):
    """``vdva build``'s section: the linear table with the fairness rule, the figure, the
    simulated comparison on both plants with the acceptance and its reasons (~20 s)."""
    design = paper_design()
    s = replace(get_scenario("paper-1-disturbed"), duration=17.0, metrics_window=(15.0, 16.0))
    lines, findings = baseline_section(design, s, tmp_path / "figures")
    text = "\n".join(lines)
    # vdva stops only where the 1 N·m yaw torque (from 16 s) exceeds what the rotors can answer:
    # an expected failure of the verdict, with that reason
    assert all(f.expected and "yaw authority" in f.expected and "rigid-body" in f.source
               for f in findings)
    assert (tmp_path / "figures" / "compare.png").read_bytes()[:4] == b"\x89PNG"
    assert "## vdva against the usual controllers" in text
    assert "Fairness rule: One rule for every controller, vdva included" in text
    for heading in ("### Where vdva wins, ties and loses", "### Linear, per axis",
                    "### Flight-stack notch banks, on the measurement", "| betaflight |",
                    "### Simulated: `paper-1-disturbed`", "Against every controller flown",
                    "Plant `ideal`", "Plant `rigid-body`", "(the acceptance of the first comparison",
                    "yaw torque disturbance scaled to 0.0513 N·m", "Tustin prewarped"):
        assert heading in text, heading
    assert "- `ideal`, pid: ≥ 40 dB on" in text and "yaw authority" in text
    assert "-yaw-" not in text and "-late" not in text     # only names `vdva simulate` runs
    assert baseline_section(design.without_absorbers(), s, tmp_path) == ([], [])   # nothing to compare at
    report = render_report(ReportInputs(design=design, proofs=prove_design(design),
                                        check=check_design(design), baseline_comparison=lines))
    assert "## vdva against the usual controllers" in report



def test_step_operations_fold_the_numbers():
    """With the numbers folded in, the zero padding costs (almost) nothing: the PID (2 states per
    axis) is cheaper than the PID + notch (4), both far below the padded step's own count."""
    design = paper_design()
    pid, notch = (flight_controller(design, n) for n in ("pid", "pid-notch"))
    assert step_operations(pid) < step_operations(notch) < pid.step.n_instructions() / 2
    assert step_operations(discrete_controller(design)) > 0


def test_a_moving_disturbance_is_not_blamed_on_the_transient():
    """On a moving-frequency scenario the shortfall's reason is the moving frequency, not
    vdva's slow absorber transient (which the fixed-frequency reason computes)."""
    moving = get_scenario("paper-1-moving")
    fixed = get_scenario("paper-1-disturbed")
    for scenario, phrase in ((moving, "frequency moves away"), (fixed, "slowest pole")):
        c = SimpleNamespace(slowest_pole={"x": -0.168}, scenario=scenario)
        assert phrase in _transient_reason(c, "x", scenario.window()[0], 20.0)
