"""``optimal`` against random search on seeded vehicles, and a tuner that never calls a failing
design passing.

The property: on every axis, no gain set drawn at random that meets every constraint that
counts decays faster than ``optimal``'s design of that axis (tolerance :data:`TOL`), and
where such a draw exists the tuner reports no failure on that axis. A draw replaces one axis
of ``optimal``'s design (the other axes are kept) and counts when it passes

* the design check on that axis: :meth:`AxisCheck.failures` empty (Hurwitz, margins,
  ≥ 20 dB rejection, sampled stability, the motor lag τ_m), and the check's time-scale
  separation of the vehicle (≥ 5);
* the constraints the tuner states it holds beyond the check: its default bounds
  (β1 ≤ M·ω_s/10), the kept-decay rule sampled at the controller rate, without and with the
  motor lag ``tuner_lag_factor``·τ_m (:func:`vdva_design.tuning.cascade.keeps_decay`: the
  tuner holds a stricter lag than the check), the position poles inside ω_att/s_min with
  the 1 % slack (:func:`position_pole_max`), the attitude pole floor with a lag
  (:func:`attitude_pole_floor`), and on an axis without absorbers the cascade's bandwidth
  (max |pole| ≤ :attr:`AxisTuning.bandwidth`: such an axis is placed at that bandwidth, not
  pushed to its fastest).

Draws that decay no faster than the tuned axis cannot be counterexamples and are not checked.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from vdva_design.analysis.checks import _check_axis, check_design
from vdva_design.config import design_from_dict
from vdva_design.design import AXES, AxisLoop
from vdva_design.model.coefficient_map import coefficient_map
from vdva_design.tuning.cascade import (
    attitude_bandwidth,
    attitude_pole_floor,
    keeps_decay,
    motor_lag,
    position_pole_max,
)
from vdva_design.tuning.resolve import resolve
from vdva_design.tuning.tune import tune

#: A random draw beats the tuner when it decays more than this fraction faster.
TOL = 0.02
#: Random draws per axis.
DRAWS = 300
#: Absorber layouts (axis → which frequency band each absorber is drawn from).
LAYOUTS = (
    {"z": ("z",), "phi": ("att",), "theta": ("att",)},                      # the 1.2 kg vehicle's
    {"x": ("pos",), "z": ("z",), "phi": ("att",)},                          # quad-500g's
    {"x": ("pos",), "y": ("pos",), "phi": ("att",), "theta": ("att",),
     "psi": ("yaw", "yaw2")},                                               # heavy-5kg's
    {"x": ("pos",), "y": ("pos",), "z": ("z", "z2"), "theta": ("att",), "psi": ("yaw",)},
)
#: Absorber frequency bands, rad/s (log-uniform).
BANDS = {"pos": (1.5, 5.0), "z": (8.0, 14.0), "z2": (18.0, 30.0), "att": (20.0, 80.0),
         "yaw": (6.0, 10.0), "yaw2": (13.0, 25.0)}


def _loguniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def vehicle(seed: int) -> dict:
    """A plausible seeded vehicle: mass 25 g–5 kg log-uniform, arm ∝ m^0.4, J_xy = r·m·l²
    (r 0.12–0.26, the range of the example vehicles in examples/), J_z 1.5–1.9 × J_xy, τ_m
    0–40 ms, rate 500 Hz or 1 kHz, one of :data:`LAYOUTS`."""
    rng = np.random.default_rng(seed)
    m = _loguniform(rng, 0.025, 5.0)
    arm = 0.17 * (m / 0.5) ** 0.4
    jxy = _loguniform(rng, 0.12, 0.26) * m * arm**2
    jz = jxy * rng.uniform(1.5, 1.9)
    tau = float(rng.uniform(0.0, 0.04))
    rate = 500.0 if rng.uniform() < 0.25 else 1000.0
    layout = LAYOUTS[int(rng.integers(len(LAYOUTS)))]
    axes = {a: {"absorbers": [{"omega": _loguniform(rng, *BANDS[b])} for b in layout.get(a, ())]}
            for a in AXES}
    torque = 40.0 * jxy
    return {"name": f"random-{seed}",
            "vehicle": {"mass": m, "inertia": [jxy, jxy, jz], "arm_length": arm,
                        "motor_time_constant": tau},
            "controller": {"rate": rate, "max_thrust": 2.5 * m * 9.81,
                           "max_torque": [torque, torque, 0.5 * torque]},
            "tuning": {"method": "optimal"}, "axes": axes}


@functools.cache
def tuned(seed: int):
    return tune(design_from_dict(vehicle(seed)), "optimal")


def _poles(design, axis, loop):
    cmap = coefficient_map(design, axis)
    return cmap.poles(cmap.theta_of(loop))


def _draw(rng, loop: AxisLoop) -> AxisLoop:
    """β0, β1 and each m_a log-uniform over ×/÷ 30 around ``loop``'s (Ω kept)."""
    def f():
        return _loguniform(rng, 1 / 30, 30)
    absorbers = tuple(type(a)(a.omega, a.mass * f()) for a in loop.absorbers)
    return AxisLoop(beta0=loop.beta0 * f(), beta1=loop.beta1 * f(), absorbers=absorbers)


