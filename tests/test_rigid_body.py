"""The rigid-body plant against Eq. 3, its angle convention, hover, kinematics and motor lag."""

from __future__ import annotations

import math
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from vdva_design.design import ConfigError, paper_design
from vdva_design.model.attitude import (
    body_rates_from_euler_rates,
    euler_rates_from_body_rates,
    measurement_expressions,
    measurement_from_quaternion,
    quaternion_from_angles,
    rotation_matrix,
)
from vdva_design.model.casadi_bridge import to_casadi
from vdva_design.model.equations import (
    build_controller,
    disturbance_symbols,
    input_symbols,
    plant_accelerations,
    state_symbols,
)
from vdva_design.model.numbers import design_substitutions
from vdva_design.model.rotors import rotor_allocation, rotor_forces
from vdva_design.sim.rigid_body import (
    body_disturbance,
    hover_state,
    ideal_state,
    rigid_body_function,
    rigid_body_state,
)
from vdva_design.sim.rigid_body_parameters import RigidBodyParameters, allocation_matrix

DESIGN = paper_design()
VEH = DESIGN.vehicle
P0 = RigidBodyParameters.from_design(DESIGN)          # the design's own parameters, no lag
F0 = rigid_body_function(P0)


def _eq3():
    """Eq. 3 of the project's model (vdva_design.model.equations) as a NumPy callable of (q, dq, in, d)."""
    s, u, d = state_symbols(), input_symbols(), disturbance_symbols()
    p = SimpleNamespace(m=VEH.mass, g=VEH.g, Jx=VEH.inertia[0], Jy=VEH.inertia[1], Jz=VEH.inertia[2],
                        Jr=VEH.rotor_inertia, Omega_n=VEH.rotor_speed)
    acc = plant_accelerations(s[:6], s[6:], u, d, p)
    f = sp.lambdify([s, u, d], acc, modules="math")
    return lambda y, inputs, dist: np.array(f(list(y), list(inputs), list(dist)), dtype=float)


EQ3 = _eq3()


def _euler_acceleration_function(f: ca.Function) -> ca.Function:
    """(x, F, d) → d/dt of the measured Euler rates: the rigid body's (φ̈, θ̈, ψ̈)."""
    X, F, D = ca.SX.sym("x", 17), ca.SX.sym("F", 4), ca.SX.sym("d", 6)
    y = measurement_expressions(X[6:10], X[10:13])
    ydot = ca.jtimes(y, X, f(X, F, D)[0])
    return ca.Function("euler_acc", [X, F, D], [ydot[3:6], ydot[0:3]])


EULER_ACC = _euler_acceleration_function(F0)


def _random_case(rng, *, angle_scale, psi_zero=True, rates=True):
    ang = rng.uniform(-angle_scale, angle_scale, 3)
    if psi_zero:
        ang[2] = 0.0
    ideal = np.concatenate([rng.normal(0, 3, 3), ang, rng.normal(0, 2, 3),
                            rng.normal(0, 1, 3) if rates else np.zeros(3)])
    forces = rng.uniform(0.5, 5.0, 4)                    # N, each positive: ω = √(F/k_f) is exact
    dist = np.concatenate([rng.normal(0, 1, 3), rng.normal(0, 0.3, 3)])
    return ideal, forces, dist


