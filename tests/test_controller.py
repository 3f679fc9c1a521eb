"""The discrete controller step agrees with the continuous SymPy controller and its guards hold."""

import itertools

import numpy as np
import pytest
import sympy as sp

from vdva_design.design import paper_design
from vdva_design.model.absorber_zoh import absorber_zoh_update
from vdva_design.model.discrete_controller import (
    SIGNAL_NAMES,
    discrete_controller,
    discrete_step,
    initial_state,
    parameter_names,
    state_names,
    step_parameters,
)
from vdva_design.model.equations import build_controller
from vdva_design.model.layout import filter_zoh
from vdva_design.model.numbers import design_substitutions


@pytest.fixture(scope="module", params=[("filter", "paper"), ("none", "paper"),
                                        ("filter", "rigid-body")],
                ids=["filter", "none", "filter-rigid-body"])
def setup(request):
    from dataclasses import replace

    reference, attitude_model = request.param
    d = paper_design()
    # limits wide open: this test compares the unsaturated law
    d = replace(d, controller=replace(d.controller, attitude_reference=reference,
                                      attitude_model=attitude_model,
                                      max_thrust=1e6, max_torque=(1e6, 1e6, 1e6)))
    return d, discrete_step(d), build_controller(d.absorber_counts(),
                                                 attitude_reference=reference,
                                                 attitude_model=attitude_model)


def _random_inputs(rng, n_xi):
    y = np.concatenate([rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.3, 0.3, 3),
                        rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.5, 0.5, 3)])
    r = rng.uniform(-1, 1, 12) * 0.05
    r[6:9] *= 0.2                      # keep m z̈* + v_z + m g well above its 0.1 m g floor
    xi = rng.uniform(-0.01, 0.01, n_xi)
    return y, r, xi


def test_outputs_equal_continuous_law(setup):
    """Eq. 13 outputs of the step equal the SymPy ControllerModel's at the same state."""
    d, F, cm = setup
    rng = np.random.default_rng(1)
    p = step_parameters(d)
    sub = design_substitutions(cm, d)
    outs = [o.subs(sub) for o in cm.outputs]
    for _ in range(5):
        y, r, xi = _random_inputs(rng, len(cm.xi))
        vals = dict(zip(cm.y, y, strict=True)) | dict(zip(cm.r, r, strict=True))
        vals |= dict(zip(cm.xi, xi, strict=True))
        ref = np.array([float(o.subs(vals)) for o in outs])
        got, _, status = F(y, r, xi, p)
        assert int(status) == 0          # no guard active: the law itself is compared
        np.testing.assert_allclose(np.array(got).ravel(), ref, rtol=1e-12, atol=1e-12)


def test_signals_are_the_steps_own(setup):
    """The signals function returns the step's (out, xi_next, status) bit for bit, and its
    v, θ*, φ* are the continuous law's at the same state when no guard is active."""
    d, F, cm = setup
    ctrl = discrete_controller(d)
    assert ctrl.signals.name_out()[3:] == [n for n, _ in SIGNAL_NAMES]
    assert [ctrl.signals.size1_out(k) for k in range(3, 6)] == [n for _, n in SIGNAL_NAMES]
    np.testing.assert_array_equal(ctrl.parameters, step_parameters(d))
    rng = np.random.default_rng(1)       # as above: no guard active at these inputs
    sub = design_substitutions(cm, d)
    v_exprs = [cm.v[a].subs(sub) for a in ("x", "y", "z", "phi", "theta", "psi")]
    star_exprs = [e.subs(sub) for e in cm.attitude_star]
    for _ in range(5):
        y, r, xi = _random_inputs(rng, len(cm.xi))
        out, xi_next, status, v, star, ref = ctrl.signals(y, r, xi, ctrl.parameters)
        for a, b in zip((out, xi_next, status), F(y, r, xi, ctrl.parameters), strict=True):
            np.testing.assert_array_equal(np.array(a), np.array(b))
        assert int(status) == 0
        vals = dict(zip(cm.y, y, strict=True)) | dict(zip(cm.r, r, strict=True))
        vals |= dict(zip(cm.xi, xi, strict=True))
        np.testing.assert_allclose(np.array(v).ravel(), [float(e.subs(vals)) for e in v_exprs],
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.array(star).ravel(),
                                   [float(e.subs(vals)) for e in star_exprs], rtol=1e-12, atol=1e-15)
        # the φ and θ loops track the command-filter states (φ_c, θ_c), or φ*, θ* themselves
        expected = [xi[-4], xi[-2]] if cm.filter_params else np.array(star).ravel()[::-1]
        np.testing.assert_array_equal(np.array(ref).ravel(), expected)


