"""Absorbers tuned by their own SOGI-FLL (issue 13, ``source = "estimate"``): the law's estimator
is the standalone one, the config, the C, and the closed loop's lock and hold."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from codegen_support import (
    CARRIED_RTOL,
    TOL,
    envelope_inputs,
    float_input_sensitivity,
    require_tool,
)

from vdva_design.analysis.checks import check_design
from vdva_design.codegen.ctypes_step import CompiledStep, build_shared, make
from vdva_design.codegen.firmware import (
    compare_outputs,
    host_outputs,
    output_full_scale,
    run_pil,
    write_firmware,
)
from vdva_design.codegen.generate import generate, write_code
from vdva_design.config import design_from_dict, design_to_dict
from vdva_design.design import AXES, ConfigError, EstimatorSettings, paper_design
from vdva_design.model.discrete_controller import discrete_controller, state_names
from vdva_design.model.estimating_absorbers import (
    estimator_cases,
    estimator_numbers,
    estimator_parameter_names,
    estimator_update,
)
from vdva_design.model.estimator_defaults import absorber_estimator
from vdva_design.model.frequency_estimator import ESTIMATOR_STATE, estimate
from vdva_design.model.rotors import embedded_parameters
from vdva_design.model.status_word import HELD_STATUS_BIT, UNLOCKED_STATUS_BIT
from vdva_design.report.moving_section import HOLD_DRIFT, LOCK_TIME_BOUND, moving_section
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Disturbance, Scenario
from vdva_design.sim.estimator_lock import LockRun, estimator_lock_runs
from vdva_design.sim.moving_metrics import BELOW_DB, moving_metrics
from vdva_design.sim.pil_recording import record_pil_vectors
from vdva_design.sim.simulate import simulate
from vdva_design.tuning.tune import tune
from vdva_design.validation import validate_design

N = 10_000
T = 1e-3


def estimated(design, span=0.3, axes=AXES, law="constant-ma", **settings):
    """``design`` with the absorbers of ``axes`` estimated over Ω(1 ± span), stiffness ``law``."""
    est = EstimatorSettings(**settings) if settings else None
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(
        replace(ab, source="estimate", omega_min=(1 - span) * ab.omega,
                omega_max=(1 + span) * ab.omega, estimator=est, stiffness_law=law)
        for ab in design.axes[a].absorbers)) if a in axes else design.axes[a] for a in AXES})


def _update_function(ab):
    """The law's estimator of absorber ``ab`` (axis z, k 0), built as the controller step builds
    it, on the step's parameter names and values: a function (state, v) → its outputs."""
    names = ["omega_z_0", *estimator_parameter_names("z", 0), "period"]
    values = [ab.omega, *estimator_numbers(ab, T), T]
    par = {n: ca.SX.sym(n) for n in names}
    S, V = ca.SX.sym("s", len(ESTIMATOR_STATE)), ca.SX.sym("v")
    omega, nxt, held, unlocked = estimator_update(par, "z", 0, [S[i] for i in range(S.numel())], V)
    fn = ca.Function("est", [S, V, ca.vertcat(*par.values())],
                     [omega, ca.vertcat(*nxt), held, unlocked])
    return lambda state, v: fn(state, v, values)


