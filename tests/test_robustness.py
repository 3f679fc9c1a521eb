"""Delay margin and motor-lag limit (vdva_design.analysis.robustness) against independent computations.

* python-control alone: L(s) from the gains (tf products), the half-sample delay as
  a Padé(3,3) approximant, the lag 1/(τ s + 1), closed by ``ct.feedback``, realised
  as a state space, stability from the eigenvalues of its A;
* the exact sampled-data loop (no T/2 approximation): plant and motor lag under a
  zero-order hold, absorbers stepped exactly, stability from the spectral radius;
* (slow) the independent rigid-body plant (:mod:`vdva_design.sim.rigid_body`, rotors with
  ω̇ = (ω_cmd − ω)/τ_m) flown under the attitude and altitude laws of Eq. 14 at 1 kHz.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

from vdva_design.analysis.delay_margin import delay_margin, lag_limit
from vdva_design.analysis.linear_loop import loop_matrices
from vdva_design.analysis.margins import loop_margins, loop_polynomials
from vdva_design.analysis.robustness import axis_robustness, design_robustness
from vdva_design.analysis.sampled_lag import sampled_lag_radius
from vdva_design.design import AXES, Absorber, AxisLoop, ConfigError, paper_design
from vdva_design.model.absorber_zoh import absorber_zoh_update
from vdva_design.model.rotors import rotor_forces
from vdva_design.sim.rigid_body import ideal_state, rigid_body_function, rigid_body_state
from vdva_design.sim.rigid_body_parameters import RigidBodyParameters
from vdva_design.tuning.tune import tune

#: The 0.5 kg sample vehicle (examples/quad-500g.toml).
SMALL_INERTIA = (2.3e-3, 2.3e-3, 4.0e-3)
#: Absorber frequencies of that design, rad/s (None: a PD axis).
SMALL_OMEGAS = {"x": 5.0, "y": None, "z": 12.0, "phi": 60.0, "theta": None, "psi": None}


def _loop_tf(design, axis) -> ct.TransferFunction:
    """L(s) = C(s)/(M s²) built from the gains by python-control tf arithmetic."""
    loop = design.axes[axis]
    M = design.vehicle.axis_inertia(axis)
    s = ct.tf("s")
    C = loop.beta0 + loop.beta1 * s
    for ab in loop.absorbers:
        C = C + ab.stiffness * s**2 / (s**2 + ab.omega**2)
    return C / (M * s**2)


def _stable(design, axis, tau, order=3) -> bool:
    """Closed loop of e^{−sT/2} (Padé) · L · 1/(τ s + 1): every eigenvalue of A in Re < 0."""
    num, den = ct.pade(0.5 / design.controller.rate, order)
    G = _loop_tf(design, axis) * ct.tf(num, den) * ct.tf([1.0], [tau, 1.0])
    A = ct.ss(ct.feedback(G, 1)).A
    return bool(np.max(np.linalg.eigvals(A).real) < 0)


def _bisect_tau(design, axis, steps=10) -> float:
    """The largest stable lag by doubling then bisection on :func:`_stable`, s (±1e-3 relative)."""
    lo, hi = 0.0, 1e-3
    while _stable(design, axis, hi):
        lo, hi = hi, 2.0 * hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _stable(design, axis, mid) else (lo, mid)
    return 0.5 * (lo + hi)


@cache
def small_design():
    """The 0.5 kg vehicle with absorbers on x, z, φ (φ at 60 rad/s), tuned by ``optimal``."""
    base = paper_design()
    vehicle = replace(base.vehicle, mass=0.5, inertia=SMALL_INERTIA, arm_length=0.17,
                      drag_coefficient=0.012)
    axes = {}
    for a in AXES:
        M, ratio = vehicle.axis_inertia(a), vehicle.axis_inertia(a) / base.vehicle.axis_inertia(a)
        w = SMALL_OMEGAS[a]
        axes[a] = AxisLoop(base.axes[a].beta0 * ratio, base.axes[a].beta1 * ratio,
                           () if w is None else (Absorber(omega=w, mass=M / 2.0),))
    controller = replace(base.controller, rate=1000.0, max_thrust=12.0, max_torque=(0.5, 0.5, 0.2))
    design = replace(base, name="quad-500g", vehicle=vehicle, axes=axes, controller=controller)
    return tune(design, "optimal").design


@cache
def paper_optimal():
    return tune(paper_design(), "optimal").design


# --------------------------------------------------------------------------- (a) τ_max


@pytest.mark.parametrize("which, axis", [
    ("paper", "x"), ("paper", "phi"), ("small", "phi"), ("paper-pd", "theta"),
    pytest.param("paper", "z", marks=pytest.mark.slow),
    pytest.param("paper", "psi", marks=pytest.mark.slow),
    pytest.param("small", "z", marks=pytest.mark.slow)])
def test_tau_max_agrees_with_pade_state_space_bisection(which, axis):
    """Exact-delay D-decomposition vs. Padé(3,3) eigenvalue bisection: within 2 %."""
    design = {"paper": paper_design, "small": small_design,
              "paper-pd": lambda: paper_design().without_absorbers()}[which]()
    r = axis_robustness(design, axis)
    assert r.tau_max == pytest.approx(_bisect_tau(design, axis), rel=0.02)
    assert r.tau_max_pd == pytest.approx(_bisect_tau(design.without_absorbers(), axis), rel=0.02)


@pytest.mark.parametrize("which, axis", [("paper", "phi"), ("paper", "theta"), ("small", "phi"),
                                         ("small", "x"), ("optimal", "phi")])
def test_stable_just_below_tau_max_unstable_just_above(which, axis):
    """Monotonicity at the limit, by the independent realisation: ±1 % around τ_max."""
    design = {"paper": paper_design, "small": small_design, "optimal": paper_optimal}[which]()
    r = axis_robustness(design, axis)
    assert 0 < r.tau_max < math.inf
    assert _stable(design, axis, 0.99 * r.tau_max)
    assert not _stable(design, axis, 1.01 * r.tau_max)
    pd = design.without_absorbers()
    assert _stable(pd, axis, 0.99 * r.tau_max_pd)
    assert not _stable(pd, axis, 1.01 * r.tau_max_pd)


def test_pd_lag_limit_without_delay_is_beta1_over_beta0():
    """M τ s³ + M s² + β1 s + β0 is Hurwitz iff τ < β1/β0: the closed form, rel 1e-9."""
    for design in (paper_design(), small_design()):
        pd = design.without_absorbers()
        for a in AXES:
            loop = pd.axes[a]
            tau, w = lag_limit(loop_polynomials(pd, a), 0.0)
            assert tau == pytest.approx(loop.beta1 / loop.beta0, rel=1e-9)
            # there the s³ polynomial has its roots ±j√(β0/M)
            M = pd.vehicle.axis_inertia(a)
            assert w == pytest.approx(math.sqrt(loop.beta0 / M), rel=1e-6)


def test_delay_beyond_the_margin_leaves_no_lag():
    """A delay past the delay margin makes τ_max = 0; a rate that slow fails covers(0)."""
    lp = loop_polynomials(paper_design(), "phi")
    dm, _ = delay_margin(lp)
    assert lag_limit(lp, 1.01 * dm)[0] == 0.0
    assert lag_limit(lp, 0.99 * dm)[0] > 0.0
    slow = replace(paper_design(), controller=replace(paper_design().controller, rate=150.0))
    r = axis_robustness(slow, "phi")
    assert r.delay_margin_left < 0 and r.tau_max == 0.0 and not r.covers(0.0)


# --------------------------------------------------------------------------- (b) delay margin


@pytest.mark.parametrize("which", ["paper", "small", "optimal"])
def test_delay_margin_agrees_with_python_control_margins(which):
    """min over crossovers of (PM mod 360°)/ω_gc, from ct.stability_margins: rel 1e-6."""
    design = {"paper": paper_design, "small": small_design, "optimal": paper_optimal}[which]()
    for a in AXES:
        for tau_m in (0.0, 0.003):
            L = _loop_tf(design, a) * ct.tf([1.0], [tau_m, 1.0])
            _gm, pm, _sm, _wpc, wgc, _wms = ct.stability_margins(L, returnall=True)
            expected = float(np.min(np.deg2rad(np.mod(pm, 360.0)) / wgc))
            r = axis_robustness(design, a, motor_time_constant=tau_m)
            assert r.delay_margin == pytest.approx(expected, rel=1e-6)
            assert r.delay_margin_left == pytest.approx(expected - 0.5e-3, rel=1e-6)


def test_delay_margin_without_lag_matches_loop_margins():
    """With τ_m = 0, the delay margin at the phase margin's crossover (one crossover: PM/ω_c)."""
    design = paper_design()
    m = loop_margins(design, "phi")
    r = axis_robustness(design, "phi")
    assert r.crossover == pytest.approx(m.crossover, rel=1e-9)
    assert r.delay_margin == pytest.approx(math.radians(m.phase_margin) / m.crossover, rel=1e-9)


