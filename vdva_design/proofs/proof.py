"""The :class:`Proof` value: one property of one design, with its SymPy steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

__all__ = [
    "SYMBOLIC_HURWITZ_MAX_N",
    "Proof",
]

#: Largest N for which the Hurwitz determinants are factored symbolically.
#: N = 3 takes about a minute per axis for the determinants alone; beyond
#: this bound the design's numbers are checked exactly instead.
SYMBOLIC_HURWITZ_MAX_N = 2


@dataclass
class Proof:
    """One proved (or refuted) property.

    Attributes
    ----------
    key : str
        Stable identifier, e.g. ``"hurwitz"``.
    title : str
    axis : str or None
        The axis, or None for a property of the whole vehicle.
    statement : str
        What is claimed (Markdown with LaTeX).
    steps : list of str
        The derivation, one Markdown/LaTeX paragraph a step.
    verified : bool
        True iff SymPy established every identity of the statement.
    reason : str
        Why it failed (empty when verified).
    scope : str
        ``"symbolic"`` (for all positive parameters) or ``"design"`` (for this
        design's numbers, exact rational arithmetic).
    seconds : float
        Time spent.
    """

    key: str
    title: str
    axis: str | None
    statement: str
    steps: list[str] = field(default_factory=list)
    verified: bool = False
    reason: str = ""
    scope: str = "symbolic"
    seconds: float = 0.0


def _tex(expr) -> str:
    return sp.latex(expr)


def _is_zero(expr) -> bool:
    """Identity check: expr ≡ 0 (exact cancellation for rational expressions, else simplify)."""
    expr = sp.sympify(expr)
    if not expr.atoms(sp.Function):
        return sp.cancel(sp.together(expr)) == 0
    return sp.simplify(expr) == 0


def _axis_tex(a: str) -> str:
    return {"phi": "\\phi", "theta": "\\theta", "psi": "\\psi"}.get(a, a)
