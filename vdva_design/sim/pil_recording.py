"""Recorded measurement/setpoint pairs of a closed-loop flight: the inputs of the PIL run.

The processor-in-the-loop run (:mod:`vdva_design.codegen.firmware`) feeds the generated
step on the emulated Cortex-M4F the pairs a real flight gives it: what the controller
measured and the setpoint it was given, one pair per period, in order. They come from
the sampled closed loop (:func:`vdva_design.sim.simulate.simulate`, mode ``"sampled"``),
by default the paper's disturbed hover (preset ``paper-1-disturbed``) for 10 s at the
design's rate (10⁴ pairs at 1 kHz). Its disturbances start at 20 s; ``start=20`` records
the disturbed window instead (the step then starts from rest mid-flight).

A design with moving absorbers (``source = "rotor"``) also gets, per pair, the rotor speed
the sampled loop fed its step: the one it prescribes
(:func:`vdva_design.sim.loop_controller.rotor_speed_function`, as mode ``c`` feeds the
compiled step), at the start of each period.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from vdva_design.codegen.c_sources import SETPOINT_NAMES
from vdva_design.codegen.firmware import PilVectors
from vdva_design.design import ConfigError, Design
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.disturbance_signals import disturbance_parameters
from vdva_design.sim.loop_controller import rotor_speed_function
from vdva_design.sim.loop_functions import AUX_NAMES
from vdva_design.sim.simulate import scenario_design, simulate
from vdva_design.tuning.resolve import design_fingerprint

__all__ = ["PIL_SCENARIO", "record_pil_vectors"]

#: The scenario recorded by default.
PIL_SCENARIO = "paper-1-disturbed"


def record_pil_vectors(design: Design | None = None, scenario: str | Scenario = PIL_SCENARIO, *,
                       duration: float = 10.0, start: float = 0.0) -> PilVectors:
    """Fly ``scenario`` in sampled mode and record what the controller saw at each step.

    Parameters
    ----------
    design : Design, optional
        The controller flown (default: the scenario's, :func:`scenario_design`: the
        paper's design for ``paper-1-disturbed``); its rate sets the period.
    scenario : str or Scenario
        A preset name or a scenario; it is flown on its own plant. Its duration is
        replaced by ``start + duration``.
    duration : float
        Length of the recording, s: round(duration · rate) pairs.
    start : float
        Time of the first pair, s.

    Returns
    -------
    PilVectors
        ``measurement``: the state the step measured (the true state, the scenario's
        pose noise added, if any); ``setpoint``: the reference
        (:attr:`~vdva_design.sim.simulate.SimulationResult.reference`, the step's r order);
        ``wrench``: the (u, τ) the sampled controller applied (N, N·m); ``rotor_speed``:
        with moving absorbers, the rotor speed its step was fed (rad/s), else None.

    Raises
    ------
    ConfigError
        ``duration`` not positive or ``start`` negative.

    Examples
    --------
    >>> v = record_pil_vectors(duration=0.01)      # doctest: +SKIP
    >>> v.measurement.shape, v.setpoint.shape      # doctest: +SKIP
    ((10, 12), (10, 12))
    """
    if not duration > 0 or not start >= 0:
        raise ConfigError("duration", f"needs duration > 0 and start ≥ 0 s, got {duration}, {start}")
    if AUX_NAMES[:12] != tuple(f"{name}_ref" for name in SETPOINT_NAMES):   # reference = aux[:12]
        raise RuntimeError(f"the loop's references {AUX_NAMES[:12]} are not in the step's "
                           f"setpoint order {SETPOINT_NAMES}")
    sc = get_scenario(scenario) if isinstance(scenario, str) else scenario
    design = scenario_design(sc, design)
    period = 1.0 / design.controller.rate
    first, n = round(start / period), round(duration / period)
    # cut at the recording's end (its metrics window with it: none is computed here)
    result = simulate(design, replace(sc, duration=(first + n) * period, metrics_window=None),
                      "sampled")
    rows = slice(first, first + n)
    y = result.state[rows].copy()
    y[:, :6] += result.noise[rows]
    t = result.t[rows].copy()
    speed = rotor_speed_function(design, sc)
    w = None
    if speed is not None:     # the function of mode c, evaluated at every period's start
        w = np.asarray(speed.map(len(t))(t[None, :], disturbance_parameters(sc))).ravel()
    return PilVectors(measurement=y, setpoint=result.reference[rows].copy(), t=t,
                      wrench=result.inputs[rows].copy(), rotor_speed=w,
                      source=f"{sc.name}, sampled, t = {result.t[first]:g} s + {n} periods; "
                             f"design {design_fingerprint(design)}")
