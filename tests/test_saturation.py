"""The controller's stated limits hold in every mode: what reaches the plant is saturated.

The continuous law is the discrete step's frame around Eq. 14's continuous PD + absorbers
(:mod:`vdva_design.model.continuous_law`), so both modes apply the same tilt limit, measured
tilt guard, thrust range [0, max_thrust], torque limits and vertical-force floor.

Tolerances (stated once, used below):

* The continuous law within every limit vs Eqs. 13–16 of the SymPy model (unlimited):
  1e-14 of each vector's largest entry (the same expressions, each limit passing its value
  through: equal but for the order CasADi evaluates them in, ≤ 5e-16 seen); beyond the
  torque limit: the model's torques clipped, to the same tolerance.
* The recorded inputs vs the stated limits: |τ_i| ≤ max_torque_i and 0 ≤ u ≤ max_thrust,
  exactly (the saturation is a min/max; ``trajectory.csv`` has 10 significant digits).
* Continuous vs sampled mode (1 kHz) on paper-2.1 to 10.5 s, whose Lissajous start at 9.42 s
  asks for 46 N·m against 5 N·m: both limit the torque over the same 0.1 s (the first
  limited step within 2 ms, the last within 30 ms: 1 and 20 ms measured, the hold's lag
  moving the release; limited steps within 30 %: 97 and 115), pose within 0.05 m / rad
  (0.030 measured; 0.11 with the unlimited continuous law). Slow, in
  tests/test_simulate.py's ``test_sampled_gap_shrinks_with_the_period``: the gap is O(T),
  5–20× smaller at 10 kHz and ≤ 5e-3 there (12.8×, 2.3e-3 measured; the unlimited law's
  does not shrink: 0.109 → 0.107 rad).
"""

import csv
import json

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.design import paper_design
from vdva_design.model.casadi_bridge import to_casadi
from vdva_design.model.continuous_law import continuous_law_function
from vdva_design.model.equations import build_controller
from vdva_design.model.numbers import design_substitutions
from vdva_design.model.status_word import LIMIT_BITS
from vdva_design.pipeline.scenario_run import run_scenario, write_run
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.metrics import LIMITS_APPLIED, compute_metrics
from vdva_design.sim.simulate import SIMULATION_MODES, scenario_design, simulate
from vdva_design.tuning.resolve import resolve_scenario

TORQUE_BIT = 1 << LIMIT_BITS["torque"]


def _unlimited_law(design):
    """(y, r, xi) → (out, xi_dot) of Eqs. 13–16 as the SymPy model states them, no limit."""
    model = build_controller(design.absorber_counts())
    Y, R = ca.SX.sym("y", 12), ca.SX.sym("r", 12)
    XI = ca.SX.sym("xi", len(model.xi))
    mapping = dict(design_substitutions(model, design))
    mapping.update({s: Y[i] for i, s in enumerate(model.y)})
    mapping.update({s: R[i] for i, s in enumerate(model.r)})
    mapping.update({s: XI[i] for i, s in enumerate(model.xi)})
    memo: dict = {}
    out = ca.vertcat(*[to_casadi(sp.sympify(e), mapping, _memo=memo) for e in model.outputs])
    xi_dot = ca.vertcat(*[to_casadi(sp.sympify(e), mapping, _memo=memo) for e in model.xi_dot])
    return ca.Function("unlimited", [Y, R, XI], [out, xi_dot])


def _close(got, want):
    """Equal to 1e-14 of the vector's largest entry (see the module's tolerances)."""
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-14 * np.abs(want).max())


def test_continuous_law_is_eqs_13_16_within_the_limits_and_clips_beyond():
    d = paper_design()
    law, raw = continuous_law_function(d), _unlimited_law(d)
    lim = np.array(d.controller.max_torque)
    rng = np.random.default_rng(11)
    seen = {"within": 0, "torque": 0}
    for scale in [5e-4] * 20 + [5e-3] * 20:      # the paper's β0_φ = 900 N·m/rad
        y, r = rng.normal(size=12) * scale, rng.normal(size=12) * scale
        xi = rng.normal(size=law.size1_in(2)) * scale / 4
        out, xi_dot, flags = (np.asarray(v).ravel() for v in law(y, r, xi))
        out_raw, xi_dot_raw = (np.asarray(v).ravel() for v in raw(y, r, xi))
        if flags[0] == 0:
            seen["within"] += 1
            _close(out, out_raw)
            _close(xi_dot, xi_dot_raw)
        elif flags[0] == TORQUE_BIT:      # only the torques limited: the model's, clipped
            seen["torque"] += 1
            _close(out, np.r_[out_raw[0], np.clip(out_raw[1:], -lim, lim)])
            _close(xi_dot, xi_dot_raw)
            assert np.abs(out_raw[1:]).max() > lim.max()
    assert seen["within"] >= 10 and seen["torque"] >= 3, seen


