"""All proofs of a design, in a stable order (:func:`prove_design`).
"""

from __future__ import annotations

from dataclasses import dataclass

from vdva_design.design import AXES, Design
from vdva_design.model.axis_loop import cached_axis_loop
from vdva_design.proofs.error_dynamics import (
    prove_error_polynomial,
    prove_feedback_linearisation,
    prove_internal_model,
    prove_rejection,
)
from vdva_design.proofs.proof import Proof
from vdva_design.proofs.resonant_equivalence import prove_resonant_equivalence
from vdva_design.proofs.stability import prove_hurwitz, prove_lyapunov

__all__ = [
    "DesignProofs",
    "prove_design",
]


@dataclass
class DesignProofs:
    """All proofs of a design, in a stable order."""

    design: Design
    proofs: list[Proof]

    @property
    def verified(self) -> bool:
        """True iff every proof holds."""
        return all(p.verified for p in self.proofs)

    def failures(self) -> list[Proof]:
        """The proofs that do not hold."""
        return [p for p in self.proofs if not p.verified]

    def by_key(self, key: str) -> list[Proof]:
        """The proofs with ``key`` (one per axis for the per-axis proofs)."""
        return [p for p in self.proofs if p.key == key]


# --------------------------------------------------------------------------- all

def prove_design(design: Design, *, coupling_sign: int = 1) -> DesignProofs:
    """Run every proof for ``design``: proof 1 once, proofs 2–7 on every axis.

    Axes with the same (M kind, N) share their symbolic work only in being fast;
    each axis is proved with its own symbols and checked with its own numbers.
    ``coupling_sign=-1`` proves the deliberately wrong controller (the proofs
    must then fail).
    """
    proofs = [prove_feedback_linearisation()]
    for a in AXES:
        n = len(design.axes[a].absorbers)
        loop = cached_axis_loop(a, n, coupling_sign)
        hur = prove_hurwitz(loop, design)
        proofs += [prove_error_polynomial(loop), hur, prove_lyapunov(loop, design),
                   prove_rejection(loop, hur), prove_internal_model(loop),
                   prove_resonant_equivalence(design, a)]
    return DesignProofs(design=design, proofs=proofs)
