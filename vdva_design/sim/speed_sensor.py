r"""The rotor speed as it is measured: telemetry rate, delay, noise and dropouts in front of the step.

A design with rotor-driven absorbers (``source = "rotor"``) takes the measured rotor speed
as an input (:mod:`vdva_design.model.adaptive_absorbers`). The sampled loop prescribes the
*true* speed at each step (:func:`~vdva_design.sim.loop_controller.prescribed_rotor_speed`);
real ESC telemetry arrives at a few hertz, late, noisy and with gaps. :class:`SpeedSensor`
(the ``speed_sensor_*`` keys of the ``[plant]`` table,
:class:`~vdva_design.scenarios.plant.PlantSpec`) models that, and
:func:`sensed_controller` puts it in front of vdva's step: a controller the sampled loop
flies (``simulate(..., controller=...)``), whose state is the step's followed by the
sensor's (so every reader of the step's state by :func:`state_names` is unchanged).

The sensor, at controller period T (every count in whole steps):

* a telemetry sample every N = round(1/(rate·T)) steps (``rate`` ≥ the controller rate:
  every step);
* the sample carries the speed of D = round(delay/T) steps before it (D < N: one sample in
  flight at a time), times 1 + n_k, n_k uniform with standard deviation ``noise`` (a
  deterministic hash of the sample index and ``seed``);
* dropouts: the time axis in slots of ``dropout_interval`` s, in each a gap of ``dropout``
  s at a hashed offset; a sample due in a gap is lost and the step keeps the last one;
* the step is fed the last sample received (``extrapolate`` False: a zero-order hold), or
  that sample extrapolated along the slope of the last two received to the present, its
  delay included (``extrapolate`` True: a first-order hold, which follows a ramp but
  overshoots each reversal); before the first sample, the nominal rotor speed.

The hash is u(k) = frac(43758.5453·sin(12.9898·k + 78.233·seed)) ∈ [0, 1): deterministic,
the same in every run of the same sensor, not a statistical generator (its samples are
uniform enough for a noise floor; a Monte Carlo study varies ``seed``).

Examples
--------
>>> s = SpeedSensor(rate=4.0, dropout=0.1)     # 4 Hz telemetry, 100 ms gaps
>>> s.period_steps(1e-3), s.delay_steps(1e-3), s.active
(250, 0, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from vdva_design.design import ConfigError, Design
from vdva_design.model.adaptive_absorbers import has_rotor_input
from vdva_design.model.discrete_controller import discrete_controller
from vdva_design.scenarios.plant import SpeedSensor

__all__ = ["SENSOR_STATE", "SensedController", "sensed_controller", "sensor_age", "sensor_findings",
           "sensor_function"]

#: The sensor's state entries after the step's: the step count, the sample in flight, the
#: sample held and the one before it (offsets from the nominal rotor speed, rad/s: zero is
#: at rest), the steps since the held one arrived and between the last two arrivals.
SENSOR_STATE = ("sensor_count", "sensor_pending", "sensor_held", "sensor_previous",
                "sensor_age", "sensor_gap")


@dataclass(frozen=True)
class SensedController:
    """vdva's step behind a :class:`SpeedSensor`, in the form the sampled loop takes a
    controller (:mod:`vdva_design.sim.loop_controller`): ``signals`` (y, r, xi, p,
    rotor_speed) → the step's signals, ``rotor_speed`` the true speed the loop prescribes;
    ``parameters`` the step's; ``initial_state`` the step's then :data:`SENSOR_STATE`."""

    design: Design
    sensor: SpeedSensor
    signals: ca.Function
    parameters: np.ndarray
    initial_state: np.ndarray
    structure: tuple
    rotor_input: bool = True


def _hash(k, seed: int):
    """u(k) ∈ [0, 1) of the module notes (CasADi)."""
    x = 43758.5453 * ca.sin(12.9898 * k + 78.233 * seed)
    return x - ca.floor(x)


def _lost(sensor: SpeedSensor, t):
    """1 when a sample due at ``t`` (s) falls in a gap (CasADi)."""
    if sensor.dropout <= 0.0:
        return ca.SX(0.0)
    slot = ca.floor(t / sensor.dropout_interval)
    start = slot * sensor.dropout_interval + _hash(slot + 0.5, sensor.seed + 1) * (
        sensor.dropout_interval - sensor.dropout)
    return ca.logic_and(t >= start, t < start + sensor.dropout)


def sensor_function(sensor: SpeedSensor, period: float, nominal: float) -> ca.Function:
    """One controller period of ``sensor`` (module notes) at ``period`` (s) around the nominal
    rotor speed ``nominal`` (rad/s): (state, true speed) → (the speed fed to the step, the
    next state), the state :data:`SENSOR_STATE` (zero: at rest, feeding ``nominal``)."""
    sensor = sensor.check(period)
    n, d = sensor.period_steps(period), sensor.delay_steps(period)
    S, W = ca.SX.sym("sensor", len(SENSOR_STATE)), ca.SX.sym("rotor_speed")
    count, pending, held, previous, age, gap = (S[j] for j in range(len(SENSOR_STATE)))
    sample = ca.floor((count + d) / n)                        # the index of the sample measured
    noisy = W * (1.0 + sensor.noise * math.sqrt(12.0) * (_hash(sample, sensor.seed) - 0.5))
    measure = ca.fmod(count + d, n) < 0.5                     # this step is measured, D before due
    pending_n = ca.if_else(measure, noisy - nominal, pending)
    due = ca.fmod(count, n) < 0.5
    arrives = ca.logic_and(due, ca.logic_not(_lost(sensor, count * period)))
    # the sample due now was measured D steps ago (or now, D = 0): the pending one
    held_n = ca.if_else(arrives, pending if d else pending_n, held)
    previous_n = ca.if_else(arrives, held, previous)
    gap_n = ca.if_else(arrives, age + 1.0, gap)        # steps between the last two arrivals
    age_n = ca.if_else(arrives, 0.0, age + 1.0)
    fed = held_n
    if sensor.extrapolate:          # along the last slope, to the present (its delay too)
        fed = held_n + ca.if_else(gap_n > 0.5, (held_n - previous_n) * (age_n + d) / ca.fmax(gap_n, 1.0), 0.0)
    nxt = ca.vertcat(count + 1.0, pending_n, held_n, previous_n, age_n, gap_n)
    return ca.Function("vdva_speed_sensor", [S, W], [nominal + fed, nxt], ["state", "rotor_speed"],
                       ["fed", "next"])


def sensed_controller(design: Design, sensor: SpeedSensor) -> SensedController:
    """vdva's step of ``design`` (rotor-driven absorbers) behind ``sensor`` (module notes)."""
    if not has_rotor_input(design):
        raise ConfigError("plant.speed_sensor_rate", "a rotor speed sensor needs an absorber with "
                          "source = \"rotor\" (the step has no rotor speed input)")
    period = 1.0 / design.controller.rate
    ctrl = discrete_controller(design)
    _axis, _k, ab = design.rotor_absorbers()[0]
    measure = sensor_function(sensor, period, ab.omega / ab.harmonic)
    n_xi = int(np.size(ctrl.initial_state))
    Y, R = ca.SX.sym("y", 12), ca.SX.sym("r", 12)
    XI, P = ca.SX.sym("xi", n_xi + len(SENSOR_STATE)), ca.SX.sym("p", int(np.size(ctrl.parameters)))
    W = ca.SX.sym("rotor_speed")
    fed, sensor_next = measure(XI[n_xi:], W)
    out, xi_v, status, v, star, att = ctrl.signals(Y, R, XI[:n_xi], P, fed)
    names = ["y", "r", "xi", "p", "rotor_speed"]
    signals = ca.Function("vdva_sensed_signals", [Y, R, XI, P, W],
                          [out, ca.vertcat(xi_v, sensor_next), status, v, star, att], names,
                          ["out", "xi_next", "status", "v", "attitude_star", "attitude_ref"])
    return SensedController(design=design, sensor=sensor, signals=signals,
                            parameters=np.asarray(ctrl.parameters, dtype=float),
                            initial_state=np.concatenate([ctrl.initial_state, np.zeros(len(SENSOR_STATE))]),
                            structure=("vdva-speed-sensor", repr(design), repr(sensor)))


