"""``controller.attitude_model``: the exact rigid-body attitude inversion, and the paper law's departure.

The claim of :mod:`vdva_design.model.attitude_law`: with ``"rigid-body"`` the rigid body's
angle accelerations are the axis laws' commanded ones, ë = ë* + v/J, for any state and
rates (so each angle obeys its own Eq. 17), while Eq. 13's ``"paper"`` torques are exact
on the rigid body only at θ = ψ = 0 without rates. Checked against the independent plant
:func:`vdva_design.sim.rigid_body.rigid_body_function`, whose Euler accelerations are read
through the measurement map (the time derivative of
:func:`vdva_design.model.attitude.measurement_expressions` along the plant), never
through the law's own W. Then the closed loop: the rigid-body law on the rigid body is
the paper law on Eq. 3, trajectory for trajectory, and the paper law on the rigid body
departs from it in scenario 1 (yaw 0.5 rad).
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from vdva_design.config import design_from_dict, design_to_dict
from vdva_design.design import ANGLE_AXES, AXES, ConfigError, paper_design
from vdva_design.model.attitude import measurement_expressions
from vdva_design.model.casadi_bridge import to_casadi
from vdva_design.model.equations import (
    build_controller,
    control_inputs,
    plant_accelerations,
    state_symbols,
    vehicle_symbols,
)
from vdva_design.model.numbers import design_substitutions
from vdva_design.model.rotors import rotor_forces
from vdva_design.proofs.design_proofs import prove_design
from vdva_design.scenarios.presets import PRESETS
from vdva_design.scenarios.references import TIME
from vdva_design.scenarios.scenario import reference_expressions
from vdva_design.sim.rigid_body import body_disturbance, rigid_body_function, rigid_body_state
from vdva_design.sim.rigid_body_parameters import ROTOR_SPIN, RigidBodyParameters
from vdva_design.tuning.resolve import design_fingerprint
from vdva_design.validation import ATTITUDE_MODELS, validate_design

DESIGN = paper_design()
VEH = DESIGN.vehicle
SCENARIO = PRESETS["paper-1"]


def _rigid(design=DESIGN):
    return replace(design, controller=replace(design.controller, attitude_model="rigid-body"))


# --------------------------------------------------------------------------- the option

def test_option_is_validated_and_round_trips():
    """A bad value is a ConfigError on controller.attitude_model naming the allowed values;
    "rigid-body" survives the TOML mapping and changes the fingerprint; the default is left
    out of the mapping, so a paper design's fingerprint is what it was."""
    assert ATTITUDE_MODELS == ("paper", "rigid-body")
    bad = replace(DESIGN, controller=replace(DESIGN.controller, attitude_model="textbook"))
    with pytest.raises(ConfigError) as err:
        validate_design(bad)
    assert err.value.field == "controller.attitude_model"
    assert "'paper'" in str(err.value) and "'rigid-body'" in str(err.value)
    assert "attitude_model" not in design_to_dict(DESIGN)["controller"]
    rigid = validate_design(_rigid())
    data = design_to_dict(rigid)
    assert data["controller"]["attitude_model"] == "rigid-body"
    assert design_from_dict(data).controller.attitude_model == "rigid-body"
    assert design_fingerprint(rigid) != design_fingerprint(DESIGN)
    with pytest.raises(ValueError, match="attitude_model"):
        build_controller(DESIGN.absorber_counts(), attitude_model="textbook")


# --------------------------------------------------------------------------- exactness

def _law_function(attitude_model: str, rotor_inertia: float) -> ca.Function:
    """(y[12], a[8], Ω_n) → (u, τ): Eq. 13's inputs for free v_z, v_φ, v_θ, v_ψ and z̈*, φ̈*,
    θ̈*, ψ̈*, with the design's vehicle but J_r = ``rotor_inertia`` (kg·m²)."""
    p = vehicle_symbols()
    y = state_symbols()
    keys = ("z", *ANGLE_AXES)
    v = {a: sp.Symbol(f"v_{a}", real=True) for a in keys}
    dd = {a: sp.Symbol(f"dd_{a}", real=True) for a in keys}
    outs = control_inputs(y[:6], y[6:], v, dd, p, attitude_model=attitude_model)
    Y, A, W = ca.SX.sym("y", 12), ca.SX.sym("a", 8), ca.SX.sym("omega_n")
    mapping = {p.m: VEH.mass, p.g: VEH.g, p.Jx: VEH.inertia[0], p.Jy: VEH.inertia[1],
               p.Jz: VEH.inertia[2], p.Jr: rotor_inertia,
               p.Omega_n: W}
    mapping.update({s: Y[i] for i, s in enumerate(y)})
    mapping.update({s: A[i] for i, s in enumerate([*v.values(), *dd.values()])})
    return ca.Function("law", [Y, A, W], [ca.vertcat(*[to_casadi(o, mapping) for o in outs])])


