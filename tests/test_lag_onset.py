"""The motor-lag limit of the design check against the rigid body's onset of divergence.

The check's largest τ_m (:attr:`vdva_design.analysis.robustness.AxisRobustness.tau_limit`,
least over the axes) must lie on the safe side of the τ_m at which the vehicle, flown
on the rigid-body plant (rotors with k_f ω², a first-order lag τ_m on the rotor speed),
diverges in its own build scenario, and within 20 % of it:
0.8 · onset ≤ predicted ≤ onset.

What sets the onset (measured on these vehicles, ``quad-500g`` numbers): the x, y loops
acting through the lagged attitude loops (the φ loop alone tolerates 27 ms, the hover
loop with the cascade 21 ms) and, with the paper's attitude law, the yaw mixing φ and θ
on the rigid body (17 ms at Scenario 1's |ψ| = 0.5 rad; the scenario diverges from
17.1 ms). The rotors' ω² and speed limits do not: at hover the lag on ω is the same lag
on the thrust, and the rotors stay far from their limits up to the onset.

The fast tests check the hover model itself: its closed-form map against the
matrix-exponential realisation of the whole loop (:mod:`vdva_design.analysis.tilted_lag`
at level attitude), the block structure it relies on, the tilted operating point, and the
yaw's role.

Onsets measured (seeded: the scenarios have no noise; sampled mode, 1/rate; full build
scenario, 40 s; "diverges" = the simulator stops, tilt past π/2, or |φ| or |θ| above
0.5 rad in the last 5 s), ms, with the tuning of the tree at the time:

=========== ========= ================ ================== ===========
vehicle     τ_m       old (one axis)   new (check)        onset
=========== ========= ================ ================== ===========
whoop-25g   15        22.5 (φ)         12.2               13.6
quad-500g   20        26.8 (φ)         15.5               17.1
heavy-5kg   40        54.4 (φ)         9.67               10.6
quad-1500g  30        39.6             29.3               13.8 (xfail)
=========== ========= ================ ================== ===========

quad-1500g's build scenario diverges by rotor saturation: its yaw disturbance (0.2 N·m)
needs nearly all the rotors' yaw authority c·u = 0.24 N·m, and halving it puts the onset
back at 20.2 ms; without disturbances its 5 m in 3 s manoeuvre (0.48 rad of pitch) sets
20.2 ms, which the steady flight at that pitch predicts (18.9 ms,
:func:`~vdva_design.analysis.tilted_lag.tilted_lag_limit`), and with a fifth of that
manoeuvre the onset is 32 ms, the level hover loop's limit.
Neither is a stability limit of the lagged loop; that case is an expected failure here.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from vdva_design.analysis.hover_lag import (
    controller_block,
    full_jacobians,
    hover_lag_limit,
    hover_lag_radius,
)
from vdva_design.analysis.robustness import axis_robustness
from vdva_design.analysis.tilted_lag import tilted_lag_limit, tilted_map
from vdva_design.design import AXES, paper_design
from vdva_design.model.discrete_controller import initial_state, law_step, state_names, step_parameters
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.sim.simulate import SimulationError, simulate
from vdva_design.tuning.resolve import resolve

VEHICLES = Path(__file__).resolve().parents[1] / "examples"
#: |φ| or |θ| in the last 5 s above this counts as diverging, rad.
TILT_BOUND = 0.5


# --------------------------------------------------------------------------- the model


def test_hover_jacobian_splits_into_the_coupled_block_z_and_psi():
    """At hover the step's Jacobian couples {x, y, φ, θ} with neither z nor ψ."""
    d = paper_design()
    Dy, Dxi, By, Axi = full_jacobians(d, 0.4)
    ys, outs, xs = [0, 1, 3, 4, 6, 7, 9, 10], [1, 2], controller_block(d)
    y_rest = [i for i in range(12) if i not in ys]
    x_rest = [i for i in range(Axi.shape[0]) if i not in xs]
    for M, rows, cols in ((Dy, outs, y_rest), (Dy, [0, 3], ys), (Dxi, outs, x_rest),
                          (Dxi, [0, 3], xs), (By, xs, y_rest), (By, x_rest, ys),
                          (Axi, xs, x_rest), (Axi, x_rest, xs)):
        assert np.all(M[np.ix_(rows, cols)] == 0.0)


@pytest.mark.parametrize("tau, yaw", [(1e-3, 0.0), (2.1e-3, 0.3), (5e-3, 0.5), (0.2, 0.0)])
def test_closed_form_block_map_against_the_expm_realisation(tau, yaw):
    """The coupled block's eigenvalues are the whole loop's but for z's and ψ's."""
    d = paper_design()
    for design in (d, d.without_absorbers()):
        full = np.abs(np.linalg.eigvals(tilted_map(design, tau, 0.0, yaw)))   # level: expm
        rho = hover_lag_radius(design, tau, yaw)
        assert rho <= full.max() * (1 + 1e-9) and np.min(np.abs(full - rho)) < 1e-9


def test_the_tilted_operating_point_is_a_steady_flight_of_the_step():
    """At θ₀ with ẍ* = −g tan θ₀ the step gives u = m g/cos θ₀, no torque, and keeps its state."""
    d = paper_design()
    pitch, v = 0.3, d.vehicle
    names = state_names(d)
    xi = initial_state(d)
    xi[names.index("theta_c")] = pitch
    y, r = np.zeros(12), np.zeros(12)
    y[4], r[2] = pitch, -v.g * math.tan(pitch)
    out, xi_next, _ = law_step(d)(y, r, xi, step_parameters(d))
    assert np.allclose(np.array(out).ravel(), [v.mass * v.g / math.cos(pitch), 0, 0, 0], atol=1e-12)
    assert np.allclose(np.array(xi_next).ravel(), xi, atol=1e-12)


