"""Rotor forces from Eq. 1 and the embedded controller step built on the discrete step.

Eq. 1 relates the four rotor thrusts F_1..F_4 (N) to the inputs of Eq. 13:

    u = F_1 + F_2 + F_3 + F_4,   τ_φ = l (F_2 − F_4),   τ_θ = l (F_3 − F_1),
    τ_ψ = Σ τ_M,i = d (−F_1 + F_2 − F_3 + F_4).

The paper gives τ_ψ only as Σ τ_M,i. Rotors 1 and 3 spin counter-clockwise
(Section 2), so their drag torque on the body is clockwise: τ_M,i = −d F_i for
i = 1, 3 and +d F_i for i = 2, 4, with d = τ_M,i / F_i the drag-to-thrust ratio
(``Vehicle.drag_coefficient``, m). This sign choice is a documented decision.

:func:`embedded_step` is what ``vdva codegen`` compiles: the reference step of
:func:`vdva_design.model.discrete_controller.discrete_step`, unchanged, plus (optionally) the
rotor forces of the saturated (u, τ), each clipped to [0, F_max]. The forces are
an extra output; the wrench outputs stay the commanded ones, so the step equals
the simulator's sampled mode exactly.

Examples
--------
>>> import numpy as np
>>> F = rotor_forces(9.81, 0.0, 0.0, 0.0, 0.25, 0.016)
>>> np.allclose(F, 9.81 / 4)
True
>>> wrench = np.array(rotor_allocation(0.25, 0.016)) @ rotor_forces(10.0, 0.1, -0.2, 0.01, 0.25, 0.016)
>>> np.allclose(wrench, [10.0, 0.1, -0.2, 0.01])
True
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from vdva_design.design import Design
from vdva_design.model.discrete_controller import discrete_step
from vdva_design.model.layout import ROTORS, embedded_layout, step_layout
from vdva_design.model.status_word import ROTOR_CLIPPED_STATUS_BIT, ROTOR_PARAMETER_STATUS_BIT

__all__ = [
    "embedded_parameter_names",
    "embedded_parameters",
    "embedded_step",
    "rotor_allocation",
    "rotor_forces",
    "rotor_mixer",
]

def rotor_allocation(arm_length, drag_coefficient):
    """The 4×4 matrix M of Eq. 1: (u, τ_φ, τ_θ, τ_ψ) = M (F_1, F_2, F_3, F_4)."""
    l, d = arm_length, drag_coefficient
    return [[1.0, 1.0, 1.0, 1.0],
            [0.0, l, 0.0, -l],
            [-l, 0.0, l, 0.0],
            [-d, d, -d, d]]


def rotor_forces(u, tau_phi, tau_theta, tau_psi, arm_length, drag_coefficient):
    """M⁻¹ (u, τ_φ, τ_θ, τ_ψ): the rotor thrusts F_1..F_4 (N) of Eq. 1, unclipped.

    Works on floats and on CasADi expressions.
    """
    a, b = 0.5 / arm_length, 0.25 / drag_coefficient
    q = 0.25 * u
    return [q - a * tau_theta - b * tau_psi,
            q + a * tau_phi + b * tau_psi,
            q + a * tau_theta - b * tau_psi,
            q - a * tau_phi + b * tau_psi]


def embedded_parameter_names(design: Design, *, rotors: bool = True) -> list[str]:
    """Names of the entries of the embedded step's ``p``: the step's, then the rotor ones
    (:func:`~vdva_design.model.layout.embedded_layout`)."""
    return list(embedded_layout(design, rotors=rotors).names)


def embedded_parameters(design: Design, *, rotors: bool = True) -> np.ndarray:
    """The embedded step's parameter vector for ``design`` (``inf`` = no per-rotor limit)."""
    return embedded_layout(design, rotors=rotors).values(design)


