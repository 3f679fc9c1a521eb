"""The paper's model against a rigid body: one scenario flown on both plants, for the report.

The controller inverts Eq. 3. :func:`plant_comparison` flies the same design on the same
scenario twice, on the ``ideal`` plant (Eq. 3 with the design's parameters) and on the
``rigid-body`` plant with the design's own parameters and ideal motors (no lag, no drag):
what remains is the model's departure from a rigid body. It has two parts. One is the
rotational rows, which treat Euler rates as body rates (they matter once the yaw is
not 0). The other is the rotors: Eq. 1 may ask a rotor for a negative force, which a
rotor cannot give. The report states both, per axis, in the scenario's own units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vdva_design.design import AXES, Design
from vdva_design.model.rotors import rotor_forces
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.simulate import SimulationError, SimulationResult, simulate

__all__ = ["DEFAULT_PLANT_COMPARE_ON", "PlantComparison", "plant_comparison",
           "plant_comparison_lines"]

#: The scenario the report compares the plants on: the paper's scenario 1 (yaw to 0.5 rad).
DEFAULT_PLANT_COMPARE_ON = "paper-1"

#: A difference above this (m or rad) counts as visible; its first time is reported.
_VISIBLE = 1e-3


@dataclass(frozen=True)
class PlantComparison:
    """Ideal against rigid body on one scenario (``max_diff``: per axis, m or rad)."""

    scenario: str
    mode: str
    completed: bool
    error: str
    max_diff: dict[str, float]
    first_visible: float | None
    min_rotor_force: float
    duration: float


def plant_comparison(design: Design, scenario: Scenario, mode: str = "continuous", *,
                     ideal: SimulationResult | None = None) -> PlantComparison:
    """Fly ``design`` on ``scenario`` on both plants (the rigid body: the design's parameters).

    ``ideal``: the run on the ideal plant when the caller has it (it is not flown again).
    """
    if ideal is None:
        ideal = simulate(design, scenario, mode)
    v = design.vehicle
    forces = np.array(rotor_forces(*ideal.inputs.T, v.arm_length, v.drag_coefficient))
    try:
        rigid, error = simulate(design, scenario, mode, plant=PlantSpec("rigid-body")), ""
    except SimulationError as exc:
        rigid, error = exc.result, str(exc)
    n = rigid.t.size
    diff = np.abs(rigid.pose[:n] - ideal.pose[:n])
    visible = np.flatnonzero(diff.max(axis=1) > _VISIBLE)
    return PlantComparison(scenario=scenario.name, mode=mode, completed=not error, error=error,
                           max_diff={a: float(diff[:, k].max()) if n else float("nan")
                                     for k, a in enumerate(AXES)},
                           first_visible=float(rigid.t[visible[0]]) if visible.size else None,
                           min_rotor_force=float(forces.min()), duration=scenario.duration)


def plant_comparison_lines(c: PlantComparison) -> list[str]:
    """The report's section: what differs, where, and why."""
    names = {"x": "x (m)", "y": "y (m)", "z": "z (m)", "phi": "φ (rad)", "theta": "θ (rad)",
             "psi": "ψ (rad)"}
    lines = ["## The paper's model against a rigid body", "",
             f"Scenario `{c.scenario}` ({c.mode}) flown on Eq. 3 with the design's parameters and on "
             "the independent rigid-body plant with the same parameters and ideal motors (no lag, "
             "no drag; `[plant] model = \"rigid-body\"`). Largest |rigid body − Eq. 3| over the run:", "",
             "| " + " | ".join(names[a] for a in AXES) + " |", "|" + "---|" * len(AXES),
             "| " + " | ".join(f"{c.max_diff[a]:.3g}" for a in AXES) + " |", ""]
    lines.append("The rigid-body run " + ("completes." if c.completed else f"stops: {c.error}.")
                 + (f" Differences first exceed {_VISIBLE:g} at t = {c.first_visible:.4g} s."
                    if c.first_visible is not None else
                    f" No difference exceeds {_VISIBLE:g} (m or rad)."))
    lines += ["", "Two causes: the rotational rows of Eq. 3 treat Euler rates as body rates "
              "(`controller.attitude_model = \"rigid-body\"` inverts the rigid body instead), and "
              f"Eq. 1 asks rotors for forces down to {c.min_rotor_force:.3g} N on Eq. 3, where a "
              "rotor gives no less than 0."]
    return lines