def test_the_reference_is_the_laws_estimator_over_a_ramped_tone():
    """The standalone reference (:func:`estimate`) and the controller step's estimator, stepped
    one sample at a time, give the same trajectory to 1e-12 (one function, evaluated twice),
    with the same hold and lock decisions, over a tone ramped ±20 %/s with noise, a loss and
    its return (every branch: lock, freeze, hold, resume)."""
    ab = estimated(paper_design(), axes=("z",)).axes["z"].absorbers[0]
    t = np.arange(0.0, 8.0, T)
    w = ab.omega * (1.0 + 0.2 * np.clip(t - 1.0, 0.0, 1.5))          # 20 %/s up to +30 %
    rng = np.random.default_rng(7)
    sig = np.sin(np.cumsum(w) * T) + 0.02 * rng.standard_normal(t.size)
    sig = np.where((t > 5.0) & (t < 6.0), 0.0, sig)
    # the law's estimator low-passes the observer's raw force first (obsalpha, its state the
    # estimator's last input): the reference runs on that low-passed force, computed alike
    alpha = estimator_numbers(ab, T)[estimator_parameter_names("z", 0).index("obsalpha_z_0")]
    seen, last = np.empty_like(sig), 0.0
    for i, v in enumerate(sig):
        seen[i] = last = last + alpha * (v - last)
    run = estimate(absorber_estimator(ab, T), seen, omega0=ab.omega)
    step = _update_function(ab)
    state = np.zeros(len(ESTIMATOR_STATE))
    for i, v in enumerate(sig):
        omega, nxt, held, unlocked = (np.array(x).ravel() for x in step(state, v))
        assert i == 0 or abs(omega[0] - run.omega[i - 1]) <= 1e-12 * omega[0]
        assert np.allclose(nxt, run.state[i], rtol=1e-12, atol=1e-12)
        assert bool(held[0]) == run.holding[i] and bool(unlocked[0]) == (not run.locked[i])
        state = nxt
    assert run.locked.sum() > 2000 and run.holding[(t > 5.5) & (t < 6.0)].all()
    assert (np.diff(run.state[:, ESTIMATOR_STATE.index("fllfrozen")]) > 0).any()     # froze
    assert abs(run.omega[t < 5.0][-1] - w[-1]) < 0.01 * w[-1]                        # followed


def test_the_config_round_trips_and_names_bad_fields():
    d = estimated(paper_design(), axes=("z",), gain=5.0, loss_ratio=0.1)
    again = design_from_dict(design_to_dict(d))
    assert again.axes["z"] == d.axes["z"] and again.axes["z"].absorbers[0].estimator.gain == 5.0
    ab = d.axes["z"].absorbers[0]
    bad = {
        "axes.z.absorbers[0].estimator.gain": replace(ab, estimator=EstimatorSettings(gain=100.0)),
        "axes.z.absorbers[0].harmonic": replace(ab, harmonic=2.0),
        "axes.z.absorbers[0].estimator.k": replace(ab, estimator=EstimatorSettings(k=2.5)),
        "axes.z.absorbers[0].estimator.lock_time": replace(ab, estimator=EstimatorSettings(lock_time=1e-5)),
        "axes.z.absorbers[0].omega_max": replace(ab, omega_min=ab.omega, omega_max=ab.omega),
    }
    for field, wrong in bad.items():
        with pytest.raises(ConfigError) as info:
            validate_design(d.with_axes({**d.axes, "z": replace(d.axes["z"], absorbers=(wrong,))}))
        assert info.value.field == field
    fixed = paper_design().axes["x"].absorbers[0]
    with pytest.raises(ConfigError, match="only for source = 'estimate'"):
        validate_design(paper_design().with_axes({**paper_design().axes, "x": replace(
            paper_design().axes["x"], absorbers=(replace(fixed, estimator=EstimatorSettings()),))}))


def test_the_design_check_proves_the_declared_ranges():
    result = check_design(estimated(paper_design(), axes=("z", "phi")))
    assert result.passed
    assert [m.axis for m in result.moving] == ["z", "phi"]
    assert all(m.analysed and m.proved and m.rate_bound > 0 for m in result.moving)


def test_the_state_at_rest_is_zero_and_holds_the_nominal_frequency():
    d = estimated(paper_design(), axes=("z",))
    ctrl = discrete_controller(d)
    assert np.all(ctrl.initial_state == 0.0)
    names = state_names(d)
    assert names[4:6] == ["eta_z_0", "chi_z_0"] and names[6] == "sogiv_z_0"
    _, xi, status = ctrl.step(np.zeros(12), np.zeros(12), ctrl.initial_state, ctrl.parameters)
    status = int(status)
    assert status >> HELD_STATUS_BIT & 1 and status >> UNLOCKED_STATUS_BIT & 1
    assert float(np.array(xi).ravel()[names.index("flldomega_z_0")]) == 0.0


@pytest.mark.parametrize(("precision", "specialise", "n"), [
    ("double", False, N), ("float", False, N), ("double", True, N),
    pytest.param("double", False, 100_000, marks=pytest.mark.slow),     # issue 13: 1e5 inputs
    pytest.param("float", False, 100_000, marks=pytest.mark.slow)])
