"""The decay-rate ceiling of one axis with two absorbers (N = 2), proved.

Eq. 17 generalised to two absorbers at Ω1 < Ω2 (r = Ω2/Ω1) has the sextic

    M·p(s) = (M s² + β1 s + β0)·Q(s) + s²·(k1 (s² + Ω2²) + k2 (s² + Ω1²)),  Q = (s² + Ω1²)(s² + Ω2²).

A monic sextic is reachable with positive gains iff it is Hurwitz and its odd
part vanishes at s = jΩ1, jΩ2 (:mod:`vdva_design.model.coefficient_map`); by Hermite–Biehler
the phase of a Hurwitz p then is arg p(jΩ1) = π and arg p(jΩ2) = 2π. Split p
into three real quadratic factors s² + b s + c with phases (A, B) ∈ (0, π)² at
(Ω1, Ω2), so ΣA = π and ΣB = 2π. Every root decays at rate ≥ α iff each factor
has b ≥ 2α and c ≥ bα − α². With t = cot A fixed, cot B = tΩ1/Ω2 − (Ω2² − Ω1²)/(bΩ2)
grows with b, so:

* the largest B for a given A is reached at b = 2α (a pair on Re s = −α), call it G_α(A);
* the smallest B for a given A is reached with a real root at −α (or one at −∞).

The sup of the decay rate α* is then (value, in 1/s)

* r ≤ 3: α* = (√3/2)(Ω2 − Ω1), **attained** by the triple pair
  p = (s² + √3(Ω2 − Ω1) s + Ω1Ω2)³. Proof: at α*, G'(A) ≤ Ω1/Ω2 exactly on
  cot A ≤ 1/√3 (a factored polynomial sign), so G lies under its tangent at π/3
  and ΣG(A_i) ≤ 2π with equality only for A_i = π/3; G_α decreases in α.
* r > 3: α* is the root of H(α) = 2π, H(α) = k·atan(Ω2/α) + atan(r·tan(π − k·y)),
  y = atan(Ω1/α), k = ⌊π/y⌋: the least phase at Ω2 over real roots ≤ −α with
  phase π at Ω1 (a concave sum, minimal at a vertex). For 3 < r ≤ 2 + √5 (k = 5)
  it is **attained** by (s + α*)⁵(s + σ); for r > 2 + √5 (k = 4) it is a sup,
  approached by (s + α)⁴(s + σ1)(s + σ2) with σ2 → ∞ (β1 → ∞).

N = 1 consistency: α* → Ω1 (the one-absorber ceiling of :mod:`vdva_design.proofs.decay_ceiling`)
as Ω2/Ω1 → ∞, and α* → 0 as Ω2 → Ω1 (equal absorbers leave the mode s = ±jΩ undamped).

Examples
--------
>>> c = two_absorber_ceiling(3.0, 7.0)
>>> round(c.value, 6), c.attained, c.proved
(3.464102, True, True)
>>> [round(float(g), 4) for g in c.theta(1.0)]   # β0, β1, k1, k2 for M = 1
[21.0, 20.7846, 38.4, 89.6]
>>> round(two_absorber_ceiling(1.0, 100.0).value, 4)
1.0002
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from scipy.optimize import brentq

from vdva_design.design import ConfigError, Design
from vdva_design.proofs.decay_ceiling import ProofStep, prove_decay_ceiling

__all__ = ["CeilingN2", "TwoAbsorberProof", "ceiling_proved", "decay_ceiling",
           "prove_two_absorber_ceiling", "two_absorber_ceiling"]

#: Frequency ratio Ω2/Ω1 up to which the triple pair is optimal.
RATIO_TRIPLE_PAIR = 3.0
#: Frequency ratio Ω2/Ω1 up to which the ceiling is attained (2 + √5 = tan(2π/5)/tan(π/5)).
RATIO_ATTAINED = 2.0 + math.sqrt(5.0)


@dataclass(frozen=True)
class CeilingN2:
    """The N = 2 decay-rate ceiling of one axis and a design at (or near) it.

    Attributes
    ----------
    omegas : tuple of float
        (Ω1, Ω2), rad/s, sorted.
    value : float
        sup of the slowest decay rate α = −max Re(pole) over all positive gains, 1/s.
    proved : bool
        True: ``value`` rests on :func:`prove_two_absorber_ceiling` (every step holds).
    method : str
        One line: which case of the proof gives ``value``.
    attained : bool
        True when a design reaches ``value`` exactly; False when it is a sup
        (Ω2/Ω1 > 2 + √5) and :meth:`theta` is ``rel_gap``-suboptimal.
    design_rate : float
        Decay rate of the design returned by :meth:`theta`, 1/s.
    poles : ndarray of complex
        Poles of that design (exact, from its factored form), 1/s.
    rel_gap : float
        1 − design_rate/value (0 when attained).
    """

    omegas: tuple[float, float]
    value: float
    proved: bool
    method: str
    attained: bool
    design_rate: float
    poles: np.ndarray = field(repr=False)
    rel_gap: float = 0.0

    @property
    def monic(self) -> np.ndarray:
        """Monic closed-loop polynomial of the design (highest power first)."""
        return np.real(np.poly(self.poles))

    def theta(self, M: float) -> np.ndarray:
        """Gains θ = (β0, β1, k1, k2) of the design for inertia ``M``.

        Parameters
        ----------
        M : float
            m (kg) or J (kg·m²) of the axis; every gain scales with M.

        Returns
        -------
        ndarray, shape (4,)
            β0 (N/m or N·m/rad), β1 (N·s/m or N·m·s/rad), k1, k2 (as β0);
            m_a,k = k_k/Ω_k².
        """
        if not M > 0:
            raise ConfigError("inertia", f"must be > 0, got {M!r}")
        w1, w2 = self.omegas
        p = self.monic
        at = [np.polyval(p, 1j * w).real for w in (w1, w2)]
        beta0 = p[-1] / (w1**2 * w2**2)
        beta1 = p[1]
        k1 = -at[0] / (w1**2 * (w2**2 - w1**2))
        k2 = -at[1] / (w2**2 * (w1**2 - w2**2))
        return M * np.array([beta0, beta1, k1, k2])


def _phase_real(omega: float, sigma: float) -> float:
    """Phase (rad) of jω + σ, σ > 0 possibly inf."""
    return math.atan2(omega, sigma)


def _h_rate(alpha: float, w1: float, w2: float) -> tuple[float, int, float]:
    """(H(α) − 2π, k, leftover phase) for the real-root bound of the r > 3 case."""
    y = math.atan2(w1, alpha)
    k = min(int(math.pi // y), 6)
    rest = max(math.pi - k * y, 0.0)
    value = k * math.atan2(w2, alpha) + math.atan2(w2 * math.tan(rest), w1)
    return value - 2 * math.pi, k, rest


def _far_root_design(alpha: float, w1: float, w2: float) -> np.ndarray | None:
    """Poles (s + α)⁴(s + σ1)(s + σ2) with phases π, 2π at Ω1, Ω2 (k = 4 case), or None."""
    y = math.atan2(w1, alpha)
    total_y = math.pi - 4 * y                     # phase left at Ω1 for σ1, σ2
    total_v = 2 * math.pi - 4 * math.atan2(w2, alpha)

    def phi(u: float) -> float:
        return math.atan2(w2 * math.tan(u), w1)

    def gap(u: float) -> float:
        return phi(u) + phi(total_y - u) - total_v

    if total_y <= 0 or gap(total_y / 2) < 0:
        return None
    u = brentq(gap, 0.0, total_y / 2, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=400)
    sig = [w1 / math.tan(u), w1 / math.tan(total_y - u)]
    return np.array([-alpha] * 4 + [-s for s in sig], dtype=complex)


def two_absorber_ceiling(omega1: float, omega2: float, *,
                         rel_gap: float = 1e-3) -> CeilingN2:
    """The proved sup of the decay rate of an N = 2 axis, and a design reaching it.

    Parameters
    ----------
    omega1, omega2 : float
        Absorber frequencies, rad/s, positive and distinct (either order).
    rel_gap : float
        When the sup is not attained (Ω2/Ω1 > 2 + √5), the design returned by
        :meth:`CeilingN2.theta` decays at (1 − gap)·value, gap ≤ ``rel_gap``
        (halved until the (s + α)⁴(s + σ1)(s + σ2) family exists; the gap used is
        ``CeilingN2.rel_gap``). Smaller gaps need larger gains (σ2 → ∞).

    Returns
    -------
    CeilingN2
    """
    try:
        w1, w2 = sorted((float(omega1), float(omega2)))
    except (TypeError, ValueError) as exc:
        raise ConfigError("omega", f"absorber frequencies must be numbers: {exc}") from None
    if not (math.isfinite(w1) and math.isfinite(w2) and w1 > 0):
        raise ConfigError("omega", f"absorber frequencies must be finite and > 0, got "
                          f"{omega1!r}, {omega2!r}")
    if not w2 > w1 * (1 + 1e-12):
        raise ConfigError("omega", "two absorbers at the same frequency leave an undamped "
                          "mode (the ceiling is 0): use distinct frequencies")
    if not 0 < rel_gap < 0.5:
        raise ConfigError("rel_gap", f"must be in (0, 0.5), got {rel_gap!r}")
    proved = prove_two_absorber_ceiling().holds
    r = w2 / w1
    if r <= RATIO_TRIPLE_PAIR:
        alpha = math.sqrt(3.0) / 2 * (w2 - w1)
        tau = math.sqrt(max(w1 * w2 - alpha**2, 0.0))
        poles = np.array([complex(-alpha, tau), complex(-alpha, -tau)] * 3)
        return CeilingN2((w1, w2), alpha, proved,
                         "closed form √3(Ω2 − Ω1)/2 (Ω2/Ω1 ≤ 3): triple pole pair "
                         "(s² + √3(Ω2 − Ω1)s + Ω1Ω2)³", True, alpha, poles)
    # r > 3: H(α) = 2π, H increasing; α* ∈ (Ω1, √3 Ω1].
    lo, hi = w1 * (1 + 1e-12), math.sqrt(3.0) * w1
    alpha = brentq(lambda a: _h_rate(a, w1, w2)[0], lo, hi, xtol=1e-300,
                   rtol=4 * np.finfo(float).eps, maxiter=400)
    _, k, rest = _h_rate(alpha, w1, w2)
    if k >= 5:
        sigma = w1 / math.tan(rest) if rest > 0 else math.inf
        if math.isfinite(sigma):
            poles = np.array([-alpha] * 5 + [-sigma], dtype=complex)
            return CeilingN2((w1, w2), alpha, proved,
                             "root of H(α) = 2π (3 < Ω2/Ω1 ≤ 2 + √5): quintuple pole "
                             "(s + α)⁵(s + σ)", True, alpha, poles)
    gap = rel_gap
    while True:   # the k = 4 family needs a small enough gap; halve until it exists
        rate = (1 - gap) * alpha
        poles = _far_root_design(rate, w1, w2)
        if poles is not None or gap < 1e-12:
            break
        gap /= 2
    return CeilingN2((w1, w2), alpha, proved,
                     "root of H(α) = 2π (Ω2/Ω1 > 2 + √5): sup, approached by "
                     "(s + α)⁴(s + σ1)(s + σ2), σ2 → ∞", False, rate, poles,
                     rel_gap=gap)


@dataclass(frozen=True)
class TwoAbsorberProof:
    """The N = 2 ceiling, step by step (statement, SymPy expression, verdict)."""

    steps: list[ProofStep] = field(default_factory=list)

    @property
    def holds(self) -> bool:
        """True iff every step was verified."""
        return bool(self.steps) and all(step.holds for step in self.steps)

    def to_markdown(self) -> str:
        """The proof as Markdown with LaTeX, one bullet per step."""
        lines = ["### Decay-rate ceiling with two absorbers (N = 2)", "",
                 "Standard facts used: Hermite–Biehler (a Hurwitz sextic with odd part "
                 "β1·s·Q has phase π at Ω1 and 2π at Ω2, each real quadratic factor "
                 "contributing a phase in (0, π)); a concave function on a polytope is "
                 "minimal at a vertex.", ""]
        for step in self.steps:
            mark = "✓" if step.holds else "✗"
            lines.append(f"- {mark} {step.statement}: ${sp.latex(step.expression)}$")
        return "\n".join(lines) + "\n"


def _zero(expr) -> bool:
    return sp.simplify(expr) == 0


@functools.cache
def prove_two_absorber_ceiling() -> TwoAbsorberProof:
    """Check each step of the N = 2 ceiling with SymPy.

    Returns
    -------
    TwoAbsorberProof
        ``.holds`` is True when every identity simplifies to 0 and every sign fact
        follows from the positivity of the symbols (Ω2 = Ω1 + δ, δ > 0).
    """
    s, t, x, A = sp.symbols("s t x A", real=True)
    w1, d, alpha, b, M = sp.symbols("Omega_1 delta alpha b M", positive=True)
    w2 = w1 + d
    steps: list[ProofStep] = []

    # 1. Reachability: the odd part of M·p is β1·s·Q (Eq. 17 with two absorbers).
    beta0, beta1, k1, k2 = sp.symbols("beta_0 beta_1 k_1 k_2", positive=True)
    Q = (s**2 + w1**2) * (s**2 + w2**2)
    p = sp.expand((M * s**2 + beta1 * s + beta0) * Q
                  + s**2 * (k1 * (s**2 + w2**2) + k2 * (s**2 + w1**2)))
    odd = sp.expand((p - p.subs(s, -s)) / 2)
    steps.append(ProofStep("odd part of M·p(s) is β1·s·Q(s)", sp.expand(odd - beta1 * s * Q),
                           sp.expand(odd - beta1 * s * Q) == 0))

    # 2. A factor s² + b s + c at s = jω has cot(phase) = (c − ω²)/(bω); with
    #    c = Ω1² + x b Ω1 (x = cot A) the phase B at Ω2 has the cot below.
    c = w1**2 + x * b * w1
    cotB = (c - w2**2) / (b * w2)
    formula = x * w1 / w2 - (w2**2 - w1**2) / (b * w2)
    steps.append(ProofStep("cot B = x Ω1/Ω2 − (Ω2² − Ω1²)/(b Ω2) for x = cot A",
                           sp.simplify(cotB - formula), _zero(cotB - formula)))
    dcot = sp.diff(formula, b)
    steps.append(ProofStep("at fixed A, cot B grows with b, so B falls as b grows",
                           sp.factor(dcot), bool(sp.factor(dcot).is_positive)))

    # 3. Roots ≤ −α iff b ≥ 2α and c − bα + α² ≥ 0; if some b ≥ 2α is admissible, so is 2α.
    slack = (w1**2 + alpha**2 - 2 * alpha * (alpha - x * w1)) \
        - (w1**2 + alpha**2 - b * (alpha - x * w1))
    steps.append(ProofStep("admissibility slack at b = 2α minus at b: (b − 2α)(α − xΩ1) "
                           "(≥ 0 whenever b's constraint binds)",
                           sp.factor(slack), _zero(slack - (b - 2 * alpha) * (alpha - x * w1))))
    z = sp.Symbol("z")
    edge = sp.expand((z - alpha) ** 2 + b * (z - alpha) + b * alpha - alpha**2)
    steps.append(ProofStep("at the other end c = bα − α² the factor has the real root −α "
                           "(shifted factor z² + (b − 2α) z)", edge,
                           _zero(edge - z * (z + b - 2 * alpha))))

    # 4. Case Ω2 ≤ 3Ω1. At α* = √3(Ω2 − Ω1)/2 and b = 2α*: G(A) = acot(ρ t − D).
    a_star = sp.sqrt(3) * d / 2
    rho = w1 / w2
    D = sp.simplify((w2**2 - w1**2) / (2 * a_star * w2))
    kk = (w1 + w2) / sp.sqrt(3)
    steps.append(ProofStep("D = (Ω2² − Ω1²)/(2α*Ω2) = (Ω1 + Ω2)/(√3 Ω2)",
                           sp.simplify(D - kk / w2), _zero(D - kk / w2)))
    G = sp.acot(rho * sp.cot(A) - D)
    dG = sp.diff(G, A)
    dG_formula = (rho * (1 + t**2) / (1 + (rho * t - D) ** 2)).subs(t, sp.cot(A))
    steps.append(ProofStep("G'(A) = ρ(1 + t²)/(1 + (ρt − D)²), t = cot A, ρ = Ω1/Ω2",
                           sp.simplify(dG - dG_formula), _zero(dG - dG_formula)))
    g_third = sp.simplify(rho / sp.sqrt(3) - D)
    steps.append(ProofStep("G(π/3) = 2π/3: cot G(π/3) = ρ/√3 − D = −1/√3",
                           sp.simplify(g_third + 1 / sp.sqrt(3)), _zero(g_third + 1 / sp.sqrt(3))))
    slope = sp.simplify(dG_formula.subs(A, sp.pi / 3))
    steps.append(ProofStep("G'(π/3) = Ω1/Ω2", sp.simplify(slope - rho), _zero(slope - rho)))
    sign = sp.expand((rho * t - D) ** 2 - t**2)
    fact = (kk + (w2 - w1) * t) * (w1 + w2) * (1 / sp.sqrt(3) - t) / w2**2
    steps.append(ProofStep("Ω1/Ω2 − G' has the sign of (ρt − D)² − t² = (k + (Ω2 − Ω1)t)"
                           "(Ω1 + Ω2)(1/√3 − t)/Ω2², k = (Ω1 + Ω2)/√3: G' ≤ Ω1/Ω2 iff "
                           "−k/(Ω2 − Ω1) ≤ t ≤ 1/√3", sp.simplify(sign - fact),
                           _zero(sign - fact)))
    # Hence h = L − G (L: tangent at π/3) falls on (0, π/3], rises up to A2 = acot(−k/(Ω2 − Ω1)).
    # A_max = 2 atan(Ω1/α*) ≤ A2: π − A_max = 2 atan(α*/Ω1) ≥ atan(α*/Ω1)
    # ≥ atan(2α*/(Ω1 + Ω2)) = atan((Ω2 − Ω1)/k) = π − A2, as Ω1 + Ω2 − 2Ω1 = δ > 0.
    tan_gap = sp.simplify((w2 - w1) / kk - 2 * a_star / (w1 + w2))
    steps.append(ProofStep("π − A2 = atan((Ω2 − Ω1)/k) = atan(2α*/(Ω1 + Ω2))",
                           tan_gap, tan_gap == 0))
    steps.append(ProofStep("2α*/(Ω1 + Ω2) < α*/Ω1, so A_max ≤ A2 and G ≤ L on [0, A_max]",
                           sp.factor(a_star / w1 - 2 * a_star / (w1 + w2)),
                           bool(sp.factor(a_star / w1 - 2 * a_star / (w1 + w2)).is_positive)))
    A1, A2_ = sp.symbols("A_1:3", real=True)
    L = lambda a: 2 * sp.pi / 3 + rho * (a - sp.pi / 3)  # noqa: E731
    total = sp.simplify((L(A1) + L(A2_) + L(sp.pi - A1 - A2_)) - 2 * sp.pi)
    steps.append(ProofStep("ΣL(A_i) = 2π when ΣA_i = π, so ΣB_i ≤ ΣG(A_i) ≤ 2π at α*",
                           total, total == 0))
    a_gen = sp.Symbol("alpha", positive=True)
    dD = sp.diff((w2**2 - w1**2) / (2 * a_gen * w2), a_gen)
    steps.append(ProofStep("D falls as α grows, so G_α(A) falls and A_max shrinks: "
                           "ΣB < 2π for every α > α*", sp.factor(dD),
                           bool(sp.factor(dD).is_negative)))
    # 5. Attainment for Ω2 ≤ 3Ω1: (s² + 2α* s + Ω1Ω2)³.
    target = sp.expand((s**2 + 2 * a_star * s + w1 * w2) ** 3)
    todd = sp.expand((target - target.subs(s, -s)) / 2)
    rem = sp.rem(sp.Poly(todd, s), sp.Poly(sp.expand(s * Q), s))
    steps.append(ProofStep("(s² + √3(Ω2 − Ω1)s + Ω1Ω2)³ has odd part ∝ s·Q (reachable)",
                           rem.as_expr(), rem.is_zero))
    disc = sp.factor(w1 * w2 - a_star**2)
    steps.append(ProofStep("its roots −α* ± jτ, τ² = Ω1Ω2 − α*² = −(3Ω2 − Ω1)(Ω2 − 3Ω1)/4 "
                           "≥ 0 iff Ω2 ≤ 3Ω1",
                           disc, _zero(disc + (3 * w2 - w1) * (w2 - 3 * w1) / 4)))
    gains = sp.solve(sp.Poly(p / M - target, s).all_coeffs(), [beta0, beta1, k1, k2], dict=True)
    ok = len(gains) == 1
    steps.append(ProofStep("it is reached by unique gains (positive for Ω2 ≤ 3Ω1 by "
                           "Hermite–Biehler)",
                           sp.Matrix([sp.factor(gains[0][g]) for g in (beta0, beta1, k1, k2)])
                           if ok else sp.Integer(0), ok))

    # 6. Case Ω2 > 3Ω1: the least B for given A is on real roots; with y = atan(Ω1/σ) per real
    #    root the phase at Ω2 is φ(y) = atan(r tan y), concave on [0, π/2) for r > 1.
    y = sp.Symbol("y", real=True)
    r = sp.Symbol("r", positive=True)
    phi = sp.atan(r * sp.tan(y))
    d2 = sp.diff(phi, y, 2)
    d2_formula = -r * (r**2 - 1) * sp.sin(2 * y) / (sp.cos(y) ** 2 + r**2 * sp.sin(y) ** 2) ** 2
    steps.append(ProofStep("φ''(y) = −r(r² − 1) sin 2y/(cos²y + r² sin²y)² ≤ 0 "
                           "(φ concave: Σφ over {Σy = π, 0 ≤ y ≤ atan(Ω1/α)} is least at a "
                           "vertex, k = ⌊π/y_max⌋ roots at −α, one more, the rest at −∞)",
                           sp.simplify(d2 - d2_formula), _zero(sp.expand_trig(d2 - d2_formula))))
    # 7. The cases meet: at r = 3, k = 6 and H(√3Ω1) = 6·atan(√3) = 2π = the triple pair's α*;
    #    at r = 2 + √5 the leftover vanishes: tan(2π/5)/tan(π/5) = 2 + √5.
    meet = 6 * sp.atan(3 / sp.sqrt(3)) - 2 * sp.pi
    steps.append(ProofStep("r = 3: α* = √3Ω1 in both cases (6 atan(√3) = 2π)", meet,
                           _zero(meet)))
    ratio_sq = sp.radsimp((5 + 2 * sp.sqrt(5)) / (5 - 2 * sp.sqrt(5))) - (2 + sp.sqrt(5)) ** 2
    tan_sq = (sp.minimal_polynomial(sp.tan(sp.pi / 5) ** 2 - (5 - 2 * sp.sqrt(5)), x) == x
              and sp.minimal_polynomial(sp.tan(2 * sp.pi / 5) ** 2 - (5 + 2 * sp.sqrt(5)), x)
              == x)
    steps.append(ProofStep("r = 2 + √5: tan²(π/5) = 5 − 2√5, tan²(2π/5) = 5 + 2√5, ratio (2 + √5)²",
                           sp.expand(ratio_sq), _zero(ratio_sq) and tan_sq))
    return TwoAbsorberProof(steps=steps)


def decay_ceiling(design: Design, axis: str) -> float | None:
    """The proved ceiling on the slowest decay rate of ``axis`` (1/s), or None.

    N = 1: Ω (:func:`vdva_design.proofs.decay_ceiling.prove_decay_ceiling`); N = 2:
    :func:`two_absorber_ceiling` (the sup, attained or not); N = 0 has no ceiling (the
    PD decay rate β1/(2M) grows without bound) and N ≥ 3 none is proved here (the tuner
    searches globally).
    """
    absorbers = design.axes[axis].absorbers
    if len(absorbers) == 1:
        return float(absorbers[0].omega)
    if len(absorbers) == 2:
        return two_absorber_ceiling(absorbers[0].omega, absorbers[1].omega).value
    return None


def ceiling_proved(design: Design, axis: str) -> bool | None:
    """Whether the SymPy proof behind :func:`decay_ceiling` of ``axis`` holds (None: no ceiling)."""
    n = len(design.axes[axis].absorbers)
    if n == 1:
        return prove_decay_ceiling(axis).holds
    if n == 2:
        return prove_two_absorber_ceiling().holds
    return None