def _rk4(f, x, F, d, h, n):
    """n classical RK4 steps of size h (s) with F, d held: one SX step, accumulated by CasADi."""
    X, U, D = ca.SX.sym("x", 17), ca.SX.sym("F", 4), ca.SX.sym("d", 6)
    k1 = f(X, U, D)[0]
    k2 = f(X + h / 2 * k1, U, D)[0]
    k3 = f(X + h / 2 * k2, U, D)[0]
    k4 = f(X + h * k3, U, D)[0]
    step = ca.Function("rk4", [X, U, D], [X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    path = step.mapaccum(n)(x, ca.repmat(ca.DM(F), 1, n), ca.repmat(ca.DM(d), 1, n))
    return path[:, -1]


# --------------------------------------------------------------------------- (1) against Eq. 3

@pytest.mark.parametrize("angle_scale", [0.05, 1.3])
@pytest.mark.parametrize("psi_zero", [True, False])
def test_translational_acceleration_is_eq3_exactly(angle_scale, psi_zero):
    """Design parameters, no lag: v̇_W equals Eq. 3's (ẍ, ÿ, z̈) to 1e-12 m/s² (for any ψ, in fact)."""
    rng = np.random.default_rng(11 + int(psi_zero))
    for _ in range(200):
        ideal, forces, dist = _random_case(rng, angle_scale=angle_scale, psi_zero=psi_zero)
        x = rigid_body_state(P0, ideal)
        xdot = F0(x, forces, body_disturbance(dist))[0].full().ravel()
        ref = EQ3(ideal[:6].tolist() + ideal[6:].tolist(), np.array(rotor_allocation(
            VEH.arm_length, VEH.drag_coefficient)) @ forces, dist)
        assert np.max(np.abs(xdot[3:6] - ref[:3])) < 1e-12
        assert np.max(np.abs(xdot[0:3] - ideal[6:9])) == 0.0


def test_angular_acceleration_is_eq3_where_eq3_is_exact():
    """θ = ψ = 0 and zero rates (any φ): the rigid body's (φ̈, θ̈, ψ̈) is Eq. 3's to 1e-12 rad/s²."""
    rng = np.random.default_rng(12)
    M = np.array(rotor_allocation(VEH.arm_length, VEH.drag_coefficient))
    for _ in range(200):
        ideal, forces, dist = _random_case(rng, angle_scale=1.3, rates=False)
        ideal[4] = 0.0
        x = rigid_body_state(P0, ideal)
        acc, rates = (a.full().ravel() for a in EULER_ACC(x, forces, body_disturbance(dist)))
        ref = EQ3(ideal.tolist(), M @ forces, dist)
        assert np.max(np.abs(rates)) < 1e-15
        assert np.max(np.abs(acc - ref[3:])) < 1e-12


def test_angular_acceleration_differs_from_eq3_by_the_stated_terms():
    """θ = ψ = 0 with rates: Eq. 3's ω×Jω terms carry the opposite sign, and Ẇė is added.

    φ̈ = (τ_φ + (J_z − J_y) θ̇ψ̇)/J_x + θ̇ψ̇, θ̈ = (τ_θ + (J_x − J_z) φ̇ψ̇)/J_y − φ̇ψ̇,
    ψ̈ = (τ_ψ + (J_y − J_x) φ̇θ̇)/J_z + φ̇θ̇, to 1e-12 rad/s².
    """
    rng = np.random.default_rng(13)
    M = np.array(rotor_allocation(VEH.arm_length, VEH.drag_coefficient))
    jx, jy, jz = VEH.inertia
    worst_eq3_gap = 0.0
    for _ in range(200):
        ideal, forces, dist = _random_case(rng, angle_scale=1.3)
        ideal[4] = 0.0
        x = rigid_body_state(P0, ideal)
        acc = EULER_ACC(x, forces, body_disturbance(dist))[0].full().ravel()
        tau = (M @ forces)[1:] + dist[3:]
        dp, dt, ds = ideal[9:]
        expected = [(tau[0] + (jz - jy) * dt * ds) / jx + dt * ds,
                    (tau[1] + (jx - jz) * dp * ds) / jy - dp * ds,
                    (tau[2] + (jy - jx) * dp * dt) / jz + dp * dt]
        assert np.max(np.abs(acc - expected)) < 1e-12
        eq3 = EQ3(ideal.tolist(), M @ forces, dist)[3:]
        worst_eq3_gap = max(worst_eq3_gap, float(np.max(np.abs(acc - eq3))))
    assert worst_eq3_gap > 0.1            # rad/s²: the terms are real, not rounding


def test_rotor_gyroscopic_moment_is_eq3s_with_signed_rotor_speed_sum():
    """With J_r > 0, the rigid body adds −J_r Ω_n θ̇/J_x to φ̈ and +J_r Ω_n φ̇/J_y to θ̈ (θ = ψ = 0),
    Eq. 3's terms, with Ω_n = −ω_1 + ω_2 − ω_3 + ω_4 (spin about z_B), to 1e-12 rad/s²."""
    P = RigidBodyParameters.from_design(DESIGN, rotor_inertia=3e-5)
    f = rigid_body_function(P)
    acc_with, acc_without = _euler_acceleration_function(f), EULER_ACC
    rng = np.random.default_rng(17)
    for _ in range(50):
        ideal, forces, dist = _random_case(rng, angle_scale=1.3)
        ideal[4] = 0.0
        x = rigid_body_state(P, ideal)
        gap = (acc_with(x, forces, dist)[0] - acc_without(x, forces, dist)[0]).full().ravel()
        omega_n = float(np.dot([-1, 1, -1, 1], np.sqrt(forces / P.thrust_coefficient)))
        expected = [-P.rotor_inertia * omega_n * ideal[10] / P.inertia[0],
                    P.rotor_inertia * omega_n * ideal[9] / P.inertia[1], 0.0]
        assert np.max(np.abs(gap - expected)) < 1e-12


# --------------------------------------------------------------------------- (2) hover

@pytest.mark.parametrize("tau_m", [0.0, 0.02])
def test_hover_is_an_equilibrium(tau_m):
    """ω_i = √(m g / (4 k_f)), level, at rest: every derivative is 0 (1e-13)."""
    P = RigidBodyParameters.from_design(DESIGN, motor_time_constant=tau_m, mass_error=0.2,
                                        linear_drag=(0.1, 0.1, 0.2))
    f = rigid_body_function(P)
    x = hover_state(P, position=(1.0, -2.0, 3.0), psi=0.7)
    assert x[13] == pytest.approx(math.sqrt(P.mass * P.g / (4 * P.thrust_coefficient)), rel=1e-15)
    xdot = f(x, [P.mass * P.g / 4] * 4, [0.0] * 6)[0].full().ravel()
    assert np.max(np.abs(xdot)) < 1e-13


# --------------------------------------------------------------------------- (3) kinematics

def test_quaternion_angle_round_trip_and_convention():
    """Angles → q → angles to 1e-12 rad; R(q) = R_x(−φ)R_y(−θ)R_z(−ψ); Euler rates round trip."""
    rng = np.random.default_rng(14)

    def rx(a):
        return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])

    def ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    for _ in range(500):
        ang = [rng.uniform(-3.1, 3.1), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1)]
        rates = rng.normal(0, 2, 3)
        q = quaternion_from_angles(*ang)
        assert abs(np.linalg.norm(q) - 1.0) < 1e-15
        assert np.max(np.abs(rotation_matrix(q) - rx(-ang[0]) @ ry(-ang[1]) @ rz(-ang[2]))) < 1e-15
        w = body_rates_from_euler_rates(ang, rates)
        y = measurement_from_quaternion(1.7 * q, w)          # any norm: homogeneous R
        assert np.max(np.abs(np.array(y[:3]) - ang)) < 1e-12
        assert np.max(np.abs(np.array(y[3:]) - rates)) < 1e-12 / math.cos(ang[1])
        assert np.max(np.abs(euler_rates_from_body_rates(ang, w) - rates)) < 1e-12 / math.cos(ang[1])
        # a state through rigid_body_state and back
        ideal = np.concatenate([rng.normal(0, 1, 3), ang, rng.normal(0, 1, 3), rates])
        assert np.max(np.abs(ideal_state(rigid_body_state(P0, ideal)) - ideal)) < 1e-11


