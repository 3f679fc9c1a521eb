"""The paper's model against a rigid body: one scenario flown on both plants, for the report.

The controller inverts Eq. 3 (or, with ``controller.attitude_model = "rigid-body"``, the
rigid body's rotational dynamics). :func:`plant_comparison` flies the same design on the
same scenario twice, on the ``ideal`` plant (Eq. 3 with the design's parameters) and on the
``rigid-body`` plant with the design's own parameters and the vehicle's motors (its
``motor_time_constant``; the paper's is 0: no lag) and no drag:
what remains is the model's departure from a rigid body. It has two parts. One is the
rotational rows, which treat Euler rates as body rates (they matter once the yaw is
not 0). The other is the rotors: Eq. 1 may ask a rotor for a negative force, which a
rotor cannot give. The report states both, per axis, in the scenario's own units.

A disturbance beyond the actuators' authority (the yaw torque of ``paper-1-disturbed``) is
scaled within it first (:func:`~vdva_design.analysis.authority.within_authority`, as the
comparison with the baselines does): no controller holds it, so that run would tell nothing
about the design. What is left is a verdict: a design that diverges on the rigid body fails
the build (:meth:`PlantComparison.failures`), with its cause: the first negative rotor force
(Eq. 1), the wrench asked for there, its term that pushed the force below 0, and the
disturbances acting then (:class:`~vdva_design.pipeline.rotor_limits.RotorLimit`), not only
the tilt where the simulator stops. :mod:`~vdva_design.pipeline.rigid_check` goes further
for the verdict (every disturbed scenario, the config's own rigid body, counterfactual
flights). For example the ``optimal`` tuning with the rigid-body attitude law
on ``paper-1-disturbed``: at tilt the law's exact inversion carries the body-x harmonic
torque τ_φd into the ψ channel, (J_z/J_x) tan θ cos ψ τ_φd, which the soft ψ loop answers
with a yaw torque beyond the rotors' c·u; a rotor clips at zero thrust and the loop diverges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vdva_design.analysis.authority import within_authority
from vdva_design.design import AXES, Design
from vdva_design.pipeline.rotor_limits import RotorLimit, first_rotor_limit, rotor_force_history
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.plant_functions import rigid_body_parameters
from vdva_design.sim.simulate import SimulationError, SimulationResult, simulate

__all__ = ["DEFAULT_PLANT_COMPARE_ON", "PlantComparison", "plant_comparison",
           "plant_comparison_lines"]

#: The scenario the report compares the plants on: the paper's scenario 1 (yaw to 0.5 rad).
DEFAULT_PLANT_COMPARE_ON = "paper-1"

#: A difference above this (m or rad) counts as visible; its first time is reported.
_VISIBLE = 1e-3


@dataclass(frozen=True)
class PlantComparison:
    """Ideal against rigid body on one scenario.

    Attributes
    ----------
    scenario : str
        The scenario flown (its yaw disturbance scaled within the rotors' authority when it
        was beyond: then named so, and ``scaled`` is True).
    mode : str
    completed : bool
        The rigid-body run completed.
    error : str
        Why it stopped ("" if it completed).
    max_diff : dict
        Per axis, the largest |rigid body − Eq. 3|, m or rad.
    first_visible : float or None
        When a difference first exceeds 1e-3, s.
    min_rotor_force : float
        The smallest rotor force Eq. 1 asks for on Eq. 3, N.
    duration : float
        The scenario's duration, s.
    scaled : bool
        The yaw disturbance was scaled within the rotors' authority.
    negative_force : RotorLimit or None
        On the rigid-body run, the first step where Eq. 1 asks a rotor for a negative force
        (:class:`~vdva_design.pipeline.rotor_limits.RotorLimit`: time, rotor, force, wrench,
        the term that pushed it, c·u there); None if none does.
    cause : str
        That step in one line, with the disturbances acting then ("" if none).
    motor_time_constant : float
        The rigid body's motor lag τ_m (the vehicle's), s.
    """

    scenario: str
    mode: str
    completed: bool
    error: str
    max_diff: dict[str, float]
    first_visible: float | None
    min_rotor_force: float
    duration: float
    scaled: bool = False
    negative_force: RotorLimit | None = None
    cause: str = ""
    motor_time_constant: float = 0.0

    def failures(self) -> list[str]:
        """The build's failure, one line with its cause, when the rigid body diverges; else none."""
        if self.completed:
            return []
        return [f"scenario {self.scenario} on the rigid-body plant (the design's parameters, "
                f"τ_m = {1e3 * self.motor_time_constant:.3g} ms): {_stop(self.error)}. "
                f"{_force_reason(self.cause)}"]


