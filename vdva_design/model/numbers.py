"""One map from a design to the numbers of the model's symbols (the design → numbers map).

Every numeric consumer (linear loops, the discrete step, the C parameters) substitutes
through :func:`axis_numbers` or :func:`design_substitutions`.
"""

from __future__ import annotations

import sympy as sp

from vdva_design.design import AXES, Design
from vdva_design.model.equations import ControllerModel

__all__ = [
    "axis_numbers",
    "design_substitutions",
]


def axis_numbers(design: Design, axis: str) -> tuple[float, ...]:
    """(M, β0, β1, k_a,1 … k_a,N, m_a,1 … m_a,N) of ``axis`` in ``design`` (SI units).

    The one map from a design to the numbers of an axis loop: the order of every
    lambdified function of the loop (:mod:`vdva_design.analysis.linear_loop`), of the loop's symbols
    (:meth:`vdva_design.model.axis_loop.AxisLoopModel.numeric_subs`) and of the axis entries of
    :func:`design_substitutions` and the discrete step's parameter vector.

    >>> from vdva_design.design import paper_design
    >>> axis_numbers(paper_design(), "x")                # m, Eq. 22, k_a = m_a Ω², m_a = m/2
    (0.98, 25.0, 1.0, 12.25, 0.49)
    """
    loop = design.axes[axis]
    return (float(design.vehicle.axis_inertia(axis)), float(loop.beta0), float(loop.beta1),
            *(float(a.stiffness) for a in loop.absorbers), *(float(a.mass) for a in loop.absorbers))


def design_substitutions(model: ControllerModel, design: Design) -> dict[sp.Symbol, float]:
    """Map every parameter symbol of ``model`` to its number in ``design`` (SI units)."""
    vh = design.vehicle
    p = model.vehicle
    sub = {p.m: vh.mass, p.g: vh.g, p.Jx: vh.inertia[0], p.Jy: vh.inertia[1],
           p.Jz: vh.inertia[2], p.Jr: vh.rotor_inertia, p.Omega_n: vh.rotor_speed}
    for a in AXES:
        s, n = model.axes[a], len(design.axes[a].absorbers)
        if len(s.ka) != n:
            raise ValueError(f"model has {len(s.ka)} absorbers on {a}, design {n}")
        _M, *numbers = axis_numbers(design, a)
        sub.update(zip((s.beta0, s.beta1, *s.ka, *s.ma), numbers, strict=True))
    if model.filter_params:
        sub[model.filter_params[0]] = design.controller.filter_omega
        sub[model.filter_params[1]] = design.controller.filter_zeta
    return sub