def test_euler_rates_are_the_time_derivative_of_the_angles():
    """The kinematic matrix: d/dt of the measured angles along q̇ = ½ q ⊗ (0, ω) is the measured rate."""
    q, w = ca.SX.sym("q", 4), ca.SX.sym("w", 3)
    x = ca.vertcat(ca.SX.zeros(6), q, w, ca.SX.zeros(4))
    qdot = F0(x, [0.0] * 4, [0.0] * 6)[0][6:10]
    y = measurement_expressions(q, w)
    check = ca.Function("check", [q, w], [ca.jtimes(y[:3], q, qdot) - y[3:]])
    rng = np.random.default_rng(15)
    for _ in range(200):
        ang = [rng.uniform(-3.1, 3.1), rng.uniform(-1.4, 1.4), rng.uniform(-3.1, 3.1)]
        err = check(quaternion_from_angles(*ang), rng.normal(0, 2, 3)).full()
        assert np.max(np.abs(err)) < 1e-12


# --------------------------------------------------------------------------- (4) sign of rotation

@pytest.mark.parametrize("axis", [0, 1, 2])
def test_small_torque_rotates_the_way_the_convention_says(axis):
    """From hover, +τ on one axis (Eq. 1 forces), RK4 at 1 ms for 2 s: that angle grows as ½ τ/J t².

    The body rate about the same body axis is negative: the applied moment is −τ.
    """
    tau = [0.0, 0.0, 0.0]
    tau[axis] = 1e-4                                          # N·m
    forces = np.array(rotor_forces(VEH.mass * VEH.g, *tau, VEH.arm_length, VEH.drag_coefficient))
    x = _rk4(F0, ca.DM(hover_state(P0)), forces, [0.0] * 6, 1e-3, 2000).full().ravel()
    y = ideal_state(x)
    expected = 0.5 * tau[axis] / VEH.inertia[axis] * 2.0**2
    assert y[3 + axis] == pytest.approx(expected, rel=1e-9)
    assert np.max(np.abs(np.delete(y[3:6], axis))) < 1e-12
    assert x[10 + axis] < 0.0
    assert abs(np.linalg.norm(x[6:10]) - 1.0) < 1e-12
    # Eq. 3: ẍ = −u sin θ / m, ÿ = u cos θ sin φ / m
    if axis == 0:
        assert y[1] > 1e-4
    if axis == 1:
        assert y[0] < -1e-4


