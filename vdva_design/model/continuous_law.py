"""The continuous-time law of Eqs. 13–16 inside the discrete law's frame, limits and all.

The paper's controller (:func:`~vdva_design.model.equations.build_controller`) is Eqs. 13–16
alone, with no limit: flown as it stands, a run may ask for far more than the actuators give
(paper-2.4 asks the 0.98 kg vehicle for 1.9 kN·m of pitch torque, against a stated 5 N·m).
The discrete step applies the limits of its frame
(:func:`~vdva_design.model.linearising_frame.linearising_frame`): the tilt limit on θ*, φ*
(status bit 3), the measured tilt limited before 1/(cos φ cos θ) (bit 4), u within
[0, max_thrust] (bit 5), each |τ_i| ≤ max_torque_i (bit 6) and the vertical force of
Eqs. 15–16 kept ≥ 0.1 m g (bit 8). This module is that same frame around Eq. 14's
*continuous* PD + absorbers, so the continuous closed loop
(:mod:`vdva_design.sim.loop_functions`) applies the same limits, from the same expressions,
to what reaches the plant, and raises the same status bits:

* each absorber's state (η_k, η̇_k) has the derivative (η̇_k, η̈_k) of Eq. 14's
  :func:`~vdva_design.model.equations.axis_law`, η̈_k = −(k_a,k/m_a,k)(η_k − e), with the
  error e of the frame (so of the tilt-limited φ*, θ* on the attitude axes);
* the command filter's state (φ_c, φ̇_c, θ_c, θ̇_c) has the derivative (φ̇_c, φ̈_c, …), φ̈_c
  the model's :func:`~vdva_design.model.equations.command_filter` of the limited φ*;
* the numbers are the discrete step's (:func:`~vdva_design.model.layout.step_layout`:
  vehicle, limits, filter) and the continuous gains of
  :func:`~vdva_design.model.numbers.axis_numbers` (β0, β1, k_a, m_a).

Within every limit the law is Eqs. 13–16 exactly (each limit is a min/max or a select that
passes its value through), so an unsaturated run is the paper's.

Examples
--------
>>> import numpy as np
>>> from vdva_design.design import paper_design
>>> f = continuous_law_function(paper_design())
>>> out, xi_dot, flags = f(np.zeros(12), np.zeros(12), np.zeros(16))
>>> round(float(out[0]), 4), float(flags)                   # hover: u = m g, no limit
(9.6138, 0.0)
>>> y = np.zeros(12); y[3] = 1.0                            # 1 rad of roll, 5 N·m allowed
>>> out, _, flags = f(y, np.zeros(12), np.zeros(16))
>>> float(out[1]), int(flags) >> 6 & 1                      # τ_φ held at −5 N·m, bit 6
(-5.0, 1)
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from vdva_design.design import AXES, Design
from vdva_design.model.casadi_bridge import CasadiEvaluator
from vdva_design.model.equations import axis_law, axis_symbols, command_filter
from vdva_design.model.layout import step_layout
from vdva_design.model.linearising_frame import Frame, linearising_frame, model_mapping
from vdva_design.model.numbers import axis_numbers

__all__ = ["ContinuousLaw", "continuous_law", "continuous_law_function", "continuous_state_size"]


@dataclass(frozen=True)
class ContinuousLaw:
    """The continuous law's values as CasADi SX expressions.

    Attributes
    ----------
    frame : Frame
        The discrete step's frame around Eq. 14 (:class:`~vdva_design.model.linearising_frame.Frame`):
        its ``out`` (u, τ_φ, τ_θ, τ_ψ) after saturation is what reaches the plant, its
        ``flags`` the :data:`~vdva_design.model.status_word.LIMIT_BITS` that hold, its ``v``, ``star`` and
        ``attitude_ref`` the virtual controls, θ*, φ* after the tilt limit and the references
        the attitude loops track.
    xi_dot : ca.SX
        dξ/dt of the controller state (absorbers' (η, η̇) in :data:`AXES` order, then the
        command filter's φ_c, φ̇_c, θ_c, θ̇_c when the design uses it).
    """

    frame: Frame
    xi_dot: ca.SX


def continuous_state_size(design: Design) -> int:
    """Entries of the continuous controller state: 2 per absorber, 4 with the command filter."""
    return 2 * sum(design.absorber_counts()) + (
        4 if design.controller.attitude_reference == "filter" else 0)


def continuous_law(design: Design, y, r, xi) -> ContinuousLaw:
    """The continuous law of ``design`` on measurement ``y`` (12, Eq. 3's order), setpoint
    ``r`` (12) and controller state ``xi`` (:func:`continuous_state_size`); see
    :class:`ContinuousLaw`. A design with moving absorbers has no continuous law (its Ω
    moves with a sampled rotor speed or estimate): ``ValueError``."""
    if design.adaptive_absorbers():
        raise ValueError("moving absorbers (source 'rotor' or 'estimate') have no continuous law")
    par = step_layout(design).numbers(design)
    cas = CasadiEvaluator(model_mapping(y, r, par))
    mapping = cas.mapping

    gains, eta, k = {}, {}, 0
    for a, n in zip(AXES, design.absorber_counts(), strict=True):
        gains[a] = g = axis_symbols(a, n)
        _M, *numbers = axis_numbers(design, a)      # β0, β1, k_a…, m_a…
        mapping.update(zip((g.beta0, g.beta1, *g.ka, *g.ma), numbers, strict=True))
        eta[a] = [(xi[k + 2 * j], xi[k + 2 * j + 1]) for j in range(n)]
        k += 2 * n
    e_sym, de_sym = sp.symbols("e_sym de_sym", real=True)
    eta_dot: dict = {}

    def axis_v(a, e_val, de_val):        # Eq. 14: v, and η̈_k of the axis's absorbers
        eta_syms = sp.symbols(f"eta_{a}_0:{len(eta[a])}", real=True) if eta[a] else ()
        extra = {e_sym: e_val, de_sym: de_val}
        extra.update({s: eta[a][j][0] for j, s in enumerate(eta_syms)})
        v_expr, eta_dd = axis_law(e_sym, de_sym, eta_syms, gains[a])
        v_val = cas(v_expr, extra)
        eta_dot[a] = [x for (_h, dh), dd in zip(eta[a], eta_dd, strict=True)
                      for x in (dh, cas(dd))]
        return v_val

    frame = linearising_frame(design, y, r, xi[k:], par, cas, axis_v)
    xi_dot = [x for a in AXES for x in eta_dot[a]]
    if design.controller.attitude_reference == "filter":   # φ_c, φ̇_c, θ_c, θ̇_c
        theta_star, phi_star = frame.star[0], frame.star[1]
        for j, star in enumerate((phi_star, theta_star)):
            c, dc = xi[k + 2 * j], xi[k + 2 * j + 1]
            xi_dot += [dc, command_filter(star, c, dc, par["filter_w2"], par["filter_2zw"])]
    return ContinuousLaw(frame=frame, xi_dot=ca.vertcat(*xi_dot) if xi_dot else ca.SX(0, 1))


def continuous_law_function(design: Design) -> ca.Function:
    """(y, r, xi) → (out, xi_dot, flags): :func:`continuous_law` as a CasADi function."""
    Y, R = ca.SX.sym("y", 12), ca.SX.sym("r", 12)
    XI = ca.SX.sym("xi", continuous_state_size(design))
    law = continuous_law(design, Y, R, XI)
    return ca.Function("vdva_continuous_law", [Y, R, XI],
                       [law.frame.out, law.xi_dot, law.frame.flags],
                       ["y", "r", "xi"], ["out", "xi_dot", "flags"])