def _euler_accelerations(plant: ca.Function) -> ca.Function:
    """(x[17], F[4]) → (φ̈, θ̈, ψ̈) of the plant: d/dt of the measured Euler rates along ẋ."""
    X, F = ca.SX.sym("x", 17), ca.SX.sym("F", 4)
    xdot = plant(X, F, ca.DM.zeros(6))[0]
    rates = measurement_expressions(X[6:10], X[10:13])[3:]
    return ca.Function("edd", [X, F], [ca.jacobian(rates, X[6:13]) @ xdot[6:13]])


def _departures(attitude_model: str, params: RigidBodyParameters, rng, n: int, *,
                level: bool = False) -> np.ndarray:
    """Per case, max |ë_plant − (ë* + v/J)| / max(1, |ë* + v/J|) over the three angles."""
    law = _law_function(attitude_model, params.rotor_inertia)
    edd = _euler_accelerations(rigid_body_function(params))
    inertia = np.array(params.inertia)
    out = []
    for _ in range(n):
        ang = rng.uniform([-1.2, -1.2, -math.pi], [1.2, 1.2, math.pi])
        rates = rng.uniform(-4, 4, 3)
        if level:
            ang[1:], rates[:] = 0.0, 0.0
        a = np.concatenate([[0.0], rng.uniform(-0.3, 0.3, 3), [0.0], rng.uniform(-30, 30, 3)])
        y = np.concatenate([[0.0, 0.0, 2.0], ang, [0.0, 0.0, 0.0], rates])
        rotors = np.zeros(4)
        omega_n = 0.0
        for _it in range(60):       # with J_r > 0: Ω_n = Σ s_k ω_k of the speeds the forces need
            u = np.array(law(y, a, omega_n)).ravel()
            lever = (abs(u[1]) + abs(u[2])) / (2 * VEH.arm_length) + abs(u[3]) / (4 * VEH.drag_coefficient)
            forces = np.array(rotor_forces(4 * lever + 10.0, *u[1:], VEH.arm_length,
                                           VEH.drag_coefficient))
            rotors = np.sqrt(forces / params.thrust_coefficient)
            new = float(np.dot(ROTOR_SPIN, rotors))
            if abs(new - omega_n) < 1e-13 * max(1.0, abs(new)):
                break
            omega_n = new
        assert forces.min() > 0
        x = rigid_body_state(params, y, rotor_speeds=rotors)
        want = a[5:8] + a[1:4] / inertia
        got = np.array(edd(x, forces)).ravel()
        out.append(np.abs(got - want).max() / max(1.0, np.abs(want).max()))
    return np.array(out)


@pytest.mark.parametrize("rotor_inertia", [0.0, 2e-4], ids=["no-rotor-inertia", "gyroscopic"])
def test_rigid_body_law_gives_the_commanded_accelerations(rotor_inertia):
    """Rigid-body law on the rigid body: ë = ë* + v/J within 1e-9 for 300 seeded states
    (|φ|, |θ| ≤ 1.2 rad, any ψ, rates ±4 rad/s, with and without the rotor gyroscopic
    moment, motor lag making the rotor speeds a state); the paper law misses by far more."""
    params = RigidBodyParameters.from_design(DESIGN, rotor_inertia=rotor_inertia,
                                             motor_time_constant=0.02 if rotor_inertia else 0.0)
    rigid = _departures("rigid-body", params, np.random.default_rng(3), 300)
    paper = _departures("paper", params, np.random.default_rng(3), 300)
    assert rigid.max() <= 1e-9, rigid.max()
    assert np.median(paper) > 1e-2 and paper.max() > 0.5


def test_both_laws_are_exact_level_and_at_rest():
    """θ = ψ = 0 with zero rates (any φ): both laws give ë = ë* + v/J within 1e-9."""
    params = RigidBodyParameters.from_design(DESIGN)
    for model in ATTITUDE_MODELS:
        assert _departures(model, params, np.random.default_rng(4), 50, level=True).max() <= 1e-9