# --------------------------------------------------------------------------- (c) absorbers cost phase


def test_absorbers_cost_motor_lag_on_the_small_vehicle():
    """Issue 11's vehicle: φ absorber at 60 rad/s, tuned optimal; numbers in ms, ±1 %.

    The φ loop tolerates 9.80 ms with the absorber, 58.2 ms with the same gains without
    it: a 5 ms motor passes, a 20 ms motor does not, while the PD baseline does.
    """
    r = axis_robustness(small_design(), "phi")
    assert r.tau_max < r.tau_max_pd and r.delay_margin < r.delay_margin_pd
    assert r.tau_max == pytest.approx(9.80e-3, rel=0.01)
    assert r.tau_max_pd == pytest.approx(58.2e-3, rel=0.01)
    assert r.covers(0.005) and not r.covers(0.020) and r.tau_max_pd > 0.020
    assert r.tau_cost == pytest.approx(r.tau_max_pd - r.tau_max)
    assert r.tau_limit == min(r.tau_max, r.tau_max_sampled, 0.93 * r.tau_max_vehicle)
    assert r.tau_limit < r.tau_max_sampled     # the hover loop binds: cascade and yaw
    assert r.tau_max_sampled == pytest.approx(9.756e-3, rel=0.01)   # exact sampled loop
    assert r.tau_max_pd_sampled > 0.020
    for a in ("x", "z"):                       # the other absorbers cost lag tolerance too
        ra = axis_robustness(small_design(), a)
        assert ra.tau_max < ra.tau_max_pd