def _counts(res, axis: str, loop: AxisLoop, alpha: float) -> bool:
    """Whether ``loop`` on ``axis`` meets every constraint that counts (module notes)."""
    d, t = res.design, res.axes[axis]
    trial = d.with_axes({**d.axes, axis: loop})
    mags = np.abs(_poles(d, axis, loop))
    b, lag = t.bounds, motor_lag(d)
    if (b.beta1_max is not None and loop.beta1 > b.beta1_max) or (
            b.beta0_min is not None and loop.beta0 < b.beta0_min):
        return False
    if t.bandwidth is not None and mags.max() > t.bandwidth * (1 + 1e-9):
        return False
    if not (keeps_decay(trial, axis, alpha) and (lag is None or keeps_decay(trial, axis, alpha, lag))):
        return False
    att = {a: _poles(trial, a, trial.axes[a]) for a in ("phi", "theta")}
    if axis in ("x", "y") and mags.max() > position_pole_max(attitude_bandwidth(att)):
        return False
    floor = attitude_pole_floor(d) if lag is not None else None
    if axis in ("phi", "theta") and floor is not None and mags.min() < floor:
        return False
    pos = max(float(np.abs(_poles(trial, a, trial.axes[a])).max()) for a in ("x", "y"))
    if attitude_bandwidth(att) / pos < 5.0:
        return False
    return not _check_axis(trial, axis, 20.0).failures()


def counterexamples(seed: int, draws: int = DRAWS) -> list[str]:
    """Every random draw that counts and beats ``optimal`` on its axis, one line each."""
    res = tuned(seed)
    out = []
    for i, axis in enumerate(AXES):
        t = res.axes[axis]
        beat = -math.inf if t.violated else (1 + TOL) * t.decay_rate
        rng = np.random.default_rng([seed, i])
        for _ in range(draws):
            loop = _draw(rng, t.loop)
            alpha = float(-np.max(_poles(res.design, axis, loop).real))
            if alpha > beat and _counts(res, axis, loop, alpha):
                out.append(f"seed {seed} {axis}: a draw decays at {alpha:.4g} 1/s, optimal "
                           f"{t.decay_rate:.4g} 1/s ({t.note}); β0 = {loop.beta0:.4g}, "
                           f"β1 = {loop.beta1:.4g}, m_a = {[a.mass for a in loop.absorbers]}")
                break
    return out


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow), 2])   # 1: ~15 s
def test_no_random_draw_beats_optimal(seed):
    assert counterexamples(seed, draws=100) == []


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(3, 23))
def test_no_random_draw_beats_optimal_on_twenty_vehicles(seed):
    assert counterexamples(seed) == []


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow), 2])   # 1: ~10 s
def test_a_tuned_design_with_no_failure_passes_the_check(seed):
    """``failures()`` empty ⇒ the design check passes (the tuner never calls a failing design
    passing); and every failure line names its axis and its binding constraint."""
    _agrees(tuned(seed), check_design(tuned(seed).design))