def test_rigid_body_law_symbolically():
    """SymPy: J ω̇ = −τ − ω × (J ω + J_r Ω_n e_z) with ω = −W ė (typed here, not imported)
    and the rigid-body torques give W (ë − ë_des) = 0 identically."""
    p = vehicle_symbols()
    y = state_symbols()
    ang, rates = y[3:6], y[9:12]
    keys = ("z", *ANGLE_AXES)
    v = {a: sp.Symbol(f"v_{a}", real=True) for a in keys}
    dd = {a: sp.Symbol(f"dd_{a}", real=True) for a in keys}
    tau = control_inputs(y[:6], y[6:], v, dd, p, attitude_model="rigid-body")[1:]
    t = sp.Symbol("t", real=True)
    th, ps = sp.Function("th")(t), sp.Function("ps")(t)
    W = sp.Matrix([[sp.cos(th) * sp.cos(ps), -sp.sin(ps), 0],
                   [sp.cos(th) * sp.sin(ps), sp.cos(ps), 0], [-sp.sin(th), 0, 1]])
    W_dot = W.diff(t).subs({th.diff(t): rates[1], ps.diff(t): rates[2]}).subs({th: ang[1], ps: ang[2]})
    W = W.subs({th: ang[1], ps: ang[2]})
    J = sp.diag(p.Jx, p.Jy, p.Jz)
    de = sp.Matrix(rates)
    w = -W * de
    w_dot = J.inv() * (-sp.Matrix(tau) - w.cross(J * w + sp.Matrix([0, 0, p.Jr * p.Omega_n])))
    dd_des = sp.Matrix([dd[a] + v[a] / p.axis_inertia(a) for a in ANGLE_AXES])
    residual = -w_dot - W_dot * de - W * dd_des          # W ë = −ω̇ − Ẇ ė, ë := ë_des
    assert all(sp.simplify(sp.expand(r)) == 0 for r in residual)


# --------------------------------------------------------------------------- the proofs

@pytest.mark.slow
def test_proofs_do_not_depend_on_the_attitude_model():
    """prove_design gives the same 37 proofs, statements, steps and verdicts for both attitude
    models: the proofs are per axis on Eq. 17, which both laws produce on their plant
    (model.attitude_law, module docstring)."""
    paper = prove_design(DESIGN)
    rigid = prove_design(replace(DESIGN, controller=replace(DESIGN.controller,
                                                            attitude_model="rigid-body")))
    assert len(paper.proofs) == len(rigid.proofs) == 37
    for a, b in zip(paper.proofs, rigid.proofs, strict=True):
        assert (a.key, a.axis, a.statement, a.steps, a.verified) == \
            (b.key, b.axis, b.statement, b.steps, b.verified)
        assert a.verified


# --------------------------------------------------------------------------- closed loop

def _disturbance(scenario, t):
    """Eq. 3's (f_x, f_y, f_z, τ_φd, τ_θd, τ_ψd) of ``scenario`` at CasADi time ``t``, N and N·m."""
    out = [ca.SX(0.0)] * 6
    for dist in scenario.disturbances:
        k = AXES.index(dist.axis)
        out[k] = out[k] + ca.if_else(t > dist.start,
                                     dist.amplitude * ca.sin(dist.omega * t + dist.phase), 0.0)
    return ca.vertcat(*out)