def test_pd_axes_are_their_own_baseline():
    for a in ("y", "theta", "psi"):
        r = axis_robustness(small_design(), a)
        assert r.tau_max == r.tau_max_pd and r.delay_margin == r.delay_margin_pd


def test_design_robustness_every_axis_and_the_paper_numbers():
    """The paper's design: φ 4.32 ms (PD 4.68), θ 2.07 ms, ψ 4.92 ms, x 19.8 ms; ±1 %."""
    out = design_robustness(paper_design(), 0.002)
    assert tuple(out) == AXES
    assert all(r.motor_time_constant == 0.002 and r.sample_delay == 0.5e-3 for r in out.values())
    expected = {"x": 19.76e-3, "z": 15.46e-3, "phi": 4.323e-3, "theta": 2.066e-3, "psi": 4.920e-3}
    for a, tau in expected.items():
        assert out[a].tau_max == pytest.approx(tau, rel=0.01)
    assert out["phi"].tau_max_pd == pytest.approx(4.684e-3, rel=0.01)
    assert not out["phi"].covers(0.005)
    opt = design_robustness(paper_optimal())
    assert opt["phi"].tau_max == pytest.approx(5.250e-3, rel=0.01)
    assert opt["phi"].tau_max < opt["phi"].tau_max_pd


@pytest.mark.parametrize("bad", [-1e-3, math.nan, math.inf, "5 ms", True])
def test_bad_motor_time_constant_is_a_config_error(bad):
    with pytest.raises(ConfigError, match="motor_time_constant"):
        axis_robustness(paper_design(), "x", motor_time_constant=bad)


# --------------------------------------------------------------------------- exact sampled data


def _sampled_radius_with_lag(design, axis, tau) -> float:
    """Spectral radius of the loop sampled at the controller rate with the motor lag in the plant.

    Plant (e, ė, f): M ë = f, τ ḟ = v − f, v held over T (exact ZOH by expm); absorbers
    stepped exactly with e held (as :func:`vdva_design.analysis.checks.sampled_radius`).
    """
    A, _B, C = loop_matrices(design, axis)
    T, n, M = 1.0 / design.controller.rate, A.shape[0], design.vehicle.axis_inertia(axis)
    plant = np.zeros((4, 4))
    plant[0, 1], plant[1, 2], plant[2, 2], plant[2, 3] = 1.0, 1.0 / M, -1.0 / tau, 1.0 / tau
    E = expm(plant * T)
    Phi = np.zeros((n + 1, n + 1))                      # (e, ė, η_1, η̇_1, …, f)
    rows = [0, 1, n]
    for i, r in enumerate(rows):
        for j, c in enumerate(rows):
            Phi[r, c] += E[i, j]
        Phi[r, :n] += E[i, 3] * C[1]
    for k, ab in enumerate(design.axes[axis].absorbers):
        i = 2 + 2 * k
        for col, (eta, deta, e) in ((i, (1.0, 0.0, 0.0)), (i + 1, (0.0, 1.0, 0.0)),
                                    (0, (0.0, 0.0, 1.0))):
            h, dh = absorber_zoh_update(eta, deta, e, float(ab.omega), T)
            Phi[i, col] += float(h)
            Phi[i + 1, col] += float(dh)
    return float(np.max(np.abs(np.linalg.eigvals(Phi))))


@pytest.mark.parametrize("which, axis", [("small", "phi"), ("small", "z"), ("small", "x"),
                                         ("paper", "phi"), ("paper", "psi")])
