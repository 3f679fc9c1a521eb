"""Where a flight asked the rotors for what they cannot give: Eq. 1's first negative or saturated force.

The rigid-body plant turns the controller's wrench w = (u, τ_φ, τ_θ, τ_ψ) into rotor forces by
Eq. 1 (the design's arm l and drag ratio c),

    F_1 = u/4 − τ_θ/(2l) − τ_ψ/(4c),   F_2 = u/4 + τ_φ/(2l) + τ_ψ/(4c),
    F_3 = u/4 + τ_θ/(2l) − τ_ψ/(4c),   F_4 = u/4 − τ_φ/(2l) + τ_ψ/(4c),

and a rotor gives only F ∈ [0, F_max]: below 0 it gives 0, above F_max it gives F_max, and the
wrench applied is no longer the one the law inverts. :func:`first_rotor_limit` finds the first
step where that happens, the rotor, its force, the wrench, and which of the four terms pushed
it out (the *channel*: ``z`` for u/4, else the torque's axis); :meth:`RotorLimit.text` says it
in one line, with the disturbances acting then.

Examples
--------
>>> import numpy as np
>>> from vdva_design.design import paper_design
>>> F = rotor_force_history(paper_design(), np.array([[9.81, 0.0, 0.0, 0.5]]))
>>> [round(float(f), 3) for f in F[0]]
[-5.36, 10.265, -5.36, 10.265]
>>> lim = first_rotor_limit(paper_design(), [0.0, 0.001], np.array([[9.81, 0, 0, 0], [9.81, 0, 0, 0.5]]))
>>> lim.time, lim.rotor, lim.channel, lim.kind
(0.001, 1, 'psi', 'negative')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vdva_design.analysis.authority import authority_check
from vdva_design.design import Design
from vdva_design.model.rotors import rotor_forces
from vdva_design.scenarios.scenario import Scenario

__all__ = ["CHANNELS", "RotorLimit", "first_rotor_limit", "rotor_force_history"]

#: The terms of Eq. 1's rotor forces, in the wrench's order.
CHANNELS = ("z", "phi", "theta", "psi")

_SYMBOL = {"z": "u/4", "phi": "τ_φ", "theta": "τ_θ", "psi": "τ_ψ"}


def _n(x: float, digits: int = 3) -> str:
    return "∞" if math.isinf(x) else f"{x:.{digits}g}".replace("-", "−")


def rotor_force_history(design: Design, wrench) -> np.ndarray:
    """Eq. 1's rotor forces for each row (u, τ_φ, τ_θ, τ_ψ) of ``wrench``, N: shape (n, 4), unclipped."""
    v = design.vehicle
    w = np.asarray(wrench, dtype=float).reshape(-1, 4)
    return np.array(rotor_forces(*w.T, v.arm_length, v.drag_coefficient)).T.reshape(-1, 4)


def _terms(design: Design, w: np.ndarray) -> np.ndarray:
    """(4 rotors × 4 channels): each term of Eq. 1's F_i for the wrench ``w``, N."""
    v = design.vehicle
    a, b = 0.5 / v.arm_length, 0.25 / v.drag_coefficient
    sign = np.array([[1, 0, -1, -1], [1, 1, 0, 1], [1, 0, 1, -1], [1, -1, 0, 1]], dtype=float)
    return sign * np.array([0.25, a, a, b]) * w


@dataclass(frozen=True)
class RotorLimit:
    """The first step where Eq. 1 asks a rotor for a force outside [0, F_max].

    Attributes
    ----------
    time : float
        s.
    rotor : int
        1–4 (Eq. 1's numbering).
    force : float
        What Eq. 1 asks of it, N.
    kind : {"negative", "saturated"}
    max_force : float
        F_max of the plant's rotors, N (``inf``: none).
    wrench : tuple of 4 float
        (u (N), τ_φ, τ_θ, τ_ψ (N·m)) the controller asked for there.
    channel : str
        The term that pushed the force out most: ``z`` (u/4) or the torque's axis.
    term : float
        That term of F_rotor, N.
    yaw_authority : float
        c·u there, N·m: the yaw torque the rotors give at that thrust (less what τ_φ, τ_θ take).
    """

    time: float
    rotor: int
    force: float
    kind: str
    max_force: float
    wrench: tuple[float, float, float, float]
    channel: str
    term: float
    yaw_authority: float

    def text(self, design: Design | None = None, scenario: Scenario | None = None) -> str:
        """One line: when, which rotor, the wrench, the term, and the disturbances acting then
        (each with its share of the authority, when ``design`` and ``scenario`` are given)."""
        u, tp, tt, ty = self.wrench
        bound = "a negative force" if self.kind == "negative" else \
            f"more than its {_n(self.max_force)} N"
        text = (f"Eq. 1 first asks rotor {self.rotor} for {bound} at t = {self.time:.4g} s "
                f"({_n(self.force)} N; u = {_n(u)} N, τ = ({_n(tp)}, {_n(tt)}, {_n(ty)}) N·m; "
                f"its {_SYMBOL[self.channel]} term {_n(self.term)} N the most; the yaw authority "
                f"c·u = {_n(self.yaw_authority)} N·m there)")
        if design is None or scenario is None:
            return text + "."
        acting = [e for e in authority_check(design, scenario).entries
                  if e.disturbance.start < self.time and e.amplitude > 0.0]
        own = [e for e in acting if e.disturbance.axis == self.channel]
        if not acting:
            return text + ", before any disturbance acts: the manoeuvre's own demand."
        return text + ", while " + "; ".join(e.describe() for e in (own or acting)) + \
            (" acts" if len(own or acting) == 1 else " act") + "."


def first_rotor_limit(design: Design, t, wrench, max_force: float = math.inf) -> RotorLimit | None:
    """The first row of ``wrench`` (times ``t``, s) whose Eq. 1 forces leave [0, ``max_force``] (N).

    None when none does.
    """
    w = np.asarray(wrench, dtype=float).reshape(-1, 4)
    if w.size == 0:
        return None
    forces = rotor_force_history(design, w)
    out = np.flatnonzero((forces.min(axis=1) < 0.0) | (forces.max(axis=1) > max_force))
    if out.size == 0:
        return None
    k = int(out[0])
    low = forces[k].min() < 0.0
    rotor = int(np.argmin(forces[k]) if low else np.argmax(forces[k]))
    terms = _terms(design, w[k])[rotor]
    j = int(np.argmin(terms) if low else 0 if terms[0] > max_force else np.argmax(terms[1:]) + 1)
    return RotorLimit(time=float(np.asarray(t)[k]), rotor=rotor + 1, force=float(forces[k, rotor]),
                      kind="negative" if low else "saturated", max_force=float(max_force),
                      wrench=tuple(float(x) for x in w[k]), channel=CHANNELS[j],
                      term=float(terms[j]),
                      yaw_authority=float(design.vehicle.drag_coefficient * w[k, 0]))
