"""The closed-loop simulator: independent cross-checks, the paper's acceptance numbers, guards.

Tolerances (stated once, used below):

* RHS vs a hand-typed NumPy Eq. 3 / Eq. 13: 1e-9 relative (seeded random states).
* RK4 at 1 ms vs SciPy DOP853 (rtol 1e-10, atol 1e-12) on paper-2.1, t ∈ [25, 30] s
  (Lissajous tracking, attitude swinging ±0.7 rad, no switch, onset or limit inside):
  ≤ 1e-6 + 2e-5 × the state's largest |value| over the stretch, in SI units (the θ
  absorber rings at 50 rad/s since the torque limit acted at 9.42 s: RK4's phase error
  on it is ~1.1e-5 of its amplitude; every other state ≤ 1.5e-6).
* Sampled mode at 1 kHz vs continuous mode on paper-1 up to 18 s (smooth: before
  the ψ̇* jump of Eq. 21 at 6π s, no saturation): pose within 2e-3 m / rad, and
  the gap shrinks ~10× at 10 kHz (the ZOH error is O(T)).
* Mode c (the generated C step, double) vs sampled mode: ≤ 1e-9 in every recorded
  signal, SI units (~1e-12 measured); the CSV written by the CLI (10 significant
  digits) to 1e-9 absolute + 1e-9 relative.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.integrate import solve_ivp

from vdva_design.cli import main
from vdva_design.design import ConfigError, paper_design
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Disturbance, Noise, disturbance_values
from vdva_design.sim import closed_loop as closedloop
from vdva_design.sim.closed_loop import closed_loop
from vdva_design.sim.compiler import find_compiler
from vdva_design.sim.disturbance_signals import disturbance_parameters
from vdva_design.sim.loop_functions import (
    continuous_rhs,
    loop_deltas,
    numpy_rhs,
    plant_function,
    reference_function,
    step_function,
)
from vdva_design.sim.metrics import attenuation_db, compute_metrics, harmonic_amplitudes
from vdva_design.sim.simulate import TRAJECTORY_COLUMNS, SimulationError, scenario_design, simulate

# --------------------------------------------------------------------------- independent cross-checks

def test_plant_matches_hand_typed_eq_3():
    d = replace(paper_design(), vehicle=replace(paper_design().vehicle, rotor_inertia=3e-5,
                                                rotor_speed=40.0))
    f = plant_function(d)
    v = d.vehicle
    jx, jy, jz = v.inertia
    jr, om = v.rotor_inertia, v.rotor_speed
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.normal(size=12) * 0.5
        u = np.array([10.0, 0.1, -0.2, 0.05]) + rng.normal(size=4) * 0.1
        dist = rng.normal(size=6)
        phi, theta = x[3], x[4]
        dphi, dtheta, dpsi = x[9], x[10], x[11]
        acc = np.array([   # Eq. 3, typed from the paper
            (-u[0] * math.sin(theta) + dist[0]) / v.mass,
            (u[0] * math.cos(theta) * math.sin(phi) + dist[1]) / v.mass,
            (u[0] * math.cos(theta) * math.cos(phi) - v.mass * v.g + dist[2]) / v.mass,
            ((jy - jz) * dtheta * dpsi - jr * om * dtheta + u[1] + dist[3]) / jx,
            ((jz - jx) * dphi * dpsi + jr * om * dphi + u[2] + dist[4]) / jy,
            ((jx - jy) * dphi * dtheta + u[3] + dist[5]) / jz,
        ])
        got = np.asarray(f(x, u, dist)).ravel()
        assert np.allclose(got[:6], x[6:], rtol=0, atol=0)
        assert np.allclose(got[6:], acc, rtol=1e-9, atol=1e-12)


def test_closed_loop_rhs_thrust_and_absorber_match_hand_typed_law():
    """u of Eq. 13 with v_z of Eq. 14, saturated to [0, max_thrust], and η̈_z, at seeded
    random states (paper design), some within the thrust limit and some beyond it."""
    d = paper_design()
    s = get_scenario("paper-1")
    f = continuous_rhs(d, s)
    step = step_function(d, s)
    refs = reference_function(d, s, "continuous")
    p = np.asarray(disturbance_parameters(s, loop_deltas(d, s, "continuous")))
    m, g = d.vehicle.mass, d.vehicle.g
    lz = d.axes["z"]
    ab = lz.absorbers[0]
    rng = np.random.default_rng(7)
    raw = []
    for t, scale in ((0.5, 0.2), (3.0, 0.01), (5.5, 0.2), (5.5, 0.01)):
        x = np.zeros(f.size1_in(0))
        x[:12] = rng.normal(size=12) * scale
        x[12:] = rng.normal(size=x.size - 12) * scale / 4
        r = np.asarray(step(x, t, np.zeros(6), p, refs(t))[2]).ravel()[:12]   # aux: the references
        z_ref, dz_ref, ddz_ref = r[6:9]
        e, de = x[2] - z_ref, x[8] - dz_ref
        eta_z = x[12 + 4]          # η of z: third absorber (x, y, z order), position entry
        vz = -lz.beta0 * e - lz.beta1 * de + ab.stiffness * (eta_z - e)
        u = (m * ddz_ref + vz + m * g) / (math.cos(x[3]) * math.cos(x[4]))
        out = np.asarray(step(x, t, np.zeros(6), p, refs(t))[1]).ravel()
        raw.append(u)
        assert out[0] == pytest.approx(min(max(u, 0.0), d.controller.max_thrust), rel=1e-10)
        xdot = np.asarray(f(x, t, np.zeros(6))).ravel()
        assert xdot[12 + 5] == pytest.approx(-(ab.stiffness / ab.mass) * (eta_z - e), rel=1e-10)
    assert min(raw) > 0.0 and min(raw) < d.controller.max_thrust < max(raw)   # both cases


def test_rk4_agrees_with_dop853():
    s = get_scenario("paper-2.1")
    d = scenario_design(s)
    res = simulate(d, s)
    i0 = round(25.0 / s.step)
    i1 = i0 + round(5.0 / s.step)
    x = np.hstack([res.state, res.controller_state])
    sol = solve_ivp(numpy_rhs(d, s), (res.t[i0], res.t[i1]), x[i0],
                    method="DOP853", rtol=1e-10, atol=1e-12, t_eval=res.t[i0:i1 + 1])
    assert sol.success
    assert not res.status[i0:i1 + 1].any()           # no limit acts in the stretch
    err = np.abs(sol.y.T - x[i0:i1 + 1])
    bound = 1e-6 + 2e-5 * np.abs(x[i0:i1 + 1]).max(axis=0)
    assert np.all(err.max(axis=0) <= bound), err.max(axis=0) / bound
    assert np.abs(x[i0:i1 + 1, 3]).max() > 0.3     # the stretch is not trivial: φ swings


def test_vm_backend_matches_compiled():
    s = get_scenario("paper-1-disturbed", duration=1.2)
    s = replace(s, disturbances=(*s.disturbances, Disturbance("z", 0.5, 7.0, 0.3)))
    d = scenario_design(s)
    c = simulate(d, s, backend="c")
    vm = simulate(d, s, backend="vm")
    assert c.backend == "c" and vm.backend == "vm"
    assert np.allclose(c.state, vm.state, rtol=1e-12, atol=1e-12)
    assert np.allclose(c.inputs, vm.inputs, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------- acceptance

@pytest.fixture(scope="module")
def disturbed_hover():
    s = get_scenario("paper-1-disturbed")
    d = scenario_design(s)
    return simulate(d, s), simulate(d, replace(s, absorbers=False))


def test_paper_1_disturbed_attenuation(disturbed_hover):
    on, off = disturbed_hover
    att = attenuation_db(on, off, window=(35.0, 40.0))
    assert att["z"] >= 60.0
    assert att["x"] >= 40.0 and att["y"] >= 40.0
    assert att["phi"] > 40.0          # τ_φd at 100 rad/s since 5 s
    assert att["theta"] > 20.0 and att["psi"] > 0.0   # slower absorber modes (θ at 80, ψ at 30)
    m = compute_metrics(on, baseline=off)
    assert m.window == (35.0, 40.0)
    # regulation around (5, 6, 10) m as Figs. 6–7 show
    assert abs(on.pose[-1, 0] - 5.0) < 0.01 and abs(on.pose[-1, 1] - 6.0) < 0.01
    assert abs(on.pose[-1, 2] - 10.0) < 1e-6
    assert m.peak_tilt < 0.6 and m.peak_inputs["u"] < 20.0   # θ ≈ 0.57 rad: x moves 5 m in 3 s


def test_paper_1_disturbed_attenuation_in_sampled_mode():
    s = get_scenario("paper-1-disturbed")
    d = scenario_design(s)
    att = attenuation_db(simulate(d, s, "sampled"),
                         simulate(d, replace(s, absorbers=False), "sampled"))
    assert att["z"] >= 60.0 and att["x"] >= 40.0 and att["y"] >= 40.0


def test_absorbers_off_baseline_has_the_disturbance_in_it(disturbed_hover):
    _, off = disturbed_hover
    mask = off.window(35.0, 40.0)
    amp = harmonic_amplitudes(off.t[mask], off.error("x")[mask], [5.0])[0]
    # PD loop at 5 rad/s: |1 / (β0 − m Ω² + j β1 Ω)| = 1/|0.5 + 5j| ≈ 0.199 m per N, through θ
    assert 0.1 < amp < 0.4


def test_paper_2_3_beats_paper_2_2():
    s3, s2 = get_scenario("paper-2.3"), get_scenario("paper-2.2")
    r3 = simulate(scenario_design(s3), s3)
    r2 = simulate(scenario_design(s2), s2)
    assert r2.design.absorber_counts() == (0,) * 6 and r3.design.absorber_counts() == (1,) * 6
    m = compute_metrics(r3, baseline=r2)
    for axis in ("x", "y", "z", "psi"):
        assert m.attenuation(axis) > 20.0, (axis, m.attenuation(axis))
    # φ, θ: the paper's gains leave the absorber modes at 29.9 and 49.9 rad/s decaying
    # at only 0.018 and 0.030 1/s (Eq. 17 roots), so what excites them still rings by
    # 35–40 s: the onsets at 5 s / 20 s, and the Lissajous start at 9.42 s, where the
    # 5 N·m torque limit acts for 0.1 s (Eq. 13 asks for 45 N·m). φ: a few dB better than
    # without absorbers; θ: no better (−2 dB; 4.8 dB without the limit, which the paper's
    # run does not have).
    assert m.limits["reached"] == ["torque"] and 9.4 < m.limits["first_s"]["torque"] < 9.5
    assert 2.0 < m.attenuation("phi") < 20.0, m.attenuation("phi")
    assert -6.0 < m.attenuation("theta") < 2.0, m.attenuation("theta")
    assert np.abs(r3.error("x")[r3.window(35, 40)]).max() < 0.05


def test_paper_2_4_noise_is_reproducible():
    s = get_scenario("paper-2.4", duration=3.0)
    d = scenario_design(s)
    a, b = simulate(d, s), simulate(d, s)
    assert np.array_equal(a.state, b.state)
    assert np.abs(a.noise[:, 3:]).min() >= 0.125
    c = simulate(d, replace(s, noise=Noise(seed=99)))
    assert not np.array_equal(a.state, c.state)
    quiet = simulate(d, replace(s, noise=None))
    assert np.abs(a.pose[:, 3] - quiet.pose[:, 3]).max() > 1e-4   # noise reaches the vehicle


# --------------------------------------------------------------------------- sampled mode

def test_sampled_agrees_with_continuous_on_a_smooth_scenario():
    s = get_scenario("paper-1", duration=18.0)
    d = scenario_design(s)
    cont = simulate(d, s)
    samp = simulate(d, s, "sampled")
    assert samp.t.shape == cont.t.shape
    assert np.all(samp.status == 0)                        # no guard or saturation active
    assert np.abs(cont.pose - samp.pose).max() <= 2e-3
    assert np.abs(cont.pose[:, 2] - samp.pose[:, 2]).max() <= 1e-4


@pytest.mark.slow
@pytest.mark.parametrize(("name", "duration"), [("paper-1", 12.0), ("paper-2.1", 10.5)])
def test_sampled_gap_shrinks_with_the_period(name, duration):
    """paper-1: no limit acts; paper-2.1: the torque limit acts at 9.42 s in both modes (the
    same law's saturation: the gap through it is O(T), ≤ 5e-3 at 10 kHz, tests/test_saturation.py)."""
    s = get_scenario(name, duration=duration, step=1e-4)
    d = scenario_design(s)
    cont = simulate(d, s)
    gaps = []
    for rate in (1000.0, 10000.0):
        dr = replace(d, controller=replace(d.controller, rate=rate))
        samp = simulate(dr, s, "sampled")
        assert samp.status.any() == cont.status.any() == (name == "paper-2.1")
        k = round(samp.t[1] / s.step)
        gaps.append(np.abs(cont.pose[::k] - samp.pose).max())
    assert 5.0 < gaps[0] / gaps[1] < 20.0, gaps     # O(T)
    assert gaps[1] <= 5e-3, gaps


def test_sampled_substeps_and_grid():
    s = get_scenario("paper-1", duration=0.5, step=1e-3)
    d = scenario_design(s)
    d = replace(d, controller=replace(d.controller, rate=250.0))
    res = simulate(d, s, "sampled")
    assert res.t[1] == pytest.approx(4e-3)
    assert closed_loop(d, s, "sampled").substeps == 4
    assert res.t[-1] == pytest.approx(0.5)


def test_sampled_mode_records_the_steps_own_signals():
    """With the tilt limit active (status bit 3) the recorded θ*, φ* are the step's limited
    ones, not the continuous law's on the sampled state; v_x is the step's Eq. 14."""
    s = get_scenario("paper-1", duration=8.0)
    d = scenario_design(s)
    d = replace(d, controller=replace(d.controller, tilt_limit=0.02))
    res = simulate(d, s, "sampled")
    limited = (res.status & 8) > 0
    assert limited.sum() > 100
    assert np.abs(res.attitude_star).max() <= 0.02 + 1e-15
    assert np.abs(res.attitude_star[limited]).max(axis=1) == pytest.approx(0.02, abs=1e-15)
    loop = d.axes["x"]
    eta, deta = res.controller_state[:, 0], res.controller_state[:, 1]
    assert deta.shape == eta.shape
    e, de = res.error("x"), res.state[:, 6] - res.reference[:, 1]
    v_x = -loop.beta0 * e - loop.beta1 * de + loop.absorbers[0].stiffness * (eta - e)
    np.testing.assert_allclose(res.virtual_control[:, 0], v_x, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------- mode c

def _require_compiler():
    if find_compiler() is None:
        pytest.skip("mode c needs a C compiler")


def test_c_mode_equals_sampled_mode_with_noise_and_no_controller_state():
    """The generated C (double) in the loop equals sampled mode to ≤ 1e-9 on the noisy
    Lissajous case, also for a step without state (no absorber, no command filter).

    Noise Γ = 5 mrad: at the paper's Γ = 0.25 rad the torques saturate throughout and
    the loop amplifies last-bit differences (1e-15) to 1e-9 within 1.2 s.
    """
    _require_compiler()
    s = replace(get_scenario("paper-2.4", duration=3.0), noise=Noise(amplitude=0.005))
    d = scenario_design(s)
    bare = replace(d.without_absorbers(), controller=replace(d.controller, attitude_reference="none"))
    for design in (d, bare):
        samp, c = simulate(design, s, "sampled"), simulate(design, s, "c")
        assert c.mode == "c" and c.backend == "c" and c.t.shape == samp.t.shape
        assert c.controller_state.shape == samp.controller_state.shape
        assert np.abs(c.noise).max() > 0.0
        for name in ("state", "controller_state", "inputs", "attitude_star", "virtual_control",
                     "pose_ref"):
            np.testing.assert_allclose(getattr(c, name), getattr(samp, name), rtol=0, atol=1e-9,
                                       err_msg=name)
        np.testing.assert_array_equal(c.status, samp.status)


def test_c_mode_without_a_compiler_is_a_config_error(monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/vdva-cc")
    with pytest.raises(ConfigError, match="C compiler") as info:
        simulate(paper_design(), get_scenario("paper-1", duration=0.05), "c")
    assert info.value.field == "mode" and "--mode sampled" in str(info.value)


def test_c_mode_library_is_cached(tmp_path, monkeypatch):
    _require_compiler()
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    s = get_scenario("paper-1", duration=0.05)
    first, second = simulate(paper_design(), s, "c"), simulate(paper_design(), s, "c")
    assert not first.cache_hit and second.cache_hit and first.library == second.library
    assert first.library.parent == tmp_path / "vdva"


def test_cli_simulate_mode_c_agrees_with_sampled(tmp_path):
    """``vdva simulate --mode c --duration 2 --no-plots`` exits 0 and its trajectory.csv
    agrees with ``--mode sampled`` to 1e-9 (+ 1e-9 relative: the CSV's 10 digits)."""
    _require_compiler()
    tables = {}
    for mode in ("sampled", "c"):
        out = tmp_path / mode
        res = CliRunner().invoke(main, ["simulate", "--mode", mode, "--duration", "2",
                                        "--no-plots", "--out", str(out)])
        assert res.exit_code == 0, res.output
        tables[mode] = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert tables["c"].shape == tables["sampled"].shape == (2001, len(TRAJECTORY_COLUMNS))
    np.testing.assert_allclose(tables["c"], tables["sampled"], rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------------------- guards

def test_divergence_stops_with_the_time():
    s = get_scenario("paper-1", duration=6.0)
    # a 5 kN·m roll torque from t > 2 s: |e_φ| → 5000/β0 ≫ π/2, the vehicle flips
    s = replace(s, disturbances=(Disturbance("phi", 5000.0, 1e-3, 2.0, math.pi / 2),))
    with pytest.raises(SimulationError) as info:
        simulate(scenario_design(s), s)
    err = info.value
    assert 2.0 < err.time < 2.1
    assert "tilt past ±π/2" in err.reason and f"t = {err.time:.6g} s" in str(err)
    assert err.result.t[-1] < err.time
    assert np.all(np.abs(err.result.pose[:, 3]) < math.pi / 2)


@pytest.mark.parametrize("mode", ["continuous", "sampled", "c"])
def test_non_finite_state_stops_with_the_time(mode):
    if mode == "c" and find_compiler() is None:
        pytest.skip("mode c needs a C compiler")
    s = replace(get_scenario("paper-1", duration=3.0),
                disturbances=(Disturbance("x", 1e308, 1e-3, 1.0, math.pi / 2),))
    with pytest.raises(SimulationError) as info:
        simulate(scenario_design(s), s, mode)
    assert info.value.time == pytest.approx(1.001)
    assert "non-finite state (dx)" in info.value.reason
    assert np.all(np.isfinite(info.value.result.state))


def test_bad_input():
    d = paper_design()
    with pytest.raises(ConfigError):
        simulate(d, replace(get_scenario("paper-1"), duration=-1.0))
    with pytest.raises(ConfigError):
        simulate(d, replace(get_scenario("paper-1"), step=50.0))
    with pytest.raises(ConfigError, match="mode"):
        simulate(d, get_scenario("paper-1"), mode="hybrid")
    slow = replace(d, controller=replace(d.controller, rate=20.0))
    with pytest.raises(ConfigError):
        simulate(slow, get_scenario("paper-1", duration=0.01), "sampled")


# --------------------------------------------------------------------------- compile cache

def test_compiled_loop_is_cached_and_reused(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(closedloop, "_MEMO", {})
    s = get_scenario("paper-1", duration=0.1)
    first = closed_loop(paper_design(), s)
    assert first.backend == "c" and not first.cache_hit
    assert first.library.parent == tmp_path / "vdva"
    monkeypatch.setattr(closedloop, "_MEMO", {})        # a new process, same cache
    second = closed_loop(paper_design(), s)
    assert second.cache_hit and second.library == first.library
    assert len(list((tmp_path / "vdva").glob("*.so"))) == 1


def test_falls_back_to_the_vm_without_a_compiler(monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/vdva-cc")
    monkeypatch.setattr(closedloop, "_MEMO", {})
    s = get_scenario("paper-1", duration=0.05)
    loop = closed_loop(paper_design(), s)
    assert loop.backend == "vm" and "no C compiler" in loop.note
    with pytest.raises(RuntimeError, match="no C compiler"):
        closed_loop(paper_design(), s, backend="c")
    assert simulate(paper_design(), s).backend == "vm"


# --------------------------------------------------------------------------- design variants

def test_zero_feedforward_attitude_reference_in_both_modes():
    s = get_scenario("paper-1", duration=12.0)
    d = scenario_design(s)
    d = replace(d, controller=replace(d.controller, attitude_reference="none"))
    cont = simulate(d, s)
    samp = simulate(d, s, "sampled")
    assert cont.controller_state.shape[1] == 12             # no filter states
    # without the filter the loops track θ*, φ* of Eqs. 15–16 themselves
    assert np.array_equal(cont.pose_ref[:, 3], cont.attitude_star[:, 1])
    assert abs(cont.pose[-1, 0] - 5.0) < 0.05 and abs(samp.pose[-1, 0] - 5.0) < 0.05
    assert np.abs(cont.pose - samp.pose).max() < 5e-3


def test_two_absorbers_on_one_axis_reject_both_frequencies():
    from vdva_design.design import Absorber

    base = paper_design()
    m = base.vehicle.mass
    z2 = replace(base.axes["z"], absorbers=(Absorber(10.0, m / 2), Absorber(20.0, m / 2)))
    d = base.with_axes({**base.axes, "z": z2})
    s = replace(get_scenario("paper-1", duration=14.0),
                disturbances=(Disturbance("z", 1.0, 10.0, 2.0), Disturbance("z", 1.0, 20.0, 2.0)),
                metrics_window=(10.0, 14.0))
    on = simulate(d, s)
    off = simulate(d, replace(s, absorbers=False))
    m_on = compute_metrics(on, baseline=off)
    assert on.controller_state.shape[1] == 14 + 4
    assert m_on.axes["z"].attenuation_db[10.0] > 40.0
    assert m_on.axes["z"].attenuation_db[20.0] > 40.0


def test_falls_back_to_the_vm_when_the_cache_is_unwritable(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))     # cache_dir() cannot be created
    monkeypatch.setattr(closedloop, "_MEMO", {})
    s = get_scenario("paper-1", duration=0.05)
    loop = closed_loop(paper_design(), s)
    assert loop.backend == "vm" and "C backend unavailable" in loop.note
    with pytest.raises(OSError):
        closed_loop(paper_design(), s, backend="c")


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["continuous", "sampled", "c"])
@pytest.mark.parametrize("name", ["paper-1", "paper-1-disturbed", "paper-2.1", "paper-2.2",
                                  "paper-2.3", "paper-2.4"])
def test_every_preset_runs_to_the_end(name, mode):
    if mode == "c":
        _require_compiler()
    s = get_scenario(name)
    res = simulate(scenario_design(s), s, mode)
    assert res.t[-1] == pytest.approx(40.0)
    m = compute_metrics(res)
    assert m.peak_tilt < 1.2                                  # inside the tilt limit
    assert m.axes["z"].rms < 0.05 and m.axes["x"].rms < 0.1   # tracking holds, even with noise


# --------------------------------------------------------------------------- runtime parameters

@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_one_loop_flies_every_draw_of_the_disturbances_and_the_vehicle(monkeypatch, mode):
    """Ω, A, phase, start and the true vehicle are runtime parameters of one compiled loop."""
    monkeypatch.setattr(closedloop, "_MEMO", {})
    s = get_scenario("paper-1-disturbed", duration=1.0)
    d = scenario_design(s)
    rigid = PlantSpec("rigid-body", mass_error=0.05)    # (the paper's gains diverge sampled)
    plants = (None, rigid) if mode == "continuous" else (None,)
    for plant in plants:
        # the rigid body under all six disturbances at once from 0.2 s, at 0.3× or more,
        # diverges in both modes with its thrust and torques at their limits (unlimited,
        # the continuous law asked for 1.9 kN): its draw is 0.1×
        scale = 1.3 if plant is None else 0.1
        moved = tuple(replace(x, amplitude=scale * x.amplitude, omega=1.02 * x.omega, phase=0.3,
                              start=0.2) for x in s.disturbances)
        s2 = replace(s, disturbances=moved)
        first = simulate(d, s, mode, plant=plant)
        second = simulate(d, s2, mode, plant=plant and replace(plant, mass_error=-0.05))
        # the recorded disturbances are the drawn ones (angle addition vs sin: ≤ 1e-12 N)
        for res, sc in ((first, s), (second, s2)):
            assert np.abs(res.disturbance - disturbance_values(sc, res.t).T).max() <= 1e-12
        assert np.abs(first.state - second.state).max() > 1e-6
    assert len(closedloop._MEMO) == len(plants)      # one loop per plant structure
    monkeypatch.setattr(closedloop, "_MEMO", {})
    alone = simulate(d, s2, mode, plant=plant and replace(plant, mass_error=-0.05))
    assert np.array_equal(alone.state, second.state)