_V12 = """name = "v12"
[vehicle]
mass = 1.2
inertia = [0.012, 0.012, 0.022]
arm_length = 0.225
motor_time_constant = 0.03
[axes.x]
absorbers = []
[axes.y]
absorbers = []
[axes.z]
absorbers = [{ omega = 12.0 }]
[axes.phi]
absorbers = [{ omega = 40.0 }]
[axes.theta]
absorbers = [{ omega = 40.0 }]
[axes.psi]
absorbers = []
[tuning]
method = "optimal"
"""


@pytest.mark.slow        # about 10 s: a whole optimal vehicle
def test_a_slow_position_loop_is_not_failed_for_being_slow(tmp_path):
    """1.2 kg, τ_m = 30 ms, absorbers on z and φ, θ only: the position loops get the cascade's
    bandwidth ω_att/10 (the motor lag shapes φ, θ, not x, y). Under the paper's attitude law
    the per-axis optimum leaves the vehicle's hover loop (the yaw mixing φ and θ) unstable at
    τ_m; the tuner searches φ, θ again against it, and the whole check passes.

    Before the kept-decay rule the lag test was an absolute radius ρ ≤ 0.999, a speed floor
    of about 1 1/s at 1 kHz: x, y were stepped down to 0.0101 1/s and called failing."""
    path = tmp_path / "v12.toml"
    path.write_text(_V12)
    resolved = resolve(path)
    tuning = resolved.tuning
    for axis in ("x", "y"):
        t = tuning.axes[axis]
        assert t.decay_rate >= 0.5 and t.decay_rate == pytest.approx(t.bandwidth, rel=1e-9)
        assert "clipped" not in t.note and "sampled_stability" not in t.violated
        # the kept-decay rule holds; the check may still see the whole vehicle's hover loop
        assert "motor_lag" not in t.violated or "hover loop" in t.failure
    assert "motor_lag" in tuning.axes["phi"].binding
    assert any("hover_lag" in tuning.axes[a].binding for a in ("phi", "theta"))
    chk = check_design(resolved.design)
    _agrees(tuning, chk)
    assert tuning.failures() == [] and chk.passed, (tuning.failures(), chk.failures())


def test_the_slow_position_loops_pass_every_check_with_the_rigid_body_attitude_law(tmp_path):
    """The same vehicle with ``attitude_model = "rigid-body"`` (the yaw no longer mixes φ and
    θ): x, y at the cascade's 0.55 1/s, no failure line, every check passes."""
    path = tmp_path / "v12.toml"
    path.write_text(_V12.replace("[vehicle]", '[controller]\nattitude_model = "rigid-body"\n'
                                              "[vehicle]"))
    resolved = resolve(path)
    assert resolved.tuning.failures() == []
    assert check_design(resolved.design).passed, check_design(resolved.design).failures()
    assert min(resolved.tuning.axes[a].decay_rate for a in ("x", "y")) >= 0.5


def _agrees(tuning, chk):
    """The tuner's failures and the design check agree: no failure line ⇒ the check passes;
    every axis the check fails has a failure line naming its binding constraint."""
    lines = tuning.failures()
    assert lines or chk.passed, chk.failures()
    failing = {f.split(":")[0] for f in chk.failures()} & set(AXES)
    assert failing <= {f.split(":")[0] for f in lines}, (chk.failures(), lines)
    if not chk.separation >= chk.separation_min:
        assert any("separation" in t.violated for t in tuning.axes.values()), lines
    for line in lines:
        axis = line.split(":")[0]
        assert line.endswith(f"binding: {', '.join(tuning.axes[axis].violated)}")
        assert "FAILS" in tuning.axes[axis].note