def test_signals_show_the_tilt_limit():
    """When Eqs. 15–16 ask for more than the tilt limit (status bit 3) the recorded θ*, φ*
    are the limited values the step uses."""
    ctrl = discrete_controller(paper_design())
    limit = paper_design().controller.tilt_limit
    y = np.zeros(12)
    y[0], y[1] = 50.0, -50.0                       # 50 m off in x and y: |θ*|, |φ*| → limit
    _, _, status, _, star, _ = ctrl.signals(y, np.zeros(12), ctrl.initial_state, ctrl.parameters)
    assert int(status) & 8
    np.testing.assert_allclose(np.abs(np.array(star).ravel()), [limit, limit], rtol=0, atol=0)


def test_absorber_update_is_exact_zoh():
    """The step's absorber update is the model's exact ZOH map (poles e^{±jΩT})."""
    d = paper_design()
    F = discrete_step(d)
    p = step_parameters(d)
    names = state_names(d)
    y = np.zeros(12)
    y[0] = 0.2                                     # e_x = 0.2 m held over the step
    xi = initial_state(d)
    xi[names.index("eta_x_0")] = 0.05
    xi[names.index("deta_x_0")] = -0.3
    _, xi_next, _ = F(y, np.zeros(12), xi, p)
    xi_next = np.array(xi_next).ravel()
    h, dh = absorber_zoh_update(0.05, -0.3, 0.2, 5.0, 1e-3)
    assert xi_next[names.index("eta_x_0")] == pytest.approx(h, abs=1e-15)
    assert xi_next[names.index("deta_x_0")] == pytest.approx(dh, abs=1e-15)
    # and the map has its eigenvalues on the unit circle at angle ΩT
    c, s = np.cos(5e-3), np.sin(5e-3)
    lam = np.linalg.eigvals(np.array([[c, s / 5.0], [-5.0 * s, c]]))
    np.testing.assert_allclose(np.abs(lam), 1.0, atol=1e-14)
    np.testing.assert_allclose(sorted(np.angle(lam)), [-5e-3, 5e-3], atol=1e-14)


def test_filter_zoh_matches_symbolic_exponential():
    A, b = filter_zoh(150.0, 1.0, 1e-3)
    t, w = sp.symbols("t w", positive=True)
    # critically damped: x(t) = 1 − (1 + w t) e^{−w t} for a unit step from rest
    step = 1 - (1 + w * t) * sp.exp(-w * t)
    assert b[0] == pytest.approx(float(step.subs({w: 150, t: 1e-3})), rel=1e-12)
    assert A[0, 0] == pytest.approx(1 - b[0], rel=1e-12)


@pytest.mark.parametrize("groups", [g for n in range(1, 5)
                                    for g in itertools.combinations("yrxp", n)])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_inputs_give_finite_outputs_and_flag(groups, bad):
    d = paper_design()
    F = _cached_step(d)
    p = step_parameters(d)
    y, r, xi = _random_inputs(np.random.default_rng(3), len(state_names(d)))
    args = {"y": y, "r": r, "x": xi, "p": p.copy()}
    for g in groups:
        args[g] = args[g].copy()
        args[g][len(args[g]) // 2] = bad
    out, xi_next, status = F(args["y"], args["r"], args["x"], args["p"])
    assert np.all(np.isfinite(np.array(out))) and np.all(np.isfinite(np.array(xi_next)))
    bits = {"y": 1, "r": 2, "x": 4, "p": 128}
    for g in groups:
        assert int(status) & bits[g]
    if {"y", "r", "p"} & set(groups):
        np.testing.assert_allclose(np.array(out).ravel(), [d.vehicle.mass * d.vehicle.g, 0, 0, 0])


_STEP = {}


def _cached_step(d):
    if d.name not in _STEP:
        _STEP[d.name] = discrete_step(d)
    return _STEP[d.name]


def test_parameter_vector_names_match():
    d = paper_design()
    assert len(parameter_names(d)) == len(step_parameters(d))


@pytest.mark.parametrize("name", ["m", "g", "omega_z_0"])
def test_zero_divisor_parameter_gives_safe_output_and_flag(name):
    d = paper_design()
    F = _cached_step(d)
    p = step_parameters(d)
    p[parameter_names(d).index(name)] = 0.0
    y, r, xi = _random_inputs(np.random.default_rng(5), len(state_names(d)))
    out, xi_next, status = F(y, r, xi, p)
    assert int(status) & 128
    np.testing.assert_allclose(np.array(out).ravel(), [d.vehicle.mass * d.vehicle.g, 0, 0, 0])
    np.testing.assert_array_equal(np.array(xi_next).ravel(), xi)