def _mix(out, l_s, d_s, f_s):
    """Eq. 1 forces of the wrench ``out`` clipped to [0, f_s], and whether one was clipped."""
    raw = rotor_forces(out[0], out[1], out[2], out[3], l_s, d_s)
    clipped = [ca.fmin(ca.fmax(f, 0.0), f_s) for f in raw]
    # one comparison: F_i − clip(F_i) is exactly zero iff F_i is within [0, f_s]
    excess = ca.fabs(raw[0] - clipped[0])
    for f, c in zip(raw[1:], clipped[1:], strict=True):
        excess = ca.fmax(excess, ca.fabs(f - c))
    return clipped, excess > 0.0


def rotor_mixer(*, name: str = "vdva_mixer") -> ca.Function:
    """(w, rotor) → (forces, clipped): what :func:`embedded_step` does after the step.

    ``w``: (u, τ_φ, τ_θ, τ_ψ), N, N·m; ``rotor``: (l, d, F_max) already checked (m, m, N);
    ``forces``: F_1..F_4 of Eq. 1 clipped to [0, F_max], N; ``clipped``: 1 if one was.
    The generated C calls it behind its own check of the rotor parameters.
    """
    w, rotor = ca.SX.sym("w", 4), ca.SX.sym("rotor", 3)
    clipped, limited = _mix(w, rotor[0], rotor[1], rotor[2])
    return ca.Function(name, [w, rotor], [ca.vertcat(*clipped), limited], ["w", "rotor"],
                       ["forces", "clipped"], {"cse": True})


def embedded_step(design: Design, *, rotors: bool = True, name: str = "vdva_embedded_step") -> ca.Function:
    """(y, r, xi, p[, rotor_speed]) → (out, xi_next, status[, forces]): the step that ``vdva
    codegen`` compiles (``rotor_speed`` with moving absorbers).

    Without ``rotors`` this is :func:`~vdva_design.model.discrete_controller.discrete_step` itself.
    With them, ``p`` gains :data:`~vdva_design.model.layout.ROTORS` and a fourth output holds
    F_1..F_4 (N) from Eq. 1, each clipped to [0, max_rotor_force]; status bits 9 and
    10 (:mod:`~vdva_design.model.status_word`) report clipping and invalid rotor parameters.
    """
    if not rotors:
        return discrete_step(design, name=name)
    step = discrete_step(design, name=f"{name}_core")
    n_core = len(step_layout(design))
    args = [ca.SX.sym(n, step.size1_in(i)) for i, n in enumerate(step.name_in())]
    P = ca.SX.sym("p", n_core + len(ROTORS))
    args[3] = P
    out, xi_next, status = step(args[0], args[1], args[2], P[:n_core], *args[4:])
    l, d, fmax = P[n_core], P[n_core + 1], P[n_core + 2]
    v = design.vehicle
    # Guard before dividing by l and d; NaN fails every comparison, so it is caught too.
    ok = ca.logic_and(ca.logic_and(ca.logic_and(l > 0, l < ca.inf),
                                   ca.logic_and(d > 0, d < ca.inf)), fmax > 0)
    l_s = ca.if_else(ok, l, v.arm_length)
    d_s = ca.if_else(ok, d, v.drag_coefficient)
    f_s = ca.if_else(ok, fmax, v.max_rotor_force if math.isfinite(v.max_rotor_force) else ca.inf)
    clipped, limited = _mix(out, l_s, d_s, f_s)
    status = (status + limited * (1 << ROTOR_CLIPPED_STATUS_BIT)
              + ca.logic_not(ok) * (1 << ROTOR_PARAMETER_STATUS_BIT))
    # calling an SX function on SX symbols inlines it: one flat graph to generate
    # a design with moving absorbers keeps its fifth input, the rotor speed
    return ca.Function(name, [*args[:3], P, *args[4:]], [out, xi_next, status, ca.vertcat(*clipped)],
                       step.name_in(), ["out", "xi_next", "status", "forces"])