def test_yaw_costs_lag_with_the_paper_law_and_not_with_the_rigid_body_law():
    d = paper_design()
    assert hover_lag_limit(d, yaw_max=0.5) < 0.5 * hover_lag_limit(d, yaw_max=0.0)
    rb = replace(d, controller=replace(d.controller, attitude_model="rigid-body"))
    assert hover_lag_limit(rb, yaw_max=0.5) == hover_lag_limit(rb, yaw_max=0.0)
    limit = hover_lag_limit(d)
    assert hover_lag_radius(d, 0.99 * limit, 0.5) < 1.0 < hover_lag_radius(d, 1.01 * limit, 0.5)


def test_the_check_takes_the_hover_loop_on_the_attitude_axes():
    d = paper_design()
    for a in AXES:
        r = axis_robustness(d, a)
        if a not in ("phi", "theta"):
            assert r.tau_max_vehicle == math.inf and r.tau_limit == min(r.tau_max, r.tau_max_sampled)
        else:
            assert r.tau_max_vehicle == pytest.approx(hover_lag_limit(d), rel=1e-5)
            assert r.tau_limit <= 0.93 * r.tau_max_vehicle


# --------------------------------------------------------------------------- (slow) the rigid body


@cache
def _vehicle(name: str):
    """(design, its first build scenario, the check's least τ_m limit over the axes, s)."""
    resolved = resolve(str(VEHICLES / f"{name}.toml"))
    scenario = get_scenario(resolved.raw["build"]["scenarios"][0], resolved.raw)
    predicted = min(axis_robustness(resolved.design, a).tau_limit for a in AXES)
    return resolved.design, scenario, predicted


def _diverges(design, scenario, tau_m: float) -> bool:
    """The rigid body with motor lag ``tau_m`` (s): the simulator stops, or |φ|, |θ| > 0.5 rad late."""
    try:
        r = simulate(design, scenario, "sampled", plant=PlantSpec("rigid-body", motor_time_constant=tau_m))
    except SimulationError:
        return True
    late = r.t >= r.t[-1] - 5.0
    return bool(np.abs(r.state[late, 3:5]).max() > TILT_BOUND)


def _onset(design, scenario, predicted, steps=6):
    """(lo, hi): flies at lo, diverges at hi, from [predicted, predicted/0.8] bisected ``steps`` times."""
    lo, hi = predicted, predicted / 0.8
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if not _diverges(design, scenario, mid) else (lo, mid)
    return lo, hi


@pytest.mark.slow
@pytest.mark.parametrize("name", [
    "whoop-25g", "quad-500g", "heavy-5kg",
    pytest.param("quad-1500g", marks=pytest.mark.xfail(
        strict=False, reason="rotor saturation in yaw and the manoeuvre's tilt set the onset "
                            "(module notes), not the lagged loop's stability"))])
def test_predicted_limit_is_at_most_20_percent_below_the_rigid_body_onset(name):
    design, scenario, predicted = _vehicle(name)
    assert 0.0 < predicted < math.inf
    # safe side: flies at the predicted limit (and well below it)
    assert not _diverges(design, scenario, 0.5 * predicted), (name, predicted)
    assert not _diverges(design, scenario, predicted), (name, predicted)
    # within 20 %: diverges at predicted/0.8, i.e. onset ≤ predicted/0.8
    assert _diverges(design, scenario, predicted / 0.8), (name, predicted)
    lo, hi = _onset(design, scenario, predicted)
    assert 0.8 * hi <= predicted <= lo, (name, predicted, lo, hi)


@pytest.mark.slow
def test_quad_1500g_small_motion_onset_is_the_hover_limit():
    """quad-1500g without disturbances and a fifth of the manoeuvre: in the band again."""
    design, scenario, predicted = _vehicle("quad-1500g")
    refs = tuple(replace(a, segments=(replace(a.segments[0], final=a.segments[0].final / 5),))
                 if a.axis in ("x", "y") else a for a in scenario.references)
    gentle = replace(scenario, disturbances=(), references=refs)
    assert not _diverges(design, gentle, predicted)
    assert _diverges(design, gentle, predicted / 0.8)


@pytest.mark.slow
def test_quad_1500g_manoeuvre_onset_is_the_tilted_flight_limit():
    """quad-1500g without disturbances (its full manoeuvre): the steady-flight limit at the
    pitch the manoeuvre holds (:func:`tilted_lag_limit`, 18.9 ms at 0.48 rad) lies within
    20 % below the onset (20.2 ms measured), where the level hover's (31.5 ms) does not."""
    design, scenario, _ = _vehicle("quad-1500g")
    calm = replace(scenario, disturbances=())
    flown = simulate(design, calm, "sampled", plant=PlantSpec("rigid-body", motor_time_constant=0.01))
    pitch = float(np.abs(flown.state[:, 4]).max())
    predicted = tilted_lag_limit(design, pitch_max=pitch)
    assert not _diverges(design, calm, predicted)
    assert _diverges(design, calm, predicted / 0.8)
    assert _diverges(design, calm, hover_lag_limit(design))