def test_every_mode_applies_every_limit():
    assert all(LIMITS_APPLIED[m] == tuple(LIMIT_BITS) for m in SIMULATION_MODES)


def test_a_limit_met_only_inside_an_rk4_step_is_reported():
    """paper-1's ψ̇* jump at 6π s: the torque limit acts at the step's later RK4 stages only
    (the recorded inputs, the law at each step's start, stay below it)."""
    s = get_scenario("paper-1", duration=19.0)
    res = simulate(scenario_design(s), s)
    lim = res.design.controller.max_torque
    assert np.all(np.abs(res.inputs[:, 1:]) <= lim)
    flagged = np.flatnonzero(res.status)
    assert flagged.size and np.all(res.status[flagged] == TORQUE_BIT)
    assert 6 * np.pi - 0.01 < res.t[flagged[0]] < 6 * np.pi
    assert compute_metrics(res).limits["reached"] == ["torque"]


def _check_trajectory_within_limits(out, design) -> dict:
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    u = np.array([float(r["u"]) for r in rows])
    tau = np.array([[float(r[k]) for k in ("tau_phi", "tau_theta", "tau_psi")] for r in rows])
    c = design.controller
    assert np.all(np.abs(tau) <= np.array(c.max_torque))
    assert np.all((u >= 0.0) & (u <= c.max_thrust))
    assert np.abs(tau).max() == max(c.max_torque)          # the limit is met, not avoided
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["mode"] == "continuous"
    lim = metrics["limits"]
    assert lim["applied"] == list(LIMIT_BITS) and lim["not_applied"] == []
    assert lim["max_torque_Nm"] == list(c.max_torque) and lim["thrust_N"] == [0.0, c.max_thrust]
    assert "torque" in lim["reached"] and "torque saturated" in metrics["controller_status"]
    assert metrics["peak_inputs"]["tau_theta_Nm"] <= c.max_torque[1]
    return metrics


def test_paper_2_4_continuous_stays_within_the_stated_limits_short(tmp_path):
    """Its first 2 s through the library's one run and writer (what the CLI calls)."""
    s = get_scenario("paper-2.4", duration=2.0)
    outcome = run_scenario(resolve_scenario(s), s, baseline=False, failures=[])
    write_run(outcome, tmp_path)
    _check_trajectory_within_limits(tmp_path, outcome.result.design)


@pytest.mark.slow
def test_paper_2_4_continuous_stays_within_the_stated_limits(tmp_path):
    """The whole run by the CLI, with its baseline (the unlimited law asked for |τ_θ| =
    1,947 N·m)."""
    out = tmp_path / "p24"
    res = CliRunner().invoke(main, ["simulate", "--scenario", "paper-2.4", "--no-plots",
                                    "--out", str(out)])
    assert res.exit_code in (0, 1) and "wrote" in res.output, res.output   # paper-2 fails a check
    metrics = _check_trajectory_within_limits(out, scenario_design(get_scenario("paper-2.4")))
    assert metrics["baseline"] is not None and metrics["limits"]["fraction"]["torque"] > 0.5


def _torque_limited_span(res) -> tuple[float, float]:
    t = res.t[(res.status & TORQUE_BIT) != 0]
    return float(t[0]), float(t[-1])


def test_continuous_and_sampled_limit_alike_on_a_run_that_saturates():
    s = get_scenario("paper-2.1", duration=10.5)
    d = scenario_design(s)
    cont, samp = simulate(d, s), simulate(d, s, "sampled")
    lim = np.array(d.controller.max_torque)
    for res in (cont, samp):
        assert np.all(np.abs(res.inputs[:, 1:]) <= lim)
        assert np.abs(res.inputs[:, 1:]).max() == lim.max()
    (c0, c1), (s0, s1) = _torque_limited_span(cont), _torque_limited_span(samp)
    assert 9.4 < c0 < 9.5 and abs(c0 - s0) <= 2e-3 and abs(c1 - s1) <= 3e-2
    n_cont, n_samp = (int(((r.status & TORQUE_BIT) != 0).sum()) for r in (cont, samp))
    assert abs(n_cont - n_samp) <= 0.3 * n_cont, (n_cont, n_samp)
    assert np.abs(cont.pose - samp.pose).max() <= 0.05
