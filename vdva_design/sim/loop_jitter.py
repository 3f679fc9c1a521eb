"""Loop-timing jitter: the controller's period varies from step to step, the plant does not care.

Flight stacks report 1–1.5 % jitter on their rate loop's period. The generated step is
discretised for the nominal period T = 1/rate (its absorbers' cos Ω T, sin Ω T, the
estimator's and the command filter's constants); on the vehicle step k lasts T_k, so the
plant, the disturbance and the references move on by the true elapsed time while the step
advances its states as if T had passed. A narrow absorber turns this into phase noise
against the disturbance.

:func:`jitter_run` flies it: the sampled loop of :mod:`vdva_design.sim.loop_functions` (the
controller step of :func:`vdva_design.model.discrete_controller.discrete_controller`, its
outputs held while Eq. 3 is integrated by RK4) with a *symbolic* period h per step, T_k =
T (1 + σ z_k), z_k standard normal clipped to ±3 (seeded: ``numpy.random.default_rng(seed)``),
t_{k+1} = t_k + T_k. The ideal plant (Eq. 3, the design's parameters), the scenario's
references and disturbances at the true times; a rotor-driven absorber is fed the
disturbance's frequency as the sampled loop prescribes it
(:func:`~vdva_design.sim.loop_controller.rotor_speed_function`). Mode ``sampled`` only; no
measurement noise or delay (the rigid body's delay line counts nominal periods).

:func:`jitter_attenuation` measures what it leaves: per disturbed axis, the amplitude of the
axis's error (pose − reference) at each of its disturbance frequencies over the metrics
window (the joint fit at every disturbance frequency of
:func:`~vdva_design.sim.metrics.harmonic_amplitudes`, on the true times), against the same
jittered run with every absorber removed: 20·log10(off / on), the least over the axis's
frequencies. At σ = 0 this is the sampled simulator's attenuation
(``tests/test_loop_jitter.py`` checks it against :func:`~vdva_design.sim.simulate.simulate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from vdva_design.design import AXES, Design
from vdva_design.model.adaptive_absorbers import has_rotor_input
from vdva_design.model.discrete_controller import discrete_controller, initial_state
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.disturbance_signals import disturbance_parameter_count, disturbance_parameters
from vdva_design.sim.loop_controller import rotor_speed_function
from vdva_design.sim.loop_functions import exogenous_function, plant_function
from vdva_design.sim.metrics import harmonic_amplitudes, window_frequencies

__all__ = ["JITTER_CLIP", "JitterRun", "jitter_attenuation", "jitter_periods", "jitter_run",
           "jitter_step_function"]

#: Largest |z_k| of a period's draw (standard deviations): a period is never negative.
JITTER_CLIP = 3.0

_CHUNK = 2000


@dataclass(frozen=True)
class JitterRun:
    """A jittered run: step times t (s, the true ones), plant states (12), inputs (4) and the
    six loops' references (6), each at the step's start."""

    t: np.ndarray
    state: np.ndarray
    inputs: np.ndarray
    pose_ref: np.ndarray

    def error(self) -> np.ndarray:
        """e = pose − reference of the six loops, m and rad (n, 6)."""
        return self.state[:, :6] - self.pose_ref


def jitter_periods(design: Design, n: int, sigma: float, seed: int,
                   bias: float = 0.0) -> np.ndarray:
    """The ``n`` periods T_k = T (1 + β + σ z_k), s (z_k ~ N(0, 1) clipped to
    ±:data:`JITTER_CLIP`; β = ``bias``, a loop that runs slow (> 0) or fast on average).

    Raises
    ------
    ValueError
        σ outside [0, 0.3] or β outside [−0.3, 0.3].
    """
    if not 0.0 <= sigma <= 0.3:
        raise ValueError(f"jitter must be in [0, 0.3] (relative std), got {sigma!r}")
    if not -0.3 <= bias <= 0.3:
        raise ValueError(f"bias must be in [-0.3, 0.3] (relative), got {bias!r}")
    z = np.clip(np.random.default_rng(seed).standard_normal(n), -JITTER_CLIP, JITTER_CLIP)
    return (1.0 + bias + sigma * z) / float(design.controller.rate)


def jitter_step_function(design: Design, scenario: Scenario) -> ca.Function:
    """One jittered step: (s, h, p) → (s_next, u_ref), s = (x[12], ξ, t), h the period (s).

    ``u_ref``: the held inputs (u, τ_φ, τ_θ, τ_ψ), then the six loops' references at t
    (x*, y*, z*, φ_ref, θ_ref, ψ*: the command filter's φ, θ, as the simulator's ``pose_ref``).

    The controller samples the plant state at t (no noise, no delay) and the references at
    t, its output (u, τ) is held over h while Eq. 3 runs ⌈T/step⌉ RK4 sub-steps of h/⌈T/step⌉
    with the disturbances at their true times; ``p``: the scenario's disturbance parameters
    (:func:`~vdva_design.sim.disturbance_signals.disturbance_parameters`, no offsets).
    """
    ctrl = discrete_controller(design)
    nxi = initial_state(design).size
    S = ca.SX.sym("s", 12 + nxi + 1)
    H = ca.SX.sym("h")
    P = ca.SX.sym("p", disturbance_parameter_count(scenario))
    x, xi, t = S[:12], S[12:12 + nxi], S[12 + nxi]
    exo, plant = exogenous_function(scenario), plant_function(design)
    extra = [rotor_speed_function(design, scenario)(t, P)] if has_rotor_input(design) else []
    r0 = exo(t, P)[0]
    outs, xi_next, _status, _v, _star, att = ctrl.signals(x, r0, xi, ctrl.parameters, *extra)
    pose_ref = ca.vertcat(r0[0], r0[3], r0[6], att[0], att[1], r0[9])  # the six loops' references
    nsub = max(1, math.ceil(1.0 / (design.controller.rate * scenario.step) - 1e-9))
    hs = H / nsub
    for j in range(nsub):
        t0 = t + j * hs
        d0, d_mid, d_end = (exo(t0 + f * hs, P)[1] for f in (0.0, 0.5, 1.0))
        k1 = plant(x, outs, d0)
        k2 = plant(x + 0.5 * hs * k1, outs, d_mid)
        k3 = plant(x + 0.5 * hs * k2, outs, d_mid)
        k4 = plant(x + hs * k3, outs, d_end)
        x = x + (hs / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return ca.Function("vdva_jitter_step", [S, H, P],
                       [ca.vertcat(x, xi_next, t + H), ca.vertcat(outs, pose_ref)],
                       ["s", "h", "p"], ["s_next", "u_ref"], {"cse": True})


def jitter_run(design: Design, scenario: Scenario, sigma: float, seed: int = 0,
               bias: float = 0.0) -> JitterRun:
    """Fly ``scenario`` with loop-timing jitter σ (relative std of the period) about a mean
    period T (1 + ``bias``), seeded (:func:`jitter_periods`).

    Over the scenario's duration (true time): steps until t reaches it. CasADi's virtual
    machine, in chunks of a ``mapaccum``.
    """
    if not scenario.absorbers:
        design = design.without_absorbers()
    step = jitter_step_function(design, scenario)
    n = math.ceil(scenario.duration * design.controller.rate / (1.0 + bias - JITTER_CLIP * sigma))
    periods = jitter_periods(design, n, sigma, seed, bias)
    p = np.asarray(disturbance_parameters(scenario), dtype=float)
    s = np.concatenate([scenario.initial_state(), initial_state(design), [0.0]])
    states, inputs = [s], []
    acc = step.mapaccum("vdva_jitter_chunk", _CHUNK)
    for k in range(0, n, _CHUNK):
        h = np.zeros(_CHUNK)
        part = periods[k:k + _CHUNK]
        h[:part.size] = part
        traj, u = acc(states[-1], h.reshape(1, -1), p)
        traj, u = np.asarray(traj), np.asarray(u)
        states += list(traj.T[:part.size])
        inputs += list(u.T[:part.size])
        if states[-1][-1] >= scenario.duration:
            break
    arr, u = np.asarray(states[:-1]), np.asarray(inputs)     # each step's start, its output
    keep = arr[:, -1] <= scenario.duration + 1e-12
    arr, u = arr[keep], u[keep]
    if not np.all(np.isfinite(arr)):
        raise FloatingPointError("the jittered run diverged")
    return JitterRun(t=arr[:, -1], state=arr[:, :12], inputs=u[:, :4], pose_ref=u[:, 4:])


def jitter_attenuation(design: Design, scenario: Scenario, sigma: float, seed: int = 0,
                       bias: float = 0.0) -> dict[str, float]:
    """Per disturbed axis, dB: the jittered run's error amplitude at its disturbance
    frequencies against the same jittered run without absorbers (module notes)."""
    on = jitter_run(design, scenario, sigma, seed, bias)
    off = jitter_run(design.without_absorbers(), scenario, sigma, seed, bias)
    t0, t1 = scenario.window()
    every = window_frequencies(scenario, t0)          # one joint fit, as compute_metrics
    fits = []
    for run in (on, off):
        mask = (run.t >= t0) & (run.t <= t1)
        fits.append(harmonic_amplitudes(run.t[mask], run.error()[mask], every).reshape(-1, 6))
    out = {}
    for i, a in enumerate(AXES):
        mine = [every.index(w) for w in window_frequencies(scenario, t0, a)]
        if mine:
            out[a] = float(min(20.0 * math.log10(fits[1][j, i] / fits[0][j, i]) for j in mine))
    return out