def test_sampled_limit_against_an_expm_realisation(which, axis):
    """τ_max of the exact sampled loop: the expm realisation above is stable at −0.1 %,
    unstable at +0.1 %; the module's closed-form map equals it (1e-12); and the T/2
    estimate is within 2 % of it (5 % on the paper's ψ, crossing at ωT = 0.56).

    (Measured, ms: small φ 9.801 (T/2) vs 9.756 (sampled), z 55.53 vs 55.46, x 135.6 vs
    135.5; paper φ 4.323 vs 4.327, ψ 4.920 vs 5.158.)
    """
    design = {"paper": paper_design, "small": small_design}[which]()
    r = axis_robustness(design, axis)
    assert _sampled_radius_with_lag(design, axis, 0.999 * r.tau_max_sampled) < 1.0
    assert _sampled_radius_with_lag(design, axis, 1.001 * r.tau_max_sampled) > 1.0
    for tau in (1e-4, r.tau_max_sampled, 0.5):
        assert sampled_lag_radius(design, axis, tau) == pytest.approx(
            _sampled_radius_with_lag(design, axis, tau), rel=1e-12)
    rel = 0.05 if axis == "psi" else 0.02
    assert r.tau_max == pytest.approx(r.tau_max_sampled, rel=rel)
    pd = design.without_absorbers()
    assert _sampled_radius_with_lag(pd, axis, 0.999 * r.tau_max_pd_sampled) < 1.0
    assert _sampled_radius_with_lag(pd, axis, 1.001 * r.tau_max_pd_sampled) > 1.0


# --------------------------------------------------------------------------- (slow) rigid body


def _fly_attitude(design, tau_m, *, seconds=4.0, phi0=0.02, substeps=5):
    """Fly the rigid-body plant under Eq. 14's φ, θ, ψ, z laws from φ = ``phi0`` rad.

    Returns the largest |φ| over the last second (rad), or ``inf`` once |φ| > 1 rad.
    """
    P = RigidBodyParameters.from_design(design, motor_time_constant=tau_m)
    f = rigid_body_function(P)
    x = rigid_body_state(P, [0.0, 0.0, 1.0, phi0, 0.0, 0.0] + [0.0] * 6)
    T = 1.0 / design.controller.rate
    h = T / substeps
    index = {"z": (2, 8, 1.0), "phi": (3, 9, 0.0), "theta": (4, 10, 0.0), "psi": (5, 11, 0.0)}
    eta = {a: [[0.0, 0.0] for _ in design.axes[a].absorbers] for a in index}
    steps, last, dist = round(seconds / T), [], np.zeros(6)
    for k in range(steps):
        s = ideal_state(x)
        v = {}
        for a, (i, j, ref) in index.items():
            loop, e = design.axes[a], s[i] - ref
            v[a] = -loop.beta0 * e - loop.beta1 * s[j]
            for ab, st in zip(loop.absorbers, eta[a], strict=True):
                v[a] += ab.stiffness * (st[0] - e)
                st[:] = [float(q) for q in absorber_zoh_update(st[0], st[1], e, ab.omega, T)]
        u = (P.mass * P.g + v["z"]) / max(math.cos(s[3]) * math.cos(s[4]), 0.2)
        F = np.asarray(rotor_forces(u, v["phi"], v["theta"], v["psi"], design.vehicle.arm_length,
                                    design.vehicle.drag_coefficient), dtype=float).ravel()
        for _ in range(substeps):                       # RK4 with the forces held
            k1 = np.asarray(f(x, F, dist)[0]).ravel()
            k2 = np.asarray(f(x + h / 2 * k1, F, dist)[0]).ravel()
            k3 = np.asarray(f(x + h / 2 * k2, F, dist)[0]).ravel()
            k4 = np.asarray(f(x + h * k3, F, dist)[0]).ravel()
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not (np.all(np.isfinite(x)) and abs(s[3]) < 1.0):
            return math.inf
        if k >= steps - round(1.0 / T):
            last.append(abs(s[3]))
    return max(last)


@pytest.mark.slow
def test_rigid_body_flight_changes_at_tau_max():
    """The 0.5 kg vehicle on the rigid body: φ decays at 0.9 τ_max, diverges at 1.1 τ_max
    (τ_max = 9.8 ms), and the same gains without absorbers stay bounded at 20 ms."""
    design = small_design()
    tau = axis_robustness(design, "phi").tau_max
    assert _fly_attitude(design, 0.9 * tau) < 1e-3
    assert _fly_attitude(design, 1.1 * tau) > 0.1
    assert _fly_attitude(design.without_absorbers(), 0.020) < 1e-3