# --------------------------------------------------------------------------- (5) motors

def test_motor_lag_reaches_63_percent_at_tau_m():
    """A rotor-speed step through ω̇ = (ω_cmd − ω)/τ_m: 1 − e⁻¹ of the step at t = τ_m (1e-9)."""
    tau_m = 0.02
    P = RigidBodyParameters.from_design(DESIGN, motor_time_constant=tau_m)
    f = rigid_body_function(P)
    x0 = hover_state(P)
    hover_force = P.mass * P.g / 4
    forces = [1.44 * hover_force, hover_force, hover_force, hover_force]     # ω_cmd = 1.2 ω_h
    x = _rk4(f, ca.DM(x0), forces, [0.0] * 6, tau_m / 400, 400).full().ravel()
    w0 = P.hover_rotor_speed
    assert (x[13] - w0) / (1.2 * w0 - w0) == pytest.approx(1 - math.exp(-1), abs=1e-9)
    assert np.max(np.abs(x[14:17] - w0)) < 1e-12


def test_rotor_speed_limits_and_instant_motors():
    """ω_cmd is clipped to [ω_min, ω_max]; with τ_m = 0 the thrust speed is the clipped command."""
    P = RigidBodyParameters.from_design(DESIGN, rotor_speed_min=100.0, rotor_speed_max=500.0)
    f = rigid_body_function(P)
    speeds = f(hover_state(P), [-1.0, 0.0, P.thrust_coefficient * 300.0**2, 1e3], [0.0] * 6)[1]
    assert np.allclose(speeds.full().ravel(), [100.0, 100.0, 300.0, 500.0], rtol=1e-14, atol=0)
    assert RigidBodyParameters.from_design(
        paper_design()).rotor_speed_max == math.inf          # Table 1 has no per-rotor limit


# --------------------------------------------------------------------------- geometry, parameters

@pytest.mark.parametrize("geometry", ["plus", "x"])
def test_allocation_matrix_is_the_plants_moment(geometry):
    """At zero rates J ω̇ = −(allocation_matrix F)[τ]; for ``plus`` it is Eq. 1 exactly."""
    P = RigidBodyParameters.from_design(DESIGN, geometry=geometry, com_offset=(0.01, -0.02, 0.03),
                                        inertia_error=(0.1, -0.1, 0.05), arm_length_error=0.05)
    f = rigid_body_function(P)
    rng = np.random.default_rng(16)
    M = allocation_matrix(P)
    for _ in range(50):
        forces = rng.uniform(0.5, 5.0, 4)
        wdot = f(hover_state(P), forces, [0.0] * 6)[0].full().ravel()[10:13]
        assert np.max(np.abs(np.array(P.inertia) * wdot + (M @ forces)[1:])) < 1e-12
    if geometry == "plus":
        assert np.array_equal(allocation_matrix(P0), np.array(rotor_allocation(VEH.arm_length,
                                                                               VEH.drag_coefficient)))


def test_parameters_from_design_and_bad_input():
    P = RigidBodyParameters.from_design(DESIGN, mass_error=-0.1, inertia_error=0.2,
                                        motor_time_constant=0.005)
    assert P.mass == pytest.approx(0.9 * VEH.mass, rel=1e-15)
    assert P.inertia == pytest.approx(tuple(1.2 * j for j in VEH.inertia), rel=1e-15)
    assert P.torque_coefficient == pytest.approx(VEH.drag_coefficient * P.thrust_coefficient, rel=1e-15)
    for kwargs, field_name in [({"mass_error": -1.0}, "mass_error"), ({"geometry": "h"}, "geometry"),
                               ({"motor_time_constant": -0.01}, "motor_time_constant"),
                               ({"inertia": (1.0, 2.0)}, "inertia"), ({"lag": 1.0}, "lag"),
                               ({"rotor_speed_max": 0.0}, "rotor_speed_max")]:
        with pytest.raises(ConfigError) as err:
            RigidBodyParameters.from_design(DESIGN, **kwargs)
        assert err.value.field == field_name