def test_c_step_with_estimators_matches_the_python_step(tmp_path, precision, specialise, n):
    """``n`` seeded envelope inputs with the estimators' states across their branches
    (:func:`estimator_cases`), 1 % with
    a NaN or ±Inf state entry: the C step within TOL of the Python step (float: plus twice the
    change one float ulp of the inputs makes in the reference there,
    :func:`~codegen_support.float_input_sensitivity`), the same status word (float: a
    decision may flip at a threshold), outputs finite."""
    require_tool("gcc")
    code = generate(estimated(paper_design()), precision=precision, check=False, specialise=specialise)
    write_code(code, tmp_path)
    assert make(tmp_path, "check").stdout.strip().endswith(", 0 failures")   # its own cases
    step = CompiledStep(build_shared(tmp_path, tmp_path / "build", cc="gcc"), code.interface)
    rng = np.random.default_rng(1414)
    dtype = np.float32 if precision == "float" else np.float64
    names = list(code.interface.state_names)
    Y, R, XI = envelope_inputs(rng, n, len(names))
    p = embedded_parameters(code.design) if specialise else step.default_params.astype(np.float64)
    ref_fn = code.function.map(n)
    first = np.array(ref_fn(Y.T, R.T, XI.T, np.tile(p[:, None], (1, n)))[1]).T
    XI = estimator_cases(names, XI, first, rng)
    bad = rng.random(n) < 0.01
    XI[bad, rng.integers(0, len(names), int(bad.sum()))] = rng.choice([np.nan, np.inf, -np.inf],
                                                                       int(bad.sum()))
    Y, R, XI = (a.astype(dtype).astype(np.float64) for a in (Y, R, XI))
    out, xi_next, status, forces = step.run_batch(Y, R, XI)
    res = ref_fn(Y.T, R.T, XI.T, np.tile(p[:, None], (1, n)))
    ref = [np.array(a).T for a in res]
    want = ref[1].reshape(n, -1)
    # float: where the law is ill-conditioned the float rounding of the inputs alone moves the
    # reference (measured: 7.8e-5 N·m of τ_φ at one row of 1e5); the C may add as much again
    sens_out, sens_xi = (np.zeros_like(out), np.zeros_like(want)) if precision == "double" else (
        a.reshape(n, -1) for a in float_input_sensitivity(code.function, (Y, R, XI), p, rng)[:2])
    assert np.all(np.abs(out - ref[0]) <= TOL[precision] * np.maximum(1.0, np.abs(ref[0])) + 2.0 * sens_out)
    # the SOGI entries are sums of terms at the scale of its state and input (the force):
    # their rounding is relative to that scale, as the rotor forces' (codegen_support)
    scale = np.maximum(1.0, np.abs(want))
    for j, name in enumerate(names):
        kind, *rest = name.split("_")
        if kind in ("sogiv", "sogiqv"):
            axis, k = rest
            cols = [names.index(f"{c}_{axis}_{k}") for c in ("sogiv", "sogiqv", "sogilast")]
            scale[:, j] = np.maximum(scale[:, j], 2.0 * np.nanmax(np.abs(np.column_stack(
                [XI[:, cols], want[:, cols]])), axis=1, initial=0.0))
    # the frozen count is ceil(fllhold/ω'): in float the quotient may round across an integer
    for j in (names.index(nm) for nm in names if nm.startswith("fllfrozen_")):
        near = np.abs(xi_next[:, j] - want[:, j]) <= 1.0
        xi_next[near, j] = want[near, j]
    assert np.all(np.abs(xi_next - want) <= TOL[precision] * scale + 2.0 * sens_xi)
    ref_status = ref[2].ravel().astype(np.int64)
    assert np.count_nonzero(status != ref_status) <= (0 if precision == "double" else n // 1000)
    assert np.all(status[bad] >> 2 & 1)                       # a non-finite state: reset
    assert np.all(np.isfinite(out)) and np.all(np.isfinite(xi_next)) and np.all(np.isfinite(forces))
    for j in (names.index(nm) for nm in names if nm.startswith("flltrack_")):
        assert 0.05 < want[:, j].mean() < 0.95                # both sides of each hold visited


def test_the_header_documents_the_estimator():
    h = generate(estimated(paper_design(), axes=("z",)), check=False).files["vdva.h"]
    assert f"#define VDVA_STATUS_FREQUENCY_HELD (1u << {HELD_STATUS_BIT})" in h
    assert f"#define VDVA_STATUS_FREQUENCY_UNLOCKED (1u << {UNLOCKED_STATUS_BIT})" in h
    assert "vdva_real sogiv_z_0;" in h and "estimator: SOGI output v', N" in h
    assert "vdva_real fllgain_z_0;" in h and "FLL rate Gamma near lock, 1/s" in h
    assert "rotor_speed" not in h                     # no frequency input: it estimates its own


def test_a_fixed_design_has_no_estimator_state():
    assert not any(n.split("_")[0] in ESTIMATOR_STATE for n in state_names(paper_design()))
    assert math.isfinite(float(discrete_controller(paper_design()).parameters.sum()))


@pytest.fixture(scope="module")
def optimal():
    """The ``optimal`` tuning of the paper's design (its absorbers well damped: the estimators'
    lock is the estimator's, not a slow absorber mode's)."""
    return tune(paper_design(), "optimal").design


@pytest.mark.parametrize("axes", [("x", "psi"), pytest.param(AXES, marks=pytest.mark.slow)])
def test_estimators_lock_from_30_percent_and_hold_when_the_disturbance_vanishes(optimal, axes):
    """From ±30 % initial error, in the closed loop, every estimator is locked for good within
    LOCK_TIME_BOUND (the report's bound), at the disturbance's frequency to 0.5 %; once the
    disturbance vanishes it moves by less than HOLD_DRIFT and the hold is flagged (status
    bit 12 for it) within 0.5 s. x (Γ = 2.5 1/s, the slowest) is in the quick run: on the
    absorber's force, the input of an earlier version, it followed the loop's ring-down."""
    runs = estimator_lock_runs(estimated(optimal, axes=axes, law="constant-ka"))
    assert len(runs) == 2 * len(axes)
    for r in runs:
        assert r.lock_time is not None and r.lock_time <= LOCK_TIME_BOUND, r
        assert r.error_at_loss < 5e-3, r
        assert r.drift < HOLD_DRIFT and r.flagged_after is not None and r.flagged_after < 0.5, r


@pytest.mark.slow
def test_estimators_lock_and_hold_on_the_rigid_body_with_motor_lag():
    """Beyond the observer's own model: on the rigid body with a 10 ms motor lag (which Eq. 3,
    the observer's model, does not have), a design tuned for that lag locks from ±30 %
    within LOCK_TIME_BOUND on x (the slowest estimator) and φ (the fastest axis, where the
    lag is 1.2 rad), holds within HOLD_DRIFT and flags the hold within 1 s (x's slowest: 0.67 s,
    a fifth of its period)."""
    base = paper_design()
    base = replace(base, vehicle=replace(base.vehicle, motor_time_constant=0.01))
    design = estimated(tune(base, "optimal").design, axes=("x", "phi"), law="constant-ka")
    runs = estimator_lock_runs(design, amplitude=0.3, off=7.0, end=10.0,
                               plant=PlantSpec(model="rigid-body", motor_time_constant=0.01))
    assert len(runs) == 4
    for r in runs:
        assert r.lock_time is not None and r.lock_time <= LOCK_TIME_BOUND, r
        assert r.error_at_loss < 5e-3, r
        assert r.drift < HOLD_DRIFT and r.flagged_after is not None and r.flagged_after < 1.0, r


def test_the_status_word_flags_the_hold_in_the_loop(optimal):
    """The status bits of the sampled loop: 12 (held) at rest and after the loss, clear while
    the disturbance acts; 13 (not locked) clear once locked."""
    d = estimated(optimal, axes=("z",), law="constant-ka")
    w = 1.2 * 20.0
    run = simulate(d, Scenario(name="flag", duration=6.0, disturbances=(
        Disturbance("z", 1.0, w, start=1.0), Disturbance("z", 1.0, w, start=4.0, phase=math.pi))),
        "sampled")
    held, unlocked = run.status >> HELD_STATUS_BIT & 1, run.status >> UNLOCKED_STATUS_BIT & 1
    t = run.t
    assert held[t < 1.0].all() and not held[(t > 1.1) & (t < 4.0)].any() and held[t > 4.6].all()
    assert not unlocked[(t > 2.5) & (t < 4.0)].any() and unlocked[t < 1.0].all()


def test_the_c_step_flies_the_estimators_in_the_loop(optimal):
    """``--mode c``: the generated C (double) in the closed loop equals sampled mode to 1e-9
    through a lock and a loss."""
    require_tool("gcc")
    d = estimated(optimal, axes=("z", "psi"), law="constant-ka")
    scenario = Scenario(name="c-loop", duration=5.0, disturbances=(
        Disturbance("z", 1.0, 26.0, start=0.5), Disturbance("psi", 1.0, 24.0, start=0.5),
        Disturbance("z", 1.0, 26.0, start=3.5, phase=math.pi)))
    samp, c = simulate(d, scenario, "sampled"), simulate(d, scenario, "c")
    assert c.mode == "c" and c.t.shape == samp.t.shape
    assert np.abs(c.state - samp.state).max() <= 1e-9
    assert np.abs(c.controller_state - samp.controller_state).max() <= 1e-9
    assert np.array_equal(c.status, samp.status)


@pytest.mark.slow
def test_estimated_absorbers_keep_20_db_on_the_ramp_where_fixed_ones_lose_it(optimal):
    """Issue 13's acceptance on ``paper-1-moving`` (±20 %/s over ±30 %) with the estimators
    starting at Ω: where the fixed absorbers fall below 6 dB, the estimated ones keep ≥ 20 dB
    (after lock: the window starts 5 s after the disturbances); on x, y they do no worse than
    the fixed ones."""
    scenario = get_scenario("paper-1-moving")
    runs = {name: simulate(des, scenario, "sampled") for name, des in (
        ("off", optimal.without_absorbers()), ("fixed", optimal),
        ("estimate", estimated(optimal, law="constant-ka")))}
    fixed, est = (moving_metrics(runs[n], runs["off"]) for n in ("fixed", "estimate"))
    lost = 0
    for f, e in zip(fixed, est, strict=True):
        bad = f.attenuation_db < BELOW_DB
        if bad.any():
            lost += 1
            assert e.attenuation_db[bad].min() >= 20.0, f.axis
        else:
            assert e.attenuation_db.min() >= f.attenuation_db.min(), f.axis
    assert lost == 4                                     # z, φ, θ, ψ: the acceptance's case


def test_processor_in_the_loop_runs_the_estimators(tmp_path):
    """The float step with estimators on the emulated Cortex-M4F (newlib's libm): step by step
    within PIL_RTOL of the host build with the same status words; with the state carried by
    each build, the same statuses and the outputs within 1e-3 of full scale."""
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    require_tool("gcc")
    code = generate(estimated(paper_design(), axes=("z", "psi")), precision="float", check=False)
    folder = tmp_path / "gen"
    write_code(code, folder)
    vectors = record_pil_vectors(code.design)
    write_firmware(folder, code, vectors)
    result = run_pil(folder)
    scale = output_full_scale(code.design)
    step = compare_outputs(result, host_outputs(folder, code.interface, vectors, states=result.states),
                           scale)
    assert step.passed and step.status_mismatches == 0, step
    carried = compare_outputs(result, host_outputs(folder, code.interface, vectors), scale, rtol=CARRIED_RTOL)
    assert carried.status_mismatches == 0 and carried.max_rel_error <= CARRIED_RTOL, carried


def test_the_report_section_warns_where_the_loop_is_slow_for_the_estimator(optimal):
    """The paper's tuning leaves ψ's slowest decay at 0.003 of Γ: the section warns there and
    not for the `optimal` tuning (0.57); a run that did not lock or hold is said in bold."""
    paper = estimated(paper_design(), axes=("psi",), law="constant-ka")
    good = estimated(optimal, axes=("psi",), law="constant-ka")
    runs = [LockRun("psi", 0, 30.0, 21.0, None, 0.0, 0.1, None),
            LockRun("psi", 0, 30.0, 39.0, 0.7, 0.0, 0.001, 0.1)]
    bad = "\n".join(moving_section(paper, check_design(paper).moving, runs))
    assert "**On psi the loop's slowest decay is below 0.25" in bad
    assert "**1 run(s) did not lock within 4 s.**" in bad and "**The estimators of psi drift" in bad
    fine = "\n".join(moving_section(good, check_design(good).moving, runs[1:]))
    assert "slowest decay is below" not in fine and "Every estimator locked within 4 s." in fine
    assert "Every estimator held its frequency within 2%" in fine and "| psi | 10 |" in fine
    assert moving_section(optimal, (), []) == []
