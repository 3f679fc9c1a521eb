"""The baselines of :mod:`vdva_design.analysis.baseline_designs` as discrete steps the simulator flies.

Each baseline is tuned on every axis exactly as the linear comparison tunes it (the fairness
rule :data:`~vdva_design.analysis.baseline_designs.FAIRNESS`), its frequency-selective term
(notch, peak, resonant term) at the axis's first absorber frequency Ω, and its C(s) discretised at
the design's controller period by :func:`vdva_design.model.baseline_law.discrete_axis_law`
(the rate part on ė, the rest by Tustin prewarped at Ω). An axis without an absorber has no Ω:
there ``pid-notch``, ``pid-peak`` and ``pr`` fly the PID they are built on (``pid``, ``adrc``,
``dob`` need none). The step is :func:`vdva_design.model.baseline_law.baseline_controller`:
vdva's feedback-linearising step with the baseline's law in place of Eq. 14's PD + absorbers.

Examples
--------
>>> from vdva_design.design import paper_design
>>> ctrl = flight_controller(paper_design(), "pid")
>>> ctrl.laws["x"].order, ctrl.laws["x"].d_rate     # integrator + derivative filter, on e
(2, 0.0)
>>> flight_controller(paper_design(), "dob").laws["x"].d_rate > 0    # DOB's kd s on ė
True
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from vdva_design.analysis.baseline_designs import BASELINES, tune_pid
from vdva_design.analysis.baseline_retune import stable_baselines
from vdva_design.design import AXES, Design
from vdva_design.model.baseline_law import (
    AxisStateSpace,
    BaselineController,
    baseline_controller,
    discrete_axis_law,
)

__all__ = ["axis_frequency", "baseline_laws", "flight_controller", "step_operations"]

#: Baselines whose frequency-selective term needs an Ω (the others are the same on every axis).
_NEED_OMEGA = ("pid-notch", "pid-peak", "pr")


def axis_frequency(design: Design, axis: str) -> float | None:
    """The Ω (rad/s) of ``axis``'s baselines: its first absorber's, or None without one."""
    absorbers = design.axes[axis].absorbers
    return float(absorbers[0].omega) if absorbers else None


def baseline_laws(design: Design, name: str) -> dict[str, AxisStateSpace]:
    """Axis → the discrete law of baseline ``name`` (one of :data:`BASELINES`) on ``design``."""
    if name not in BASELINES:
        raise ValueError(f"unknown baseline {name!r}; allowed: {', '.join(BASELINES)}")
    return dict(_all_laws(design)[name])


_MEMO: dict = {}        # repr(design) → baseline → axis → law (every baseline tuned at once)
_MEMO_SIZE = 8


def _all_laws(design: Design) -> dict:
    key = repr(design)
    if key not in _MEMO:
        period = 1.0 / design.controller.rate
        laws: dict = {name: {} for name in BASELINES}
        for axis in AXES:
            omega = axis_frequency(design, axis)
            pool = {n: r.controller for n, r in
                    stable_baselines(design, axis, omega if omega is not None else 1.0).items()}
            for name in BASELINES:
                c = tune_pid(design, axis) if omega is None and name in _NEED_OMEGA else pool[name]
                laws[name][axis] = discrete_axis_law(*c.polynomials(), period, omega or 0.0)
        if len(_MEMO) >= _MEMO_SIZE:
            _MEMO.pop(next(iter(_MEMO)))
        _MEMO[key] = laws
    return _MEMO[key]


def flight_controller(design: Design, name: str) -> BaselineController:
    """The step of baseline ``name`` on ``design`` (see the module notes)."""
    return baseline_controller(design, baseline_laws(design, name))


def step_operations(controller) -> int:
    """CasADi SX operations of one guarded step of ``controller`` with its numbers folded in.

    ``controller``: vdva's :class:`~vdva_design.model.discrete_controller.DiscreteController`
    or a :class:`~vdva_design.model.baseline_law.BaselineController`; the step (y, r, xi, p) is
    evaluated on symbols with ``p`` = its parameters, so zero entries and constants fold away,
    then counted after common-subexpression elimination: a like-for-like proxy of the cost of
    the C each would be generated to (the baselines are not generated as C).
    """
    Y, R = ca.SX.sym("y", 12), ca.SX.sym("r", 12)
    XI = ca.SX.sym("xi", int(np.size(controller.initial_state)))
    out = controller.step(Y, R, XI, controller.parameters)
    return int(ca.Function("ops", [Y, R, XI], list(out), {"cse": True}).n_instructions())
