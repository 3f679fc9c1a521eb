"""Tuning: paper gains, the reachable set, pole placement, the optimiser and its ceiling."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import differential_evolution

from vdva_design.analysis.checks import check_design
from vdva_design.analysis.peak_effort import peak_effort
from vdva_design.design import AXES, Absorber, AxisLoop, ConfigError, ControllerSettings, paper_design
from vdva_design.model.axis_loop import numeric_polynomial
from vdva_design.model.coefficient_map import coefficient_map
from vdva_design.proofs.decay_ceiling import prove_decay_ceiling
from vdva_design.tuning.cascade import DECAY_KEPT_MIN
from vdva_design.tuning.options import AxisBounds, default_bounds, spec_poles, tuning_options
from vdva_design.tuning.tune import tune

PAPER = paper_design()


def _with(design, **axes):
    return design.with_axes({**design.axes, **axes})


# --------------------------------------------------------------------------- paper

def test_paper_method_reproduces_eq22_and_section4():
    res = tune(PAPER, "paper")
    natural = {"x": (5, 0.1), "y": (5, 0.1), "z": (10, 0.5), "phi": (30, 0.1),
               "theta": (50, 0.1), "psi": (40, 0.5)}
    omega = {"x": 5, "y": 5, "z": 20, "phi": 100, "theta": 80, "psi": 30}
    for axis in AXES:
        loop = res.design.axes[axis]
        w_n, zeta = natural[axis]
        M = PAPER.vehicle.axis_inertia(axis)
        assert loop.beta0 == w_n**2 and loop.beta1 == pytest.approx(2 * zeta * w_n, abs=0)
        (ab,) = loop.absorbers
        assert ab.omega == omega[axis] and ab.mass == M / 2
        assert ab.stiffness == pytest.approx(M / 2 * omega[axis] ** 2, rel=1e-15)
    assert res.design == PAPER.with_axes(PAPER.axes, tuning="paper")
    # a config's own absorber masses are kept: "paper" chooses nothing
    own = PAPER.with_axes({**PAPER.axes, "x": replace(PAPER.axes["x"], absorbers=(
        replace(PAPER.axes["x"].absorbers[0], mass=0.6),))})
    assert tune(own, "paper").design.axes["x"].absorbers[0].mass == 0.6


# --------------------------------------------------------------------------- reachable set

@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_coefficient_map_equals_model_polynomial(n):
    rng = np.random.default_rng(n)
    omegas = [3.0, 7.0, 11.0][:n]
    loop = AxisLoop(beta0=float(rng.uniform(1, 50)), beta1=float(rng.uniform(0.1, 5)),
                    absorbers=tuple(Absorber(w, float(rng.uniform(0.1, 2))) for w in omegas))
    design = _with(PAPER, theta=loop)
    cmap = coefficient_map(design, "theta")
    np.testing.assert_allclose(cmap.polynomial(cmap.theta_of(loop)),
                               numeric_polynomial(design, "theta"), rtol=1e-12)


def test_reachable_set_is_odd_part_multiple_of_sQ():
    cmap = coefficient_map(PAPER, "x")           # Ω = 5
    # (s + 5)⁴ has a1 = 500 = Ω²·a3 = 25·20: reachable
    assert cmap.odd_defect(np.poly([-5.0] * 4)[1:]) < 1e-15
    # (s + 1)(s + 2)(s + 3)(s + 4): a3 = 10, a1 = 50 ≠ 250: not reachable
    assert cmap.odd_defect(np.poly([-1.0, -2.0, -3.0, -4.0])[1:]) > 1e-2
    assert cmap.is_reachable(np.poly([-5.0] * 4)[1:])
    assert not cmap.is_reachable(np.poly([-1.0, -2.0, -3.0, -4.0])[1:])
    # structurally reachable but not by positive gains: (s² + 2s + 9)(s² + b2 s + 16) needs
    # 2(16 − 25) + b2(9 − 25) = 0 → b2 = −9/8; then k_a/M = a2 − a0/Ω² − Ω² = −8.01 < 0
    c = np.convolve([1, 2, 9], [1, -9 / 8, 16])[1:]
    assert cmap.odd_defect(c) < 1e-14 and not cmap.is_reachable(c)
    # N = 2: odd part must be a3·s·(s² + Ω1²)(s² + Ω2²)
    two = coefficient_map(_with(PAPER, x=AxisLoop(1.0, 1.0, (Absorber(5, 1), Absorber(9, 1)))),
                          "x")
    rng = np.random.default_rng(3)
    theta = rng.uniform(0.5, 20, size=4)
    c = two.polynomial(theta)
    odd = c[1::2]                                 # coefficients of s⁵, s³, s¹
    np.testing.assert_allclose(odd, odd[0] * np.array([1.0, 25 + 81, 25 * 81]), rtol=1e-13)
    assert two.odd_defect(c[1:]) < 1e-14


def test_ceiling_proof_holds_on_every_axis():
    for axis in AXES:
        proof = prove_decay_ceiling(axis)
        assert proof.holds, proof.to_markdown()
        assert len(proof.steps) == 6
    assert "b_{1} d_{2} + b_{2} d_{1}" in prove_decay_ceiling("x").to_markdown()


# --------------------------------------------------------------------------- place

def test_place_reachable_poles_exactly():
    # Any pair of factors with b1(c2 − Ω²) + b2(c1 − Ω²) = 0 is reachable; Ω = 5:
    # (s² + 2 s + 9)(s² + b2 s + 36) with 2·(36 − 25) + b2·(9 − 25) = 0 → b2 = 11/8
    poles = np.concatenate([np.roots([1, 2, 9]), np.roots([1, 11 / 8, 36])])
    res = tune(PAPER, "place", poles={"x": poles})
    x = res.axes["x"]
    assert x.reachable and x.residual < 1e-12
    got = np.sort_complex(np.roots(numeric_polynomial(res.design, "x")))
    np.testing.assert_allclose(got, np.sort_complex(poles), atol=1e-9)
    assert "placed exactly" in x.note


def test_place_unreachable_returns_nearest_feasible_with_residual():
    poles = [-1.0, -2.0, -3.0, -4.0]
    res = tune(PAPER, "place", poles={"x": poles})
    x = res.axes["x"]
    assert x.reachable is False and x.residual > 1e-3 and x.pole_residual > 1e-3
    assert "not reachable" in x.note and "nearest feasible" in x.note
    assert all(v > 0 for v in (x.loop.beta0, x.loop.beta1, x.loop.absorbers[0].mass))
    # nearer than the least-squares start and still stable
    assert x.decay_rate > 0
    # the structure holds for what was returned
    cmap = coefficient_map(res.design, "x")
    assert cmap.odd_defect(cmap.coefficients(cmap.theta_of(x.loop))) < 1e-14


def test_place_spec_at_omega_is_the_ceiling_design():
    res = tune(PAPER, "place")                     # default spec (Ω, ζ = 1)
    for axis in AXES:
        M = PAPER.vehicle.axis_inertia(axis)
        w = PAPER.axes[axis].absorbers[0].omega
        loop = res.design.axes[axis]
        assert loop.beta0 == pytest.approx(M * w**2, rel=1e-12)
        assert loop.beta1 == pytest.approx(4 * M * w, rel=1e-12)
        assert loop.absorbers[0].mass == pytest.approx(4 * M, rel=1e-12)
        assert res.axes[axis].reachable
    off = tune(PAPER, "place", spec={"z": (10.0, 0.7)})
    z = off.axes["z"]
    assert z.reachable is False and z.residual > 0
    # nearest feasible, not degenerate: the absorber stays connected, and no reachable design
    # is nearer than the requested damping at ω_n = Ω (a repeated pair −14 ± 14.28j, RMS
    # distance 10 1/s, reachable for N = 1); a property, not one optimiser's path
    assert z.pole_residual == pytest.approx(10.0, rel=1e-6) and z.loop.absorbers[0].mass > 0.1
    assert z.decay_rate >= 3.5
    assert check_design(off.design).passed
    assert len(spec_poles(10.0, 0.7, 2, separation=3.0)) == 6


# --------------------------------------------------------------------------- optimal

def test_optimal_reaches_the_ceiling_when_bounds_allow():
    res = tune(PAPER, "optimal")
    paper = tune(PAPER, "paper")
    for axis in AXES:
        t = res.axes[axis]
        assert t.certified and not t.binding
        assert t.decay_rate == pytest.approx(t.ceiling, rel=1e-2)
    assert min(res.axes["x"].decay_rate, res.axes["y"].decay_rate) >= 1.7
    assert paper.axes["x"].decay_rate == pytest.approx(0.1677, abs=1e-4)
    assert res.axes["psi"].decay_rate >= 10 * paper.axes["psi"].decay_rate
    assert check_design(res.design).passed
    # the defaults: only a β1 ceiling, M·2π·rate/10
    assert default_bounds(PAPER, "x") == AxisBounds(beta1_max=0.98 * 2 * math.pi * 100)


def test_optimal_effort_cost_in_disturbed_hover():
    opt = tune(PAPER, "optimal").design
    effort = {a: (peak_effort(PAPER, a), peak_effort(opt, a)) for a in AXES}
    assert effort["x"][0] == pytest.approx(1.782, abs=2e-3)     # paper: 1.78 N for a 1 N force
    assert effort["x"][1] == pytest.approx(1.072, abs=2e-3)     # ceiling design: 1.07 N
    for a in AXES:                                               # never below the amplitude
        amp = {"phi": 0.3, "theta": 0.3}.get(a, 1.0)
        assert effort[a][1] >= amp * (1 - 1e-3)


def _de_optimum(M, w, beta0_min, beta1_max):
    """Independent global optimum by differential evolution (N = 1)."""
    def negdecay(x):
        b0, b1, k = np.exp(x) / M
        return float(np.max(np.roots([1, b1, b0 + w * w + k, b1 * w * w, b0 * w * w]).real))

    bnds = [(math.log(beta0_min), math.log(beta0_min) + 8), (math.log(1e-3), math.log(beta1_max)),
            (math.log(M * w * w * 1e-3), math.log(M * w * w * 1e3))]
    return -differential_evolution(negdecay, bnds, seed=1, tol=1e-10, maxiter=200).fun


@pytest.mark.slow        # about 10 s of SLSQP and differential evolution
def test_optimal_with_binding_bounds():
    res = tune(PAPER, "optimal", bounds={"psi": {"beta0_min": 1600.0, "beta1_max": 100.0}},
               starts=4)
    psi = res.axes["psi"]
    # β1 ≤ 100 is looser than the default (15.6): the sampled loop binds first, keeping
    # DECAY_KEPT_MIN of the continuous decay rate (ρ = exp(−α/4·T))
    assert set(psi.binding) == {"beta0_min", "sampled_stability"} and not psi.certified
    assert psi.decay_rate == pytest.approx(3.491, abs=2e-3)
    assert psi.decay_rate >= 10 * tune(PAPER, "paper").axes["psi"].decay_rate
    assert res.axes["x"].certified                    # other axes untouched by psi's bounds
    check = check_design(res.design)
    kept = -math.log(check.axes["psi"].sampled_radius) * PAPER.controller.rate
    assert check.passed and kept == pytest.approx(DECAY_KEPT_MIN * psi.decay_rate, rel=1e-3)
    assert res.failures() == []


def test_optimal_keeping_the_papers_stiffness():
    floors = {a: {"beta0_min": PAPER.axes[a].beta0} for a in AXES}
    res = tune(PAPER, "optimal", bounds=floors, starts=4)
    decay = {a: t.decay_rate for a, t in res.axes.items()}
    assert decay["x"] == pytest.approx(4.2625, abs=1e-3) and decay["x"] >= 1.7
    assert res.axes["z"].certified                   # 392 N/m ≥ 100 N/m: the floor is slack
    assert decay["psi"] >= 10 * tune(PAPER, "paper").axes["psi"].decay_rate
    for a in ("phi", "theta", "psi"):
        assert set(res.axes[a].binding) == {"beta0_min", "beta1_max"}
    assert check_design(res.design).passed


@pytest.mark.slow
def test_optimal_at_a_slow_controller_rate():
    slow = replace(PAPER, controller=ControllerSettings(rate=40.0, filter_omega=100.0))
    res = tune(slow, "optimal", starts=2)
    assert res.axes["x"].certified                         # Ω = 5 rad/s: ΩT = 0.125, fine
    psi = res.axes["psi"]                                  # Ω = 30 rad/s, ΩT = 0.75 rad
    # β1/J = 2(a1 + a2) for the two factors, so α ≤ min a_i ≤ β1_max/(4J): the optimum is
    # at that bound unless the sampled loop (ρ ≤ 0.999) binds first — either is a valid
    # answer, and which one a given optimiser path hits is not the property under test
    bound = psi.bounds.beta1_max / (4 * slow.vehicle.inertia[2])
    assert psi.decay_rate <= bound * (1 + 1e-9) and psi.decay_rate < 30.0
    assert psi.decay_rate >= 0.99 * bound or "sampled_stability" in psi.binding
    assert set(psi.binding) & {"beta1_max", "sampled_stability"}
    check = check_design(res.design)
    assert check.axes["psi"].sampled_stable and check.axes["x"].sampled_stable
    # Ω = 100 rad/s at 40 Hz (ΩT = 2.5 rad): nothing stable found, and the note says so
    phi = res.axes["phi"]
    assert "sampled_stability" in phi.violated and "FAILS sampled_stability" in phi.note
    assert "sampled at 40 Hz" in phi.failure and phi.failure.endswith("binding: sampled_stability")
    assert not check.axes["phi"].sampled_stable and not check.passed


@pytest.mark.slow
def test_optimal_with_binding_bounds_matches_independent_search():
    bounds = {"psi": {"beta0_min": 1600.0, "beta1_max": 15.0}, "x": {"beta0_min": 25.0}}
    res = tune(PAPER, "optimal", bounds=bounds, starts=8)
    psi, x = res.axes["psi"], res.axes["x"]
    assert set(psi.binding) == {"beta0_min", "beta1_max"} and not psi.certified
    assert psi.loop.beta0 >= 1600.0 * (1 - 1e-12) and psi.loop.beta1 <= 15.0 * (1 + 1e-12)
    assert x.binding == ("beta0_min",)
    ref_psi = _de_optimum(0.024752, 30.0, 1600.0, 15.0)
    ref_x = _de_optimum(0.98, 5.0, 25.0, 0.98 * 2 * math.pi * 100)
    assert psi.decay_rate >= ref_psi * (1 - 1e-3)
    assert x.decay_rate >= ref_x * (1 - 1e-3)
    assert psi.decay_rate == pytest.approx(1.058, abs=1e-3)
    assert x.decay_rate == pytest.approx(4.2625, abs=1e-3)
    assert "% of the ceiling" in x.note
    assert tune(PAPER, "optimal", bounds=bounds, starts=8).design == res.design   # seeded


@pytest.mark.slow
def test_optimal_damping_and_effort_bounds():
    res = tune(PAPER, "optimal", bounds={"z": {"effort_max": 1.05}, "x": {"damping_min": 0.5}},
               starts=4)
    z = res.axes["z"]
    assert "effort_max" in z.binding and z.effort <= 1.05 * (1 + 2e-3)
    assert z.decay_rate == pytest.approx(12.22, abs=0.05)    # the ceiling design costs 1.113 N
    assert res.axes["x"].certified           # ζ = 1 at the ceiling: the floor does not bind


def test_optimal_two_absorbers_reach_the_proved_ceiling():
    two = _with(PAPER, x=AxisLoop(25.0, 1.0, (Absorber(5.0, 0.49), Absorber(8.0, 0.49))))
    res = tune(two, "optimal", starts=4)
    x = res.axes["x"]
    # Ω2/Ω1 = 1.6 ≤ 3: the ceiling √3(Ω2 − Ω1)/2, reached by the triple pole pair (ceiling2)
    assert x.ceiling == pytest.approx(math.sqrt(3) / 2 * 3.0, rel=1e-12) and x.certified
    assert x.decay_rate == pytest.approx(x.ceiling, rel=1e-2)
    paper_decay = check_design(two).axes["x"].decay_rate
    assert x.decay_rate > 10 * paper_decay
    assert check_design(res.design).passed
    # with β1 capped below the ceiling design's, the global search answers, under the ceiling
    capped = tune(two, "optimal", bounds={"x": {"beta1_max": 0.5 * x.loop.beta1}}, starts=4)
    cx = capped.axes["x"]
    assert "beta1_max" in cx.binding and not cx.certified and cx.starts >= 4
    assert 0.3 * x.ceiling < cx.decay_rate <= x.ceiling * (1 + 1e-9)
    again = tune(two, "optimal", bounds={"x": {"beta1_max": 0.5 * x.loop.beta1}}, starts=4,
                 seed=5).axes["x"]
    assert again.decay_rate == pytest.approx(cx.decay_rate, rel=1e-3)   # a global answer
    # better than the best of 2000 seeded random gain sets
    rng = np.random.default_rng(7)
    cmap = coefficient_map(two, "x")
    samples = np.exp(rng.uniform(np.log([1, 0.1, 1, 1]), np.log([500, 100, 500, 500]),
                                 size=(2000, 4)))
    best_random = max(-np.max(cmap.poles(t).real) for t in samples)
    assert x.decay_rate >= best_random


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize(("kwargs", "field"), [
    ({"method": "fastest"}, "method"),
    ({"method": "optimal", "bounds": {"beta1_max": 0.0}}, "tuning.bounds.beta1_max"),
    ({"method": "optimal", "bounds": {"psi": {"beta0_min": -1.0}}}, "tuning.bounds.psi.beta0_min"),
    ({"method": "optimal", "bounds": {"beta2_max": 1.0}}, "tuning.bounds.beta2_max"),
    ({"method": "optimal", "bounds": {"x": {"damping_min": 1.5}}}, "tuning.bounds.x.damping_min"),
    ({"method": "place", "poles": {"x": [-1, -2, 3, -4]}}, "tuning.place.x.poles[2]"),
    ({"method": "place", "poles": {"x": [-1, -2, -3]}}, "tuning.place.x.poles"),
    ({"method": "place", "poles": {"x": [-1, -2, -3 + 1j, -3 + 2j]}}, "tuning.place.x.poles"),
    ({"method": "place", "poles": {"x": [-1, -2, -3, -5000]}}, "tuning.place.x.poles[3]"),
    ({"method": "place", "spec": {"z": (5000.0, 1.0)}}, "tuning.place.z.omega_n"),
    ({"method": "place", "spec": {"q": (5.0, 1.0)}}, "tuning.place.q"),
])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ConfigError) as err:
        tune(PAPER, **kwargs)
    assert err.value.field == field


def test_tuning_table_parsing():
    table = {"method": "place", "seed": 3,
             "place": {"x": {"poles": [[-4, 0], [-5, 0], [-6, 1], [-6, -1]]},
                       "z": {"omega_n": 20.0, "zeta": 1.0}},
             "bounds": {"beta1_max": 50.0, "psi": {"beta0_min": 1600.0}}}
    opts = tuning_options(table)
    assert opts["method"] == "place" and opts["seed"] == 3
    assert opts["poles"]["x"][2] == complex(-6, 1)
    assert opts["spec"]["z"] == (20.0, 1.0, 1.0)
    res = tune(PAPER, **opts)
    assert res.axes["z"].reachable and res.axes["x"].requested[2] == complex(-6, 1)
    for bad, field in [({"metod": "x"}, "tuning.metod"),
                       ({"place": {"x": {"poles": [], "zeta": 1}}}, "tuning.place.x"),
                       ({"place": {"x": {"omega_n": 3.0}}}, "tuning.place.x.zeta"),
                       ({"place": {"x": {"poles": [["a", 0]]}}}, "tuning.place.x.poles[0]")]:
        with pytest.raises(ConfigError) as err:
            tuning_options(bad)
        assert err.value.field == field


@pytest.mark.parametrize("method", ["optimal", "place"])
def test_a_tuned_design_tolerates_the_stated_motor_lag(method):
    """0.5 kg vehicle, τ_m = 20 ms: the ceiling designs do not tolerate it (φ at Ω = 60 rad/s:
    ≈ 9.8 ms); the tuner holds 1.3 τ_m and the check passes."""
    from vdva_design.analysis.robustness import axis_robustness
    from vdva_design.config import design_from_dict

    d = design_from_dict({"vehicle": {"mass": 0.5, "inertia": [2.3e-3, 2.3e-3, 4.0e-3],
                                      "arm_length": 0.17, "motor_time_constant": 0.02},
                          "controller": {"max_thrust": 12.0, "max_torque": [0.5, 0.5, 0.2]},
                          "tuning": {"method": method},
                          "axes": {"x": {"absorbers": [{"omega": 5.0}]},
                                   "y": {"absorbers": []}, "z": {"absorbers": []},
                                   "phi": {"absorbers": [{"omega": 60.0}]},
                                   "theta": {"absorbers": []}, "psi": {"absorbers": []}}})
    res = tune(d, method)
    chk = check_design(res.design)
    for axis in AXES:                   # each loop alone, as the tuner holds it
        r = axis_robustness(res.design, axis)
        alone = min(r.tau_max, r.tau_max_sampled)
        assert alone >= 1.25 * 0.02, (axis, alone)
    assert "motor_lag" in res.axes["phi"].binding            # the lag shaped φ
    # the tuner never calls a design passing that the check fails (the check may hold
    # more than each axis alone: the vehicle's hover loop)
    failing = {line.split(":")[0] for line in chk.failures()}
    assert failing <= {line.split(":")[0] for line in res.failures()}, (chk.failures(),
                                                                       res.failures())
    assert bool(res.failures()) or chk.passed
    ideal = tune(replace(d, vehicle=replace(d.vehicle, motor_time_constant=0.0)), method)
    assert not axis_robustness(ideal.design, "phi").covers(0.02)


@pytest.mark.slow        # about 15 s: the tuner exhausts every start before it says so
def test_an_infeasible_motor_lag_is_said_and_fails_the_check():
    """A 1 s motor (the largest accepted) on the paper's vehicle: no loop tolerates it."""
    from vdva_design.config import design_from_dict

    d = design_from_dict({"vehicle": {"motor_time_constant": 1.0}, "tuning": {"method": "optimal"},
                          "axes": {"phi": {"absorbers": [{"omega": 100.0}]}}})
    res = tune(d, "optimal", starts=2)
    assert "motor_lag" in res.axes["phi"].binding
    assert "no design found that tolerates the motor time constant" in res.axes["phi"].note
    assert not check_design(res.design).passed
    (line,) = [f for f in res.failures() if f.startswith("phi: ")]
    assert line.endswith("motor_lag") and "τ_m = 1e+03 ms" in line and "FAILS" in res.axes["phi"].note