def fly(plant: str, attitude_model: str, seconds: float, h: float = 1e-3,
        scenario=SCENARIO) -> dict:
    """The continuous law (Eqs. 13–16, ``attitude_model``) on ``plant`` ("eq3" or "rigid",
    the design's own parameters, no motor lag) through ``scenario`` (default paper-1) from
    its initial state, fixed-step RK4 of ``h`` s. On the rigid body Eq. 3's disturbance
    torques act as the body moment −τ_d (:func:`~vdva_design.sim.rigid_body.body_disturbance`).
    Returns the time (s), the tracking errors (rows: x, y, z (m); φ − φ_c, θ − θ_c,
    ψ − ψ* (rad)) and the smallest commanded rotor force (N), at the end of each step."""
    model = build_controller(DESIGN.absorber_counts(),
                             attitude_reference=DESIGN.controller.attitude_reference,
                             attitude_model=attitude_model)
    n_plant = 17 if plant == "rigid" else 12
    X = ca.SX.sym("X", 1 + n_plant + len(model.xi))
    t, x, xi = X[0], X[1:1 + n_plant], X[1 + n_plant:]
    if plant == "rigid":
        ang = measurement_expressions(x[6:10], x[10:13])
        y = ca.vertcat(x[0:3], ang[0:3], x[3:6], ang[3:6])
    else:
        y = x
    memo: dict = {}
    r = ca.vertcat(*[to_casadi(e, {TIME: t}, _memo=memo) for e in reference_expressions(scenario)])
    dist = _disturbance(scenario, t)
    mapping = dict(design_substitutions(model, DESIGN))
    mapping.update({s: y[i] for i, s in enumerate(model.y)})
    mapping.update({s: r[i] for i, s in enumerate(model.r)})
    mapping.update({s: xi[i] for i, s in enumerate(model.xi)})
    memo = {}
    u = [to_casadi(sp.sympify(o), mapping, _memo=memo) for o in model.outputs]
    xi_dot = ca.vertcat(*[to_casadi(sp.sympify(e), mapping, _memo=memo) for e in model.xi_dot])
    forces = ca.vertcat(*rotor_forces(*u, VEH.arm_length, VEH.drag_coefficient))
    if plant == "rigid":
        x_dot = rigid_body_function(RigidBodyParameters.from_design(DESIGN))(
            x, forces, body_disturbance(dist))[0]
    else:
        p = model.vehicle
        sub = {p.m: VEH.mass, p.g: VEH.g, p.Jx: VEH.inertia[0], p.Jy: VEH.inertia[1],
               p.Jz: VEH.inertia[2], p.Jr: VEH.rotor_inertia, p.Omega_n: VEH.rotor_speed}
        s = state_symbols()
        d_sym = list(sp.symbols("d0:6"))
        acc = plant_accelerations(s[:6], s[6:], list(sp.symbols("u0:4")), d_sym, p)
        amap = dict(sub) | {si: x[i] for i, si in enumerate(s)} | {
            sp.Symbol(f"u{k}"): u[k] for k in range(4)} | {d_sym[k]: dist[k] for k in range(6)}
        x_dot = ca.vertcat(x[6:12], *[to_casadi(sp.sympify(a), amap) for a in acc])
    rhs = ca.Function("rhs", [X], [ca.vertcat(1.0, x_dot, xi_dot)])
    k1 = rhs(X)
    k2 = rhs(X + h / 2 * k1)
    k3 = rhs(X + h / 2 * k2)
    k4 = rhs(X + h * k3)
    step = ca.Function("step", [X], [X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    n = round(seconds / h)
    s0 = scenario.initial_state()
    x0 = rigid_body_state(RigidBodyParameters.from_design(DESIGN), s0) if plant == "rigid" else s0
    path = step.mapaccum(n)(np.concatenate([[0.0], x0, np.zeros(len(model.xi))]))
    n_xi = len(model.xi)       # the command filter's φ_c, θ_c are ξ's entries n_ξ − 4 and n_ξ − 2
    err = ca.vertcat(y[0:3] - ca.vertcat(r[0], r[3], r[6]), y[3] - xi[n_xi - 4],
                     y[4] - xi[n_xi - 2], y[5] - r[9])
    out = ca.Function("out", [X], [err, ca.mmin(forces)]).map(n)(path)
    return {"t": path[0, :].full().ravel(), "error": out[0].full(),
            "min_force": out[1].full().ravel()}


@pytest.fixture(scope="module")
def scenario_1_runs():
    """Scenario 1's first 12 s (yaw 0.5 rad while x and y start moving at 7 s), RK4 at 1 ms
    (the ψ loop's fast pole, β1/J_z ≈ 1600 1/s, needs h < 1.7 ms): the paper law on Eq. 3,
    and both laws on the rigid body."""
    return {(plant, law): fly(plant, law, 12.0)
            for plant, law in (("eq3", "paper"), ("rigid", "rigid-body"), ("rigid", "paper"))}


def test_rigid_body_law_on_the_rigid_body_is_the_paper_law_on_eq3(scenario_1_runs):
    """Same closed loop: every tracking error of the rigid-body law on the rigid body equals
    that of the paper law on Eq. 3 within 1e-8 (m, rad), no rotor force clipped; the angle
    errors stay below 1e-8 rad, as Eq. 17 from rest without disturbance predicts (zero)."""
    ref = scenario_1_runs[("eq3", "paper")]
    run = scenario_1_runs[("rigid", "rigid-body")]
    assert run["min_force"].min() > 1.0
    assert np.abs(run["error"] - ref["error"]).max() <= 1e-8
    assert np.abs(run["error"][3:]).max() <= 1e-8
    assert np.abs(ref["error"][0]).max() > 1e-3           # the manoeuvre happened


def test_paper_law_departs_on_the_rigid_body_at_yaw(scenario_1_runs):
    """The paper law on the rigid body at ψ = 0.5 rad: the roll error grows past 1e-5 rad
    once x, y move (t > 7 s), 1000× the rigid-body law's, and y departs from Eq. 3's path."""
    t = scenario_1_runs[("eq3", "paper")]["t"]
    paper = scenario_1_runs[("rigid", "paper")]["error"]
    rigid = scenario_1_runs[("rigid", "rigid-body")]["error"]
    assert np.abs(paper[3, t < 7.0]).max() <= 1e-9         # at rest the two agree
    assert np.abs(paper[3]).max() > 1e-5
    assert np.abs(paper[3]).max() > 1e3 * np.abs(rigid[3]).max()
    y_gap = np.abs(paper[1] - scenario_1_runs[("eq3", "paper")]["error"][1]).max()
    assert y_gap > 1e-6