# --------------------------------------------------------------------------- closed loop

def _textbook_measurement(q, w):
    """Textbook ZYX angles of the body-to-world rotation, R = R_z(ψ)R_y(θ)R_x(φ), and their rates."""
    R = rotation_matrix(q)
    phi = ca.atan2(R[2, 1], R[2, 2])
    theta = ca.atan2(-R[2, 0], ca.sqrt(R[2, 1] ** 2 + R[2, 2] ** 2))
    psi = ca.atan2(R[1, 0], R[0, 0])
    sf, cf, tt = ca.sin(phi), ca.cos(phi), ca.tan(theta)
    return ca.vertcat(phi, theta, psi, w[0] + sf * tt * w[1] + cf * tt * w[2], cf * w[1] - sf * w[2],
                      (sf * w[1] + cf * w[2]) / ca.cos(theta))


def _fly_hover(textbook: bool, seconds: float = 5.0) -> np.ndarray:
    """The paper's continuous controller (Eqs. 13–16) on the rigid body, RK4 at 1 ms, from a near-hover.

    ``textbook``: measure textbook angles and apply M_B = +τ (forces of −τ through Eq. 1).
    Returns the measured Eq. 3 state over time (12 × steps).
    """
    model = build_controller(DESIGN.absorber_counts(),
                             attitude_reference=DESIGN.controller.attitude_reference)
    X = ca.SX.sym("X", 17 + len(model.xi))
    x, xi = X[:17], X[17:]
    ang = (_textbook_measurement if textbook else measurement_expressions)(x[6:10], x[10:13])
    y = ca.vertcat(x[0:3], ang[0:3], x[3:6], ang[3:6])
    mapping = dict(design_substitutions(model, DESIGN))
    mapping.update({s: y[i] for i, s in enumerate(model.y)})
    mapping.update(dict.fromkeys(model.r, 0.0))                     # hold the origin, ψ* = 0
    mapping.update({s: xi[i] for i, s in enumerate(model.xi)})
    memo: dict = {}
    u = [to_casadi(sp.sympify(o), mapping, _memo=memo) for o in model.outputs]
    if textbook:
        u = [u[0], -u[1], -u[2], -u[3]]
    forces = ca.vertcat(*rotor_forces(*u, VEH.arm_length, VEH.drag_coefficient))
    xi_dot = ca.vertcat(*[to_casadi(sp.sympify(e), mapping, _memo=memo) for e in model.xi_dot])
    rhs = ca.Function("rhs", [X], [ca.vertcat(F0(x, forces, ca.DM.zeros(6))[0], xi_dot)])
    h = 1e-3
    k1 = rhs(X)
    k2 = rhs(X + h / 2 * k1)
    k3 = rhs(X + h / 2 * k2)
    k4 = rhs(X + h * k3)
    n = round(seconds / h)
    step = ca.Function("step", [X], [X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    start = rigid_body_state(P0, [0, 0, 0, 1e-4, -1e-4, 1e-5, 1e-3, -1e-3, 1e-3, 0, 0, 0])
    path = step.mapaccum(n)(np.concatenate([start, np.zeros(len(model.xi))]))
    return ca.Function("y", [X], [y]).map(n)(path).full()


def test_paper_controller_holds_hover_on_the_rigid_body_only_in_this_convention():
    """Near-hover start, 5 s: with these angles and M_B = −τ the paper's loop settles (pose < 1e-3);
    textbook body-to-world ZYX angles with M_B = +τ diverge (non-finite or |angle| > 1 rad)."""
    ours = _fly_hover(textbook=False)
    assert np.all(np.isfinite(ours))
    assert np.max(np.abs(ours[:6, -1])) < 1e-3
    assert np.max(np.abs(ours[3:6])) < 2e-3
    textbook = _fly_hover(textbook=True)
    assert not np.all(np.isfinite(textbook)) or np.nanmax(np.abs(textbook[3:6])) > 1.0
