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

A design with moving absorbers (``source = "rotor"``) takes the measured rotor speed as a
fifth input. Neither plant gives rotor speeds that make the disturbance (Eq. 3 has none;
the rigid body's rotors do not cause its disturbances), so the loop *prescribes* it
(:func:`prescribed_rotor_speed`): the rotor speed whose harmonic is the scenario's
disturbance frequency, sampled at the step's start, as an ideal RPM sensor would report it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from vdva_design.design import Design
from vdva_design.model.adaptive_absorbers import has_rotor_input
from vdva_design.model.discrete_controller import discrete_controller, state_names
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.disturbance_signals import _Disturbances, disturbance_parameter_count

__all__ = ["controller_inputs", "controller_sizes", "controller_step", "prescribed_rotor_speed",
           "rotor_speed_function"]


def controller_sizes(model, controller, design: Design, mode: str) -> tuple[int, int]:
    """(controller states, entries of the loop's ``p`` it takes) of the loop's controller.

    ``model``: the SymPy controller of ``design``, whose states the continuous loop
    integrates; ``controller``: None for vdva's step, else the other controller; ``mode``: the
    loop's. Every discrete mode runs the discrete step, whose state is :func:`state_names`
    (with an estimated absorber's estimator, which the continuous law does not have).
    """
    if controller is None:
        return (len(model.xi) if mode == "continuous" else len(state_names(design))), 0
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


def prescribed_rotor_speed(design: Design, dist):
    """The rotor speed w (rad/s, CasADi) the loop feeds a design with moving absorbers.

    The first moving absorber in :data:`~vdva_design.design.AXES` order names the axis; w is
    the instantaneous frequency ω(t) of the scenario's first disturbance on that axis (a
    moving one's exact ω of :mod:`vdva_design.scenarios.moving`, a fixed one's Ω) divided
    by the absorber's harmonic, at the step's start. Without a disturbance there, w is the
    absorber's nominal Ω / harmonic. Every other moving absorber gets its own harmonic × w:
    its disturbance is followed exactly when the scenario's frequencies move together (the
    same relative profile, as in ``paper-1-moving``) and its harmonic is the ratio of the
    nominal frequencies, as a rotor's harmonics are.

    ``dist``: the loop's :class:`~vdva_design.sim.disturbance_signals._Disturbances`.
    """
    axis, _k, ab = design.rotor_absorbers()[0]
    omega = dist.frequency(axis)
    return (ab.omega if omega is None else omega) / ab.harmonic


def controller_inputs(design: Design, controller, dist) -> list:
    """The inputs of the loop's controller beyond (y, r, xi, p): the prescribed rotor speed for
    vdva's step of a design with moving absorbers, or for another controller whose
    ``rotor_input`` is true (the PD + dynamic notch of
    :mod:`vdva_design.model.dynamic_notch`: the rotor speed its own ``design`` prescribes),
    else none."""
    if controller is None and has_rotor_input(design):
        return [prescribed_rotor_speed(design, dist)]
    if controller is not None and getattr(controller, "rotor_input", False):
        return [prescribed_rotor_speed(controller.design, dist)]
    return []


def rotor_speed_function(design: Design, scenario: Scenario) -> ca.Function | None:
    """(t, p) → w: :func:`prescribed_rotor_speed` at ``t`` (s), ``p`` the scenario's
    disturbance parameters without offsets (those of
    :func:`~vdva_design.sim.loop_functions.exogenous_function`); None without moving
    absorbers. What mode ``c`` feeds the compiled step (:mod:`vdva_design.sim.c_in_the_loop`)."""
    if not has_rotor_input(design):
        return None
    T = ca.SX.sym("t")
    P = ca.SX.sym("p", disturbance_parameter_count(scenario))
    w = prescribed_rotor_speed(design, _Disturbances(scenario, T, P))
    return ca.Function("vdva_rotor_speed", [T, P], [w], ["t", "p"], ["rotor_speed"])
