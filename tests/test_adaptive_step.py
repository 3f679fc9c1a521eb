"""The discrete step with a rotor speed input (issue 13): Ω_k, cos Ω_kT, sin Ω_kT, k_a in the step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vdva_design.config import design_from_dict
from vdva_design.design import AXES, paper_design
from vdva_design.model.absorber_zoh import absorber_zoh_map
from vdva_design.model.adaptive_absorbers import frequency_numbers
from vdva_design.model.discrete_controller import discrete_controller, parameter_names, state_names
from vdva_design.model.numbers import axis_numbers
from vdva_design.model.status_word import ADAPTIVE_STATUS_BIT

ROTOR = {"source": "rotor", "harmonic": 2.0}


def _adaptive(law="constant-ma", harmonic=2.0):
    """The paper's design with x and ψ absorbers driven by the rotor speed (±30 % ranges)."""
    axes = {}
    base = paper_design()
    for a in ("x", "psi"):
        loop, (ab,) = base.axes[a], base.axes[a].absorbers
        axes[a] = {"beta0": loop.beta0, "beta1": loop.beta1, "absorbers": [
            {"omega": ab.omega, "mass": ab.mass, "source": "rotor", "harmonic": harmonic,
             "omega_min": 0.7 * ab.omega, "omega_max": 1.3 * ab.omega, "stiffness_law": law}]}
    return design_from_dict({"axes": axes})


@pytest.fixture(scope="module")
def adaptive():
    return discrete_controller(_adaptive())


def test_fixed_designs_keep_the_four_input_step():
    ctrl = discrete_controller(paper_design())
    assert ctrl.step.name_in() == ["y", "r", "xi", "p"]
    assert "period" not in parameter_names(paper_design())


def test_the_step_takes_the_rotor_speed(adaptive):
    assert adaptive.step.name_in() == ["y", "r", "xi", "p", "rotor_speed"]
    assert adaptive.signals.name_in()[-1] == "rotor_speed"
    names = parameter_names(adaptive.design)
    assert names[-1] == "period" and "harmonic_x_0" in names and "harmonic_z_0" not in names
    states = state_names(adaptive.design)
    assert states[:2] == ["eta_x_0", "chi_x_0"] and states[2:4] == ["eta_y_0", "deta_y_0"]


def test_at_the_nominal_speed_the_step_is_the_fixed_one():
    """The moving absorber's state is (η, η̇/Ω): the fixed step in those coordinates."""
    fixed = discrete_controller(paper_design())
    moving = discrete_controller(_adaptive(harmonic=1.0))
    assert moving.design.axes["x"].absorbers[0].adaptive
    scale = np.ones(fixed.initial_state.size)
    for a in ("x", "psi"):
        scale[2 * AXES.index(a) + 1] = paper_design().axes[a].absorbers[0].omega
    rng = np.random.default_rng(3)
    for _ in range(20):
        y, r = rng.normal(0, 0.1, 12), rng.normal(0, 0.1, 12)
        xi = rng.normal(0, 0.05, fixed.initial_state.size)
        out, xi_next, status = fixed.step(y, r, xi, fixed.parameters)
        for w in (math.nan, 5.0):   # the guard's nominal Ω; w = Ω_x (ψ then clamped)
            got = moving.step(y, r, xi / scale, moving.parameters, w)
            ix = slice(0, 2)
            assert np.allclose(np.asarray(got[1]).ravel()[ix] * scale[ix],
                               np.asarray(xi_next).ravel()[ix], rtol=1e-14, atol=1e-17)
        got = moving.step(y, r, xi / scale, moving.parameters, math.nan)
        assert np.array_equal(np.asarray(got[0]), np.asarray(out))        # v reads η only
        assert np.allclose(np.asarray(got[1]).ravel() * scale, np.asarray(xi_next).ravel(),
                           rtol=1e-14, atol=1e-17)
        assert int(got[2]) == int(status) | 1 << ADAPTIVE_STATUS_BIT


@pytest.mark.parametrize("law", ["constant-ma", "constant-ka"])
def test_the_step_follows_the_rotor_speed(law):
    design = _adaptive(law)
    ctrl = discrete_controller(design)
    period = 1.0 / design.controller.rate
    rng = np.random.default_rng(11)
    ix = AXES.index("x")
    ab = design.axes["x"].absorbers[0]
    _M, beta0, beta1, ka = axis_numbers(design, "x")[:4]
    for _ in range(200):
        w = rng.uniform(0.0, 6.0)            # 2w spans below, inside and above [3.5, 6.5]
        y = np.zeros(12)
        y[ix], y[6 + ix] = rng.normal(0, 0.1), rng.normal(0, 0.1)
        xi = np.zeros(ctrl.initial_state.size)
        xi[:2] = rng.normal(0, 0.05, 2)
        out = ctrl.signals(y, np.zeros(12), xi, ctrl.parameters, w)
        omega, c, s, ka_k = frequency_numbers(ab, ka, w, period)
        e, de = y[ix], y[6 + ix]
        want = absorber_zoh_map(xi[0], xi[1], e, 1.0, c, s)      # (η, η̇/Ω_k): a rotation
        assert np.allclose(np.asarray(out[1]).ravel()[:2], want, rtol=1e-13, atol=1e-16)
        v_x = -beta0 * e - beta1 * de + ka_k * (xi[0] - e)
        assert float(out[3][0]) == pytest.approx(v_x, rel=1e-13, abs=1e-15)
        assert not int(out[2]) >> ADAPTIVE_STATUS_BIT & 1
        assert 3.5 <= omega <= 6.5
    if law == "constant-ka":
        assert frequency_numbers(ab, ka, 3.0, period)[3] == ka


@pytest.mark.parametrize("w", [math.nan, math.inf, -math.inf])
def test_a_non_finite_rotor_speed_flags_and_falls_back_to_nominal(adaptive, w):
    y = np.zeros(12)
    y[0] = 0.02
    xi = adaptive.initial_state.copy()
    xi[:2] = (0.01, -0.2)
    out, xi_next, status = adaptive.step(y, np.zeros(12), xi, adaptive.parameters, w)
    assert int(status) >> ADAPTIVE_STATUS_BIT & 1
    assert np.all(np.isfinite(np.asarray(out))) and np.all(np.isfinite(np.asarray(xi_next)))
    ab = adaptive.design.axes["x"].absorbers[0]
    want = absorber_zoh_map(0.01, -0.2, 0.02, 1.0, math.cos(ab.omega * 1e-3),
                            math.sin(ab.omega * 1e-3))
    assert np.allclose(np.asarray(xi_next).ravel()[:2], want, rtol=1e-14)


def test_the_clamp_keeps_the_declared_range(adaptive):
    y = np.zeros(12)
    y[0] = 0.02
    xi = adaptive.initial_state.copy()
    xi[:2] = (0.01, -0.2)
    step = adaptive.step
    p = adaptive.parameters
    def x_absorber(w):
        return np.asarray(step(y, np.zeros(12), xi, p, w)[1]).ravel()[:2]

    assert np.array_equal(x_absorber(-5.0), x_absorber(1.75))    # 2·1.75 = omega_min = 3.5
    assert np.array_equal(x_absorber(1e9), x_absorber(3.25))     # 2·3.25 = omega_max = 6.5
    assert not np.array_equal(x_absorber(2.0), x_absorber(1.75))
