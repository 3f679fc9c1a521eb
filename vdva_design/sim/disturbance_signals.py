"""The disturbances of the closed loop as CasADi expressions of time and the runtime vector ``p``.

A fixed-frequency disturbance A·sin(Ω t + φ) for t > start is the block A, Ω, φ, start, then
cos(Ω δ), sin(Ω δ) for every offset δ at which a step evaluates it, so a step needs two
trigonometric calls (the angle-addition formula). A disturbance whose frequency moves
(:mod:`vdva_design.scenarios.moving`) is the block A, start, then its segments
(t_k, θ_k, ω_k, s_k): the loop builds in only their count, every number is in ``p``, so one
compiled loop serves every ramp, step or sweep of that many segments; its phase, the exact
integral of ω, is evaluated at every offset (:func:`_moving_phase`). The fixed blocks and
their expressions are exactly the ones the loop had before moving frequencies existed, so
fixed-frequency runs are unchanged to the last bit.

Examples
--------
>>> from vdva_design.scenarios.moving import Ramp
>>> from vdva_design.scenarios.scenario import Disturbance, Scenario, disturbance_values
>>> s = Scenario("r", disturbances=(Disturbance("x", 1.0, 5.0, frequency=Ramp(1.0, 0.2, 0.3)),))
>>> t = ca.SX.sym("t")
>>> f = ca.Function("d", [t], [_Disturbances(s, t, ca.DM(disturbance_parameters(s))).at(0.0)])
>>> bool(abs(float(f(3.2)[0]) - disturbance_values(s, [3.2])[0, 0]) < 1e-12)
True
"""

from __future__ import annotations

import math

import casadi as ca

from vdva_design.design import AXES
from vdva_design.scenarios.moving import frequency_segments, segment_count
from vdva_design.scenarios.scenario import Scenario

__all__ = [
    "DISTURBANCE_FIELDS",
    "disturbance_parameter_count",
    "disturbance_parameters",
]


#: Runtime parameters of one disturbance before its trigonometric table: A (N or N·m),
#: Ω (rad/s), phase (rad), start (s).
DISTURBANCE_FIELDS = ("amplitude", "omega", "phase", "start")


def _disturbance_size(deltas) -> int:
    """Entries of the parameter vector per fixed-frequency disturbance (its fields, then cos,
    sin of Ω δ)."""
    return len(DISTURBANCE_FIELDS) + 2 * len(deltas)


def _block_size(d, deltas) -> int:
    """Entries of the parameter vector of disturbance ``d``: a fixed one's
    :func:`_disturbance_size`; a moving one's A, start, then (t_k, θ_k, ω_k, s_k) per segment
    (:func:`~vdva_design.scenarios.moving.frequency_segments`)."""
    if d.frequency is None:
        return _disturbance_size(deltas)
    return 2 + 4 * segment_count(d.frequency)


def disturbance_parameter_count(scenario: Scenario, deltas=()) -> int:
    """Entries of :func:`disturbance_parameters` for ``scenario`` (or its structure) at ``deltas``."""
    return sum(_block_size(d, deltas) for d in scenario.disturbances)


def disturbance_parameters(scenario: Scenario, deltas=()) -> list[float]:
    """The scenario's disturbances as the runtime parameters of the loop (list of float).

    Per disturbance, in the scenario's order: A, Ω, phase, start, then cos(Ω δ), sin(Ω δ)
    for every offset δ of ``deltas`` (s; :func:`loop_deltas`), evaluated here once per run
    (the values the loop would otherwise bake in as constants). A disturbance whose
    frequency moves (:mod:`vdva_design.scenarios.moving`): A, start, then its segments
    (t_k s, θ_k rad, ω_k rad/s, s_k rad/s²); only their count is built into the loop.
    """
    out: list[float] = []
    for d in scenario.disturbances:
        if d.frequency is not None:
            out += [float(d.amplitude), float(d.start)]
            out += [float(v) for v in frequency_segments(d.frequency, d.omega, d.phase).ravel()]
            continue
        out += [float(d.amplitude), float(d.omega), float(d.phase), float(d.start)]
        for delta in deltas:
            out += [math.cos(d.omega * delta), math.sin(d.omega * delta)]
    return out


