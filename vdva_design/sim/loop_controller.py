"""Which controller step the sampled closed loop runs: vdva's, or another of the same signature.

The sampled loop (:func:`vdva_design.sim.loop_functions.step_function`,
:func:`vdva_design.sim.plant_functions.plant_step_function`) runs
:func:`vdva_design.model.discrete_controller.discrete_controller`'s step with the design's
numbers built in. Another controller (a baseline,
:func:`vdva_design.model.baseline_law.baseline_controller`) is any object with the same
``signals`` function (y, r, xi, p) → (out, xi_next, status, v, attitude_star,
attitude_ref), its ``parameters`` ``p`` and ``initial_state``; its parameters are then the
last entries of the loop's runtime vector ``p`` (so one compiled loop flies every set of
numbers of one structure), and its state follows the plant's (and the delay buffer's).
"""

from __future__ import annotations

import numpy as np

from vdva_design.design import Design
from vdva_design.model.discrete_controller import discrete_controller

__all__ = ["controller_sizes", "controller_step"]


def controller_sizes(model, controller) -> tuple[int, int]:
    """(controller states, entries of the loop's ``p`` it takes) of the loop's controller.

    ``model``: the SymPy controller of the design (vdva's states); ``controller``: None for
    vdva's step, else the other controller.
    """
    if controller is None:
        return len(model.xi), 0
    return int(np.size(controller.initial_state)), int(np.size(controller.parameters))


def controller_step(design: Design, controller, p_tail):
    """(the sampled loop's controller, the parameters its ``signals`` takes).

    vdva's step with the design's numbers (constants), or ``controller`` with ``p_tail``,
    the loop's last parameters (CasADi SX).
    """
    if controller is None:
        ctrl = discrete_controller(design)
        return ctrl, ctrl.parameters
    return controller, p_tail