def sensor_age(sensor: SpeedSensor, period: float) -> float:
    """The oldest the speed fed to the step gets, s: one telemetry period, the delay and one
    gap (a sample lost in it: the one before is held a period longer)."""
    n, d = sensor.period_steps(period), sensor.delay_steps(period)
    return (n + d) * period + (n * period if sensor.dropout > 0.0 else 0.0)


def sensor_findings(sensor: SpeedSensor, period: float, moving, limit_db: float) -> list[str]:
    """Why a run behind ``sensor`` leaves less than ``limit_db`` (dB) during a frequency change:
    one line per :class:`~vdva_design.sim.moving_metrics.MovingMetrics` of ``moving`` whose
    lowest attenuation is below it, with the speed's age and the detuning it leaves at the
    change's rate (a held sample: rate × age; extrapolated, only at a reversal)."""
    if not sensor.active:
        return []
    age = sensor_age(sensor, period)
    out = []
    for m in moving:
        if m.attenuation_db is None or not np.isfinite(m.attenuation_db).any():
            continue
        low = float(np.nanmin(m.attenuation_db))
        if low >= limit_db:
            continue
        rate = float(np.nanmax(np.abs(np.gradient(m.omega, m.t)) / np.nanmean(m.omega)))
        how = "every step" if math.isinf(sensor.rate) else f"{sensor.rate:g} Hz"
        extra = ", ".join(x for x in (how, f"{sensor.delay:g} s late" if sensor.delay else "",
                                      f"{100 * sensor.noise:g} % noise" if sensor.noise else "",
                                      f"{sensor.dropout:g} s gaps" if sensor.dropout else "") if x)
        where = ("at each reversal of the change (the extrapolated speed overshoots it)"
                 if sensor.extrapolate else f"{100 * rate * age:.2g} % off at {100 * rate:.3g} %/s")
        out.append(f"{m.axis}: {low:.3g} dB during the change (< {limit_db:g} dB): the rotor speed "
                   f"is measured ({extra}), up to {age:.3g} s old, {where}")
    return out