def plant_comparison(design: Design, scenario: Scenario, mode: str = "continuous", *,
                     ideal: SimulationResult | None = None) -> PlantComparison:
    """Fly ``design`` on ``scenario`` on both plants (the rigid body: the design's parameters).

    ``ideal``: the run on the ideal plant when the caller has it (it is not flown again),
    unless the scenario's yaw disturbance has to be scaled within the rotors' authority.
    """
    flown = within_authority(design, scenario) or scenario
    if ideal is None or flown is not scenario:
        ideal = simulate(design, flown, mode, plant=PlantSpec("ideal"))
    forces = rotor_force_history(design, ideal.inputs)
    try:
        rigid, error = simulate(design, flown, mode, plant=PlantSpec("rigid-body")), ""
    except SimulationError as exc:
        rigid, error = exc.result, str(exc)
    n = rigid.t.size
    diff = np.abs(rigid.pose[:n] - ideal.pose[:n])
    visible = np.flatnonzero(diff.max(axis=1) > _VISIBLE)
    negative = first_rotor_limit(design, rigid.t, rigid.inputs)      # Eq. 1 against F ≥ 0 only
    return PlantComparison(scenario=flown.name, mode=mode, completed=not error, error=error,
                           max_diff={a: float(diff[:, k].max()) if n else float("nan")
                                     for k, a in enumerate(AXES)},
                           first_visible=float(rigid.t[visible[0]]) if visible.size else None,
                           min_rotor_force=float(forces.min()), duration=scenario.duration,
                           scaled=flown is not scenario,
                           negative_force=negative,
                           cause="" if negative is None else negative.text(design, flown),
                           motor_time_constant=rigid_body_parameters(
                               design, PlantSpec("rigid-body")).motor_time_constant)


def _stop(error: str) -> str:
    """The simulator's stop without Eq. 3's singularity text: on the rigid body the vehicle flips."""
    if "tilt past" in error:
        return error.split(": tilt past")[0] + ": the vehicle flips (tilt past ±π/2)"
    return error


def _force_reason(cause: str) -> str:
    return cause or ("Eq. 1 never asked a rotor for a negative force before: not the rotors' "
                     "authority.")


def plant_comparison_lines(c: PlantComparison) -> list[str]:
    """The report's section: what differs, where, and why."""
    names = {"x": "x (m)", "y": "y (m)", "z": "z (m)", "phi": "φ (rad)", "theta": "θ (rad)",
             "psi": "ψ (rad)"}
    scaled = ("; its disturbances beyond the actuators' authority scaled within it: beyond it "
              "no controller holds them") if c.scaled else ""
    lines = ["## The paper's model against a rigid body", "",
             f"Scenario `{c.scenario}` ({c.mode}{scaled}) flown on Eq. 3 with the design's parameters and on "
             "the independent rigid-body plant with the same parameters and the vehicle's motors "
             f"(τ_m = {1e3 * c.motor_time_constant:.3g} ms, no drag; `[plant] model = \"rigid-body\"`). "
             "Largest |rigid body − Eq. 3| over the run:", "",
             "| " + " | ".join(names[a] for a in AXES) + " |", "|" + "---|" * len(AXES),
             "| " + " | ".join(f"{c.max_diff[a]:.3g}" for a in AXES) + " |", ""]
    lines.append("The rigid-body run " + ("completes." if c.completed else
                                          f"stops: {_stop(c.error)}. {_force_reason(c.cause)} "
                                          "**The design fails the build on the rigid body.**")
                 + (f" Differences first exceed {_VISIBLE:g} at t = {c.first_visible:.4g} s."
                    if c.first_visible is not None else
                    f" No difference exceeds {_VISIBLE:g} (m or rad)."))
    lines += ["", "Two causes: the rotational rows of Eq. 3 treat Euler rates as body rates "
              "(`controller.attitude_model = \"rigid-body\"` inverts the rigid body instead), and "
              f"Eq. 1 asks rotors for forces down to {c.min_rotor_force:.3g} N on Eq. 3, where a "
              "rotor gives no less than 0."]
    return lines
