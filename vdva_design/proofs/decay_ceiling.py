"""The decay-rate ceiling of one absorber: no N = 1 loop decays faster than e^{−Ωt}.

With Ω fixed, the quartic of Eq. 17 has a1 = Ω²·a3. Write it as two real
quadratic factors s² + b_i s + c_i (every real quartic splits so: pair the complex
roots with their conjugates, the real ones in any way). Then

* a1 − Ω² a3 = b1 (c2 − Ω²) + b2 (c1 − Ω²), which must vanish;
* every root decays at least at rate α ≥ 0 iff each shifted factor
  (s − α)² + b_i (s − α) + c_i has non-negative coefficients, which forces
  b_i ≥ 2α and c_i ≥ α²;
* so α > Ω would make both c_i > Ω² and the sum above strictly positive — a
  contradiction. Hence α ≤ Ω, with equality for the quadruple pole at −Ω:
  β0 = MΩ², β1 = 4MΩ, k_a = 4MΩ², m_a = 4M (M = m or J).

:func:`prove_decay_ceiling` checks each step with SymPy on the model's own
polynomial (from :mod:`vdva_design.model.coefficient_map`) and returns the steps.

Examples
--------
>>> proof = prove_decay_ceiling("x")
>>> proof.holds
True
>>> proof.gains["beta1"]
4*Omega_1*m
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import sympy as sp

from vdva_design.model.coefficient_map import symbolic_coefficient_map

__all__ = ["CeilingProof", "ProofStep", "prove_decay_ceiling"]


@dataclass(frozen=True)
class ProofStep:
    """One checked step: a statement, the SymPy expression it rests on, and the verdict."""

    statement: str
    expression: sp.Expr
    holds: bool


@dataclass(frozen=True)
class CeilingProof:
    """The N = 1 decay-rate ceiling α ≤ Ω for one axis, step by step.

    Attributes
    ----------
    axis : str
    steps : list of ProofStep
    gains : dict
        The gains that reach the ceiling (quadruple pole at −Ω), as expressions in
        M and Ω: ``beta0``, ``beta1``, ``ka``, ``ma``.
    """

    axis: str
    steps: list[ProofStep] = field(default_factory=list)
    gains: dict = field(default_factory=dict)

    @property
    def holds(self) -> bool:
        """True iff every step was verified."""
        return bool(self.steps) and all(step.holds for step in self.steps)

    def to_markdown(self) -> str:
        """The proof as Markdown with LaTeX, one bullet per step."""
        lines = [f"### Decay-rate ceiling, axis {self.axis} (N = 1)", ""]
        for step in self.steps:
            mark = "✓" if step.holds else "✗"
            lines.append(f"- {mark} {step.statement}: ${sp.latex(step.expression)}$")
        return "\n".join(lines) + "\n"


@functools.cache
def prove_decay_ceiling(axis: str = "x") -> CeilingProof:
    """Prove, with SymPy, that one absorber caps the slowest decay rate of ``axis`` at Ω.

    Returns
    -------
    CeilingProof
        ``.holds`` is True when every step is an identity or a sign fact SymPy
        establishes from the positivity of the symbols.
    """
    c0, G, theta, M, (omega,) = symbolic_coefficient_map(axis, 1)
    a3, _a2, a1, _a0 = list(c0 + G * sp.Matrix(theta))
    steps: list[ProofStep] = []

    # Step 1 (Eq. 17, Ω fixed): the structural constraint a1 = Ω² a3.
    structure = sp.simplify(a1 - omega**2 * a3)
    steps.append(ProofStep("Eq. 17 with m_a = k_a/Ω² has a1 − Ω² a3 = 0", structure,
                           structure == 0))

    # Step 2: in factored form the constraint reads b1 (c2 − Ω²) + b2 (c1 − Ω²) = 0.
    s = sp.Symbol("s")
    b1, b2, c1, c2 = sp.symbols("b_1 b_2 c_1 c_2", positive=True)
    quartic = sp.Poly(sp.expand((s**2 + b1 * s + c1) * (s**2 + b2 * s + c2)), s)
    q3, _q2, q1, _q0 = quartic.all_coeffs()[1:]
    factored = b1 * (c2 - omega**2) + b2 * (c1 - omega**2)
    ident = sp.expand(q1 - omega**2 * q3 - factored)
    steps.append(ProofStep("for (s² + b1 s + c1)(s² + b2 s + c2): a1 − Ω² a3 = "
                           "b1(c2 − Ω²) + b2(c1 − Ω²)", ident, ident == 0))

    # Step 3: decay rate ≥ α on a factor forces c ≥ α². Shift s → s − α; the shifted
    # quadratic s² + u s + w is Hurwitz-or-marginal iff u, w ≥ 0, and c − α² = w + α u.
    alpha, b, c = sp.symbols("alpha b c", positive=True)
    u, w = sp.symbols("u w", nonnegative=True)
    shifted = sp.Poly(sp.expand((s - alpha) ** 2 + b * (s - alpha) + c), s).all_coeffs()
    gap = sp.expand((c - alpha**2) - (shifted[2] + alpha * shifted[1]))
    steps.append(ProofStep("shifted factor: c − α² = w + α·u with u = b − 2α, "
                           "w = α² − bα + c", gap, gap == 0))
    steps.append(ProofStep("so u, w ≥ 0 imply c ≥ α²", w + alpha * u,
                           bool((w + alpha * u).is_nonnegative)))

    # Step 4: α > Ω would give c_i = Ω² + d_i with d_i > 0, and the constraint > 0.
    d1, d2 = sp.symbols("d_1 d_2", positive=True)
    excess = sp.expand(factored.subs({c1: omega**2 + d1, c2: omega**2 + d2}))
    steps.append(ProofStep("if both c_i > Ω² the constraint is strictly positive (so α ≤ Ω)",
                           excess, bool(excess.is_positive)))

    # Step 5: the ceiling is reached by (s + Ω)⁴; solve c0 + Gθ = its coefficients.
    target = sp.Poly(sp.expand((s + omega) ** 4), s).all_coeffs()[1:]
    sol = sp.solve(list(c0 + G * sp.Matrix(theta) - sp.Matrix(target)), theta, dict=True)
    gains = {}
    if len(sol) == 1:
        beta0, beta1, ka = (sp.factor(sol[0][t]) for t in theta)
        gains = {"beta0": beta0, "beta1": beta1, "ka": ka, "ma": sp.factor(ka / omega**2)}
        expected = {"beta0": M * omega**2, "beta1": 4 * M * omega, "ka": 4 * M * omega**2,
                    "ma": 4 * M}
        ok = all(sp.simplify(gains[k] - expected[k]) == 0 for k in expected)
        steps.append(ProofStep("(s + Ω)⁴ is reached by β0 = MΩ², β1 = 4MΩ, k_a = 4MΩ², "
                               "m_a = 4M", sp.Matrix([gains[k] for k in expected]), ok))
    else:
        steps.append(ProofStep("(s + Ω)⁴ is reachable", sp.Integer(0), False))
    return CeilingProof(axis=axis, steps=steps, gains=gains)