def _moving_phase(segments, t):
    """θ(t) of a moving frequency's segments [(t_k, θ_k, ω_k, s_k)] (CasADi or float values):
    the last segment with t_k ≤ t (segment 0 before t_1), θ_k + ω_k τ + ½ s_k τ², τ = t − t_k."""
    tk, th, w, sl = segments[0]
    for tk_i, th_i, w_i, s_i in segments[1:]:
        on = t >= tk_i
        tk, th = ca.if_else(on, tk_i, tk), ca.if_else(on, th_i, th)
        w, sl = ca.if_else(on, w_i, w), ca.if_else(on, s_i, sl)
    tau = t - tk
    return th + w * tau + 0.5 * sl * tau * tau


def _moving_frequency(segments, t):
    """ω(t) = ω_k + s_k (t − t_k) of a moving frequency's segments (rad/s), as :func:`_moving_phase`
    selects them."""
    tk, _, w, sl = segments[0]
    for tk_i, _, w_i, s_i in segments[1:]:
        on = t >= tk_i
        tk, w, sl = ca.if_else(on, tk_i, tk), ca.if_else(on, w_i, w), ca.if_else(on, s_i, sl)
    return w + sl * (t - tk)


class _Disturbances:
    """(f_x, f_y, f_z, τ_φd, τ_θd, τ_ψd) at t0 + δ (N, N·m) for numeric offsets δ.

    The amplitudes, frequencies, phases and starts are the symbols ``p``
    (:func:`disturbance_parameters`, in blocks of :func:`_block_size`); only the axes
    (and a moving frequency's segment count) come from ``scenario``, so one function serves
    every draw of them. sin and cos of Ω t0 + phase are computed once and shifted by the
    angle-addition formula with the cos, sin of Ω δ of ``p``, so an RK4 step needs two
    trigonometric calls per fixed disturbance; a moving one's phase is evaluated at every
    offset (:func:`_moving_phase`).
    """

    def __init__(self, scenario: Scenario, t0, p, deltas=()):
        self.t0 = t0
        self.items = []
        self.moving = []
        self.frequencies = []       # (axis, ω(t0) in rad/s) in the scenario's order
        pos = 0
        for d in scenario.disturbances:
            size = _block_size(d, deltas)
            b = p[pos:pos + size]
            pos += size
            if d.frequency is not None:
                segs = [tuple(b[2 + 4 * k + j] for j in range(4)) for k in range((size - 2) // 4)]
                self.moving.append((AXES.index(d.axis), b[0], b[1], segs))
                self.frequencies.append((d.axis, _moving_frequency(segs, t0)))
                continue
            amp, omega, phase, start = (b[j] for j in range(len(DISTURBANCE_FIELDS)))
            self.frequencies.append((d.axis, omega))
            base = len(DISTURBANCE_FIELDS)
            trig = {delta: (b[base + 2 * j], b[base + 2 * j + 1]) for j, delta in enumerate(deltas)}
            self.items.append((AXES.index(d.axis), amp, start, trig, ca.sin(omega * t0 + phase),
                               ca.cos(omega * t0 + phase)))

    def frequency(self, axis: str):
        """The instantaneous frequency ω(t0) (rad/s) of the first disturbance on ``axis``, or
        None when the scenario has none there."""
        return next((w for a, w in self.frequencies if a == axis), None)

    def at(self, delta: float = 0.0):
        out = [ca.SX(0.0)] * 6
        for k, amp, start, trig, s0, c0 in self.items:
            if delta == 0.0:
                wave = s0
            else:
                cos_d, sin_d = trig[delta]
                wave = s0 * cos_d + c0 * sin_d
            out[k] = out[k] + ca.if_else(self.t0 + delta > start, amp * wave, 0.0)
        for k, amp, start, segs in self.moving:
            t = self.t0 if delta == 0.0 else self.t0 + delta
            out[k] = out[k] + ca.if_else(t > start, amp * ca.sin(_moving_phase(segs, t)), 0.0)
        return ca.vertcat(*out)


def _disturbances(scenario: Scenario, t):
    """The disturbances at ``t`` (directly, without the angle addition)."""
    out = [ca.SX(0.0)] * 6
    for dist in scenario.disturbances:
        k = AXES.index(dist.axis)
        if dist.frequency is not None:
            segs = [tuple(float(v) for v in row)
                    for row in frequency_segments(dist.frequency, dist.omega, dist.phase)]
            theta = _moving_phase(segs, t)
        else:
            theta = dist.omega * t + dist.phase
        out[k] = out[k] + ca.if_else(t > dist.start, dist.amplitude * ca.sin(theta), 0.0)
    return ca.vertcat(*out)
