"""Symbolic proofs of the closed loop, all derived by SymPy from :mod:`vdva_design.model`.

Each proof returns a :class:`Proof`: a statement, the derivation as a list of
Markdown/LaTeX steps, and whether SymPy verified it. Nothing here types a
result in: the expressions come from the model, and the paper's formulas
(Eq. 9, 10, 17) appear only as the claims they are checked against.

1. :func:`prove_feedback_linearisation` — (13) in (3) with θ = θ*, φ = φ* gives
   M ë = v + f on every axis (Eqs. 15–16).
2. :func:`prove_error_polynomial` — eliminating η gives a polynomial of degree
   2 + 2N; for N = 1 its coefficients are Eq. 17's.
3. :func:`prove_hurwitz` — Routh–Hurwitz determinants are positive.
4. :func:`prove_lyapunov` — V̇ = −c y₂² for Eq. 10 along Eq. 9; the energy of N
   absorbers decreases as −β1 ė²; LaSalle's argument made checkable.
5. :func:`prove_rejection` — E(s)/F(s) has numerator Π(m_a,k s² + k_a,k).
6. :func:`prove_internal_model` — v = −(β0 + β1 s + Σ k_a,k s²/(s² + Ω_k²)) e.

:func:`prove_design` runs them all for a :class:`~vdva_design.config.Design`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import sympy as sp

from .config import AXES, Design
from .hurwitz import hurwitz_determinants, is_hurwitz_exact
from .loops import AxisLoopModel, cached_axis_loop
from .model import (
    attitude_references,
    control_inputs,
    disturbance_symbols,
    plant_accelerations,
    state_symbols,
    vehicle_symbols,
)

__all__ = [
    "SYMBOLIC_HURWITZ_MAX_N",
    "DesignProofs",
    "Proof",
    "prove_design",
    "prove_error_polynomial",
    "prove_feedback_linearisation",
    "prove_hurwitz",
    "prove_internal_model",
    "prove_lyapunov",
    "prove_rejection",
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


def _tex(expr) -> str:
    return sp.latex(expr)


def _is_zero(expr) -> bool:
    """Identity check: expr ≡ 0 (exact cancellation for rational expressions, else simplify)."""
    expr = sp.sympify(expr)
    if not expr.atoms(sp.Function):
        return sp.cancel(sp.together(expr)) == 0
    return sp.simplify(expr) == 0


# --------------------------------------------------------------------------- 1

def prove_feedback_linearisation() -> Proof:
    """Proof 1: with θ = θ*, φ = φ* from (15)–(16), (13) in (3) gives M ë = v + f exactly.

    The virtual controls v_i are left as free symbols: the identity holds for
    any v, hence for Eq. 14 with any number of absorbers. The attitude
    reference φ_r, θ_r, ψ_r is any signal whose second derivative is the
    feed-forward of Eq. 13 (the command filter's φ_c satisfies this exactly).
    """
    t0 = time.perf_counter()
    p = vehicle_symbols()
    y = state_symbols()
    q, dq = y[:6], y[6:]
    v = {a: sp.Symbol(f"v_{{{_axis_tex(a)}}}", real=True) for a in AXES}
    ref_dd = {a: sp.Symbol(rf"\ddot{{{_axis_tex(a)}}}^*", real=True) for a in AXES}
    dist = disturbance_symbols()
    u_in = control_inputs(q, dq, v, ref_dd, p)
    acc = plant_accelerations(q, dq, u_in, dist, p)
    theta_star, phi_star = attitude_references(v["x"], v["y"], v["z"], ref_dd["x"], ref_dd["y"],
                                               ref_dd["z"], q[3], p)
    steps = [
        "Substitute the inputs $u, \\tau_\\phi, \\tau_\\theta, \\tau_\\psi$ of Eq. 13 into the plant "
        "Eq. 3 and write each axis as $M\\ddot e_i - v_i - f_i$, with "
        "$\\ddot e_i = \\ddot i - \\ddot i^*$ and $M = m$ or $J$. "
        "On $x$ put $\\theta = \\theta^*$ and on $y$ put $\\phi = \\phi^*$ (Eqs. 15–16):",
        f"$$\\theta^* = {_tex(theta_star)}, \\qquad \\phi^* = {_tex(phi_star)}$$",
    ]
    ok = True
    bad = []
    residuals = {}
    for i, a in enumerate(AXES):
        M = p.axis_inertia(a)
        residual = M * (acc[i] - ref_dd[a]) - v[a] - dist[i]
        if a == "x":
            residual = residual.subs(q[4], theta_star)
        elif a == "y":
            residual = residual.subs(q[3], phi_star)
        simplified = sp.simplify(residual)
        residuals[a] = simplified
        if simplified != 0:
            ok = False
            bad.append(a)
        steps.append(f"Axis ${_axis_tex(a)}$: $M\\ddot e - v - f = {_tex(simplified)}$.")
    steps.append(
        "Assumptions used: $\\cos\\phi\\cos\\theta \\neq 0$ (the tilt stays inside "
        "$(-\\pi/2, \\pi/2)$, as Section 3 requires) and $m\\ddot z^* + v_z + mg > 0$, so Eqs. 15–16 "
        "are defined. The translational identities hold once the attitude loops have converged "
        "to $\\theta^*, \\phi^*$; the time-scale separation of the design check quantifies that.")
    return Proof(key="feedback-linearisation", title="Feedback linearisation (Eqs. 3, 13, 15, 16)",
                 axis=None,
                 statement="With $\\theta = \\theta^*$, $\\phi = \\phi^*$ from Eqs. 15–16, the inputs of Eq. 13 "
                           "turn Eq. 3 into $m\\ddot e_i = v_i + f_i$ ($i = x, y, z$) and "
                           "$J_i\\ddot e_i = v_i + \\tau_{i_d}$ ($i = \\phi, \\theta, \\psi$), exactly.",
                 steps=steps, verified=ok,
                 reason="" if ok else f"residual not zero on {', '.join(bad)}",
                 seconds=time.perf_counter() - t0)


def _axis_tex(a: str) -> str:
    return {"phi": "\\phi", "theta": "\\theta", "psi": "\\psi"}.get(a, a)


# --------------------------------------------------------------------------- 2

def _eq17_coefficients(loop: AxisLoopModel) -> list[sp.Expr]:
    """Eq. 17 as printed in the paper (N = 1), monic, highest power first."""
    g = loop.gains
    M, b0, b1, k, ma = loop.M, g.beta0, g.beta1, g.ka[0], g.ma[0]
    return [sp.Integer(1), b1 / M, (b0 + k) / M + k / ma, b1 * k / (M * ma), b0 * k / (M * ma)]


def _internal_model_polynomial(loop: AxisLoopModel) -> sp.Expr:
    """(M s² + β1 s + β0) Π(s² + Ω_k²) + Σ_k k_k s² Π_{j≠k}(s² + Ω_j²), made monic.

    The closed form for any N of the internal-model controller v = −C(s) e (proof 6).
    """
    s, g, M = loop.s, loop.gains, loop.M
    w2 = g.omega_sq
    prod_all = sp.Mul(*[(s**2 + w) for w in w2])
    total = (M * s**2 + g.beta1 * s + g.beta0) * prod_all
    for k in range(len(w2)):
        others = sp.Mul(*[(s**2 + w2[j]) for j in range(len(w2)) if j != k])
        total += g.ka[k] * s**2 * others
    poly = sp.Poly(sp.expand(total), s)
    return sp.expand(poly.as_expr() / poly.LC())


def prove_error_polynomial(loop: AxisLoopModel) -> Proof:
    """Proof 2: eliminating η gives the error polynomial; Eq. 17 for N = 1; degree 2 + 2N."""
    t0 = time.perf_counter()
    n = loop.n_absorbers
    s = loop.s
    P = loop.characteristic_polynomial()
    degree = sp.degree(P, s)
    steps = [
        "The axis loop, from the model's Eq. 14 with $M\\ddot e = v + f$ (proof 1): "
        + ", ".join(f"$\\dot{{{_tex(x)}}} = {_tex(f)}$" for x, f in zip(loop.state, loop.rhs, strict=True))
        + ".",
        "Laplace-transform it (zero initial state), solve the absorber equations for every "
        "$H_k(s)$ and substitute: $E(s)/F(s) = N(s)/P(s)$ with the monic",
        f"$$P(s) = {_tex(P)}$$",
    ]
    ok = degree == 2 + 2 * n
    reasons = [] if ok else [f"degree {degree}, expected {2 + 2 * n}"]
    steps.append(f"Degree: ${degree}$ $= 2 + 2N$ with $N = {n}$: {'yes' if ok else 'no'}.")
    closed = _internal_model_polynomial(loop)
    same_closed = _is_zero(sp.expand(P - closed))
    steps.append("Cross-check against the closed form of the internal-model controller, "
                 "$[(Ms^2 + \\beta_1 s + \\beta_0)\\prod_k(s^2+\\Omega_k^2) + \\sum_k k_{a,k} s^2 "
                 "\\prod_{j\\ne k}(s^2+\\Omega_j^2)]$ made monic, with $\\Omega_k^2 = k_{a,k}/m_{a,k}$: "
                 f"difference simplifies to 0: {'yes' if same_closed else 'no'}.")
    if not same_closed:
        ok = False
        reasons.append("differs from the internal-model closed form")
    if n == 1:
        coeffs = sp.Poly(P, s).all_coeffs()
        eq17 = _eq17_coefficients(loop)
        diffs = [sp.simplify(c - e) for c, e in zip(coeffs, eq17, strict=True)]
        match = all(d == 0 for d in diffs)
        steps.append("Eq. 17 as printed: $" + " ,\\; ".join(_tex(e) for e in eq17) + "$ "
                     "(coefficients of $s^4 \\ldots s^0$). Derived minus printed: $"
                     + ", ".join(_tex(d) for d in diffs) + "$.")
        if not match:
            ok = False
            reasons.append("coefficients differ from Eq. 17")
    return Proof(key="error-polynomial", title="Closed-loop error polynomial (Eq. 17)",
                 axis=loop.axis,
                 statement=f"Eliminating $\\eta$ from the ${_axis_tex(loop.axis)}$ loop with $N = {n}$ "
                           f"absorber{'s' if n != 1 else ''} gives a monic error polynomial of degree "
                           f"$2 + 2N = {2 + 2 * n}$" + (", equal to Eq. 17." if n == 1 else "."),
                 steps=steps, verified=ok, reason="; ".join(reasons),
                 seconds=time.perf_counter() - t0)


# --------------------------------------------------------------------------- 3

def _polynomial_coefficients(loop: AxisLoopModel) -> list[sp.Expr]:
    """P(s)·M·Π m_a,k: coefficients polynomial in the parameters (highest power first)."""
    scale = loop.M * sp.Mul(*loop.gains.ma)
    return [sp.expand(sp.cancel(c * scale)) for c in sp.Poly(loop.characteristic_polynomial(),
                                                                loop.s).all_coeffs()]


def _positivity_substitution(loop: AxisLoopModel) -> tuple[dict, list[sp.Symbol]]:
    """k_k = m_k Ω_k² with Ω_N = w_N, Ω_k = Ω_{k+1} + δ_k (δ_k > 0): distinct, ordered frequencies.

    Relabelling the absorbers orders any set of distinct frequencies this way,
    so positivity after the substitution is positivity for all distinct Ω_k.
    """
    n = loop.n_absorbers
    if n == 0:
        return {}, []
    w = sp.Symbol("w", positive=True)
    deltas = [sp.Symbol(f"delta_{k + 1}", positive=True) for k in range(n - 1)]
    omegas = [None] * n
    omegas[n - 1] = w
    for k in range(n - 2, -1, -1):
        omegas[k] = omegas[k + 1] + deltas[k]
    sub = {loop.gains.ka[k]: loop.gains.ma[k] * omegas[k] ** 2 for k in range(n)}
    return sub, [w, *deltas]


def _evidently_positive(expr) -> bool:
    """True if ``expr`` (all symbols positive) factors into polynomials with positive coefficients."""
    expr = sp.factor(expr)
    num, den = sp.fraction(sp.together(expr))
    for part in (num, den):
        factors = part.as_ordered_factors() if isinstance(part, sp.Mul) else [part]
        for f in factors:
            base = f.base if isinstance(f, sp.Pow) and f.exp.is_Integer and f.exp > 0 else f
            if base.is_Number:
                if not base > 0:
                    return False
                continue
            poly = sp.Poly(sp.expand(base), *sorted(base.free_symbols, key=str))
            if not all(c > 0 for c in poly.coeffs()):
                return False
    return True


def prove_hurwitz(loop: AxisLoopModel, design: Design | None = None) -> Proof:
    """Proof 3: the Routh–Hurwitz determinants of the error polynomial are positive.

    For N ≤ :data:`SYMBOLIC_HURWITZ_MAX_N` every Δ_k is factored symbolically and
    each factor shown to have only positive coefficients (for N ≥ 2 after the
    substitution of :func:`_positivity_substitution`: distinct frequencies).
    For larger N, and always when ``design`` is given, the determinants are also
    evaluated for the design's numbers in exact rational arithmetic.
    """
    t0 = time.perf_counter()
    n = loop.n_absorbers
    coeffs = _polynomial_coefficients(loop)
    steps = ["Multiply $P(s)$ by $M\\prod_k m_{a,k}$ so the coefficients are polynomials: $"
             + ",\\; ".join(_tex(c) for c in coeffs) + "$."]
    ok = True
    reasons = []
    scope = "symbolic"
    if n <= SYMBOLIC_HURWITZ_MAX_N:
        dets = hurwitz_determinants(coeffs)
        sub, new = _positivity_substitution(loop)
        for k, d in enumerate(dets, start=1):
            fd = sp.factor(d)
            pos = _evidently_positive(sp.factor(fd.subs(sub))) if sub else _evidently_positive(fd)
            steps.append(f"$\\Delta_{{{k}}} = {_tex(fd)}$ — positive for all positive parameters: "
                         f"{'yes' if pos else 'no'}.")
            if not pos:
                ok = False
                reasons.append(f"Δ{k} not shown positive")
        if n >= 2:
            steps.append("Positivity for $N \\ge 2$ is shown after substituting "
                         "$k_{a,k} = m_{a,k}\\Omega_k^2$ with $\\Omega_1 > \\ldots > \\Omega_N > 0$ "
                         "written as $\\Omega_N = w$, $\\Omega_k = \\Omega_{k+1} + \\delta_k$ "
                         f"($w, \\delta_k > 0$; symbols {', '.join(f'${_tex(x)}$' for x in new)}): "
                         "factors such as $(k_{a,1}m_{a,2} - k_{a,2}m_{a,1})^2$ vanish when two "
                         "frequencies coincide, so distinct frequencies are necessary.")
        claim = ("for **every** positive $\\beta_0, \\beta_1, k_{a,k}, m_{a,k}$"
                 + (" with distinct $\\Omega_k$" if n >= 2 else ""))
    else:
        scope = "design"
        claim = "for this design's numbers (exact rational arithmetic)"
        steps.append(f"With $N = {n}$ the symbolic determinants are too large to factor in seconds "
                     "(about a minute per axis for $N = 3$); stability for all positive parameters "
                     "with distinct frequencies follows from the energy function and LaSalle's argument "
                     "of proof 4. Here the determinants are evaluated for the design's numbers.")
    if design is not None:
        sub = loop.numeric_subs(design)
        exact_sub = {k: sp.Rational(float(v)) for k, v in sub.items()}   # the design's floats, exactly
        exact = [sp.expand(c.subs(exact_sub)) for c in coeffs]
        values = hurwitz_determinants(exact)
        design_ok = all(v > 0 for v in values) and exact[0] > 0 and is_hurwitz_exact(exact)
        steps.append("For this design (exact rationals of its floats): $"
                     + ",\\; ".join(f"\\Delta_{{{k}}} = {float(v):.6g}" for k, v in
                                    enumerate(values, start=1)) + "$ — all positive: "
                     + ("yes" if design_ok else "no") + ".")
        if not design_ok:
            ok = False
            reasons.append("design's Hurwitz determinants not all positive")
    return Proof(key="hurwitz", title="Routh–Hurwitz stability", axis=loop.axis,
                 statement=f"The ${_axis_tex(loop.axis)}$ error polynomial is Hurwitz {claim}.",
                 steps=steps, verified=ok, reason="; ".join(reasons), scope=scope,
                 seconds=time.perf_counter() - t0)


# --------------------------------------------------------------------------- 4

def prove_lyapunov(loop: AxisLoopModel, design: Design | None = None) -> Proof:
    """Proof 4: Lyapunov functions and LaSalle's argument.

    (a) N = 1 only: Eq. 9 (with k = β0, c = β1, m = M) is the companion form of
    the derived polynomial, and V of Eq. 10 has V̇ = −c y₂² along it.
    (b) Any N: the energy E = ½Mė² + ½β0e² + Σ ½m_k η̇_k² + ½k_k(η_k − e)² has
    Ė = −β1 ė² along the derived loop.
    (c) LaSalle: the largest invariant set in {Ė = 0} = {ė = 0} is the origin
    iff (A, ė) is observable; shown symbolically for N = 1 and for the
    design's numbers (exact) for any N; for two equal frequencies P(jΩ) = 0.
    """
    t0 = time.perf_counter()
    n = loop.n_absorbers
    g, M = loop.gains, loop.M
    ok = True
    reasons = []
    steps = []
    # (a) the paper's Eq. 9–11 in the coordinates y = (e, ė, ë, e⁽³⁾)
    if n == 1:
        coeffs = sp.Poly(loop.characteristic_polynomial(), loop.s).all_coeffs()
        y1, y2, y3, y4 = sp.symbols("y_1 y_2 y_3 y_4", real=True)
        k, c, ka, ma = g.beta0, g.beta1, g.ka[0], g.ma[0]
        companion = [y2, y3, y4, -(coeffs[4] * y1 + coeffs[3] * y2 + coeffs[2] * y3 + coeffs[1] * y4)]
        eq9 = [y2, y3, y4, -k * ka / (M * ma) * y1 - c * ka / (M * ma) * y2
               - ((k + ka) / M + ka / ma) * y3 - c / M * y4]
        eq9_ok = all(_is_zero(a - b) for a, b in zip(companion, eq9, strict=True))
        V = (k * y1**2 / 2 + M * y2**2 / 2 + ka / 2 * (k / ka * y1 + c / ka * y2 + M / ka * y3) ** 2
             + ma / 2 * ((k + ka) / ka * y2 + c / ka * y3 + M / ka * y4) ** 2)
        Vdot = sum(sp.diff(V, yi) * fi for yi, fi in zip((y1, y2, y3, y4), companion, strict=True))
        vdot_ok = _is_zero(Vdot + c * y2**2)
        Vdot = sp.cancel(Vdot)
        # V = ½ zᵀ diag(k, M, k_a, m_a) z with z = T y; T invertible ⇒ V positive definite.
        T = sp.Matrix([[1, 0, 0, 0], [0, 1, 0, 0], [k / ka, c / ka, M / ka, 0],
                       [0, (k + ka) / ka, c / ka, M / ka]])
        detT = sp.simplify(T.det())
        steps += [
            "The derived polynomial in companion form, $y = (e, \\dot e, \\ddot e, e^{(3)})$, "
            "equals Eq. 9 with $k = \\beta_0$, $c = \\beta_1$, $m = M$: "
            + ("yes" if eq9_ok else "no") + ".",
            f"$$V = {_tex(V)}$$ (Eq. 10)",
            f"$$\\dot V = \\nabla V\\cdot\\dot y = {_tex(sp.factor(Vdot))}$$ "
            "— equals $-c\\,y_2^2$ (Eq. 11): " + ("yes" if vdot_ok else "no") + ".",
            f"$V = \\tfrac12 z^\\top\\mathrm{{diag}}(k, M, k_a, m_a) z$ with $z = Ty$, "
            f"$\\det T = {_tex(detT)} \\ne 0$, so $V$ is positive definite.",
        ]
        if not (eq9_ok and vdot_ok):
            ok = False
            reasons.append("Eq. 9/10/11 identities fail")
    # (b) the energy of the loop with N absorbers, in the loop's own coordinates
    e, de = loop.state[0], loop.state[1]
    eta = loop.state[2::2]
    deta = loop.state[3::2]
    energy = M * de**2 / 2 + g.beta0 * e**2 / 2
    for kk, mk, h, dh in zip(g.ka, g.ma, eta, deta, strict=True):
        energy += mk * dh**2 / 2 + kk * (h - e) ** 2 / 2
    f0 = {loop.f: 0}
    edot = sum(sp.diff(energy, x) * r.subs(f0) for x, r in zip(loop.state, loop.rhs, strict=True))
    edot_s = sp.expand(edot)
    energy_ok = _is_zero(edot_s + g.beta1 * de**2)
    steps += [f"Energy of the loop with $N = {n}$: $$E = {_tex(energy)}$$",
              f"$$\\dot E = {_tex(sp.factor(edot_s))}$$ — equals $-\\beta_1\\dot e^2 \\le 0$: "
              + ("yes" if energy_ok else "no") + "."]
    if not energy_ok:
        ok = False
        reasons.append("energy derivative is not -β1 ė²")
    # (c) LaSalle: observability of (A, ė)
    A = loop.A
    C = sp.zeros(1, A.shape[0])
    C[0, 1] = 1

    def observability(a_mat):
        rows = [C]
        for _ in range(a_mat.shape[0] - 1):
            rows.append(sp.expand(rows[-1] * a_mat))
        return sp.Matrix.vstack(*rows)

    if n <= 1:
        det_obs = sp.factor(observability(A).det())
        obs_ok = det_obs != 0 and _evidently_positive(det_obs**2)
        steps.append(f"LaSalle: on $\\{{\\dot E = 0\\}}$, $\\dot e \\equiv 0$. The largest invariant set "
                     f"there is the origin iff $(A, \\dot e)$ is observable; the observability "
                     f"determinant is ${_tex(det_obs)} \\ne 0$: " + ("yes" if obs_ok else "no") + ".")
    else:
        obs_ok = True
        steps.append(
            "LaSalle: on $\\{\\dot E = 0\\}$, $\\dot e \\equiv 0$, so $e \\equiv e_0$ and each "
            "$\\eta_k - e_0$ oscillates at $\\Omega_k$; $M\\ddot e = 0$ forces "
            "$\\sum_k k_{a,k}(\\eta_k - e_0) = \\beta_0 e_0$, a constant. Sinusoids of distinct "
            "frequencies are linearly independent of each other and of constants, so every "
            "amplitude vanishes, then $e_0 = 0$: the origin is the largest invariant set and is "
            "globally asymptotically stable. With two equal frequencies it is not:")
        w = sp.Symbol("Omega", positive=True)
        eq = {g.ka[0]: g.ma[0] * w**2, g.ka[1]: g.ma[1] * w**2}
        Peq = sp.numer(sp.together(loop.characteristic_polynomial().subs(eq)))
        at = sp.simplify(sp.expand(Peq.subs(loop.s, sp.I * w)))
        steps.append(f"with $\\Omega_1 = \\Omega_2 = \\Omega$, $P(j\\Omega) = {_tex(at)}$ — an undamped "
                     "mode in which the two absorbers swing against each other, unseen by $\\dot e$.")
        if at != 0:
            obs_ok = False
            reasons.append("equal-frequency counterexample not reproduced")
    if design is not None:
        sub = loop.numeric_subs(design)
        a_num = A.subs({k: sp.Rational(float(v)) for k, v in sub.items()})
        rank = observability(a_num).rank()
        full = rank == A.shape[0]
        steps.append(f"For this design: rank of the observability matrix of $(A, \\dot e)$ "
                     f"(exact) $= {rank}$ of ${A.shape[0]}$: " + ("full" if full else "deficient") + ".")
        obs_ok = obs_ok and full
    if not obs_ok:
        ok = False
        reasons.append("LaSalle condition (observability of ė) fails")
    return Proof(key="lyapunov", title="Lyapunov function and LaSalle (Eqs. 9–12)", axis=loop.axis,
                 statement=("$\\dot V = -c\\,y_2^2$ for Eq. 10 along Eq. 9; " if n == 1 else "")
                           + "the loop energy satisfies $\\dot E = -\\beta_1\\dot e^2$, and by LaSalle's "
                           "invariance principle $e, \\dot e, \\eta_k \\to 0$"
                           + (" (distinct $\\Omega_k$ required)." if n >= 2 else "."),
                 steps=steps, verified=ok, reason="; ".join(reasons),
                 seconds=time.perf_counter() - t0)


# --------------------------------------------------------------------------- 5

def prove_rejection(loop: AxisLoopModel, hurwitz: Proof | None = None) -> Proof:
    """Proof 5: E(s)/F(s) = c·Π(m_a,k s² + k_a,k)/P(s): zeros at ±jΩ_k, and asymptotic rejection.

    Asymptotic rejection of F0 sin(Ω_k t) needs the zeros *and* a Hurwitz P
    (proof 3, passed in as ``hurwitz``) that does not vanish at jΩ_k.
    """
    t0 = time.perf_counter()
    num, den = loop.transfer
    s, g = loop.s, loop.gains
    target = sp.Mul(*[(m * s**2 + k) for k, m in zip(g.ka, g.ma, strict=True)])
    ratio = sp.simplify(num.as_expr() / target)
    zeros_ok = ratio.free_symbols.isdisjoint({s}) and ratio != 0
    steps = [f"$$\\frac{{E(s)}}{{F(s)}} = \\frac{{{_tex(sp.factor(num.as_expr()))}}}{{{_tex(den.as_expr())}}}$$",
             f"Numerator divided by $\\prod_k (m_{{a,k}}s^2 + k_{{a,k}})$ $= {_tex(ratio)}$, "
             "independent of $s$: " + ("yes" if zeros_ok else "no")
             + " — so the zeros are $s = \\pm j\\Omega_k$, $\\Omega_k = \\sqrt{k_{a,k}/m_{a,k}}$ (Eq. 6)."]
    ok = zeros_ok
    reasons = [] if zeros_ok else ["numerator is not Π(m_a s² + k_a)"]
    for k, (kk, mk) in enumerate(zip(g.ka, g.ma, strict=True)):
        at = sp.simplify(sp.numer(sp.together(den.as_expr())).subs(s, sp.I * sp.sqrt(kk / mk)))
        nz = at != 0
        steps.append(f"$P(j\\Omega_{{{k + 1}}}) \\cdot M\\prod m_a = {_tex(at)} \\neq 0$: "
                     + ("yes" if nz else "no") + " (the zero is not cancelled).")
        if not nz:
            ok = False
            reasons.append(f"P vanishes at jΩ{k + 1}")
    if hurwitz is not None:
        steps.append("$P$ is Hurwitz (proof 3): " + ("yes" if hurwitz.verified else "no")
                     + ". Then the steady-state error to $F_0\\sin(\\Omega_k t)$ is "
                       "$F_0|E(j\\Omega_k)/F(j\\Omega_k)| = 0$.")
        if not hurwitz.verified:
            ok = False
            reasons.append("denominator not proved Hurwitz, so the zeros do not give rejection")
    return Proof(key="rejection", title="Harmonic rejection (zeros at ±jΩ)", axis=loop.axis,
                 statement="$E(s)/F(s)$ has numerator $\\prod_k (m_{a,k}s^2 + k_{a,k})$: zeros at "
                           "$\\pm j\\Omega_k$ on a stable loop, so a harmonic disturbance at any "
                           "$\\Omega_k$ leaves no steady-state error.",
                 steps=steps, verified=ok, reason="; ".join(reasons),
                 seconds=time.perf_counter() - t0)


# --------------------------------------------------------------------------- 6

def prove_internal_model(loop: AxisLoopModel) -> Proof:
    """Proof 6: v = −(β0 + β1 s + Σ_k k_a,k s²/(s² + Ω_k²))·e — the internal-model form."""
    t0 = time.perf_counter()
    s, g = loop.s, loop.gains
    n = loop.n_absorbers
    E = sp.Symbol("E")
    H = sp.symbols(f"H0:{n}") if n else ()
    sub = {loop.state[0]: E, loop.state[1]: s * E}
    for k in range(n):
        sub[loop.state[2 + 2 * k]] = H[k]
        sub[loop.state[3 + 2 * k]] = s * H[k]
    sol = sp.solve([sp.Eq(s**2 * H[k], loop.rhs[3 + 2 * k].subs(sub)) for k in range(n)], H,
                   dict=True)[0] if n else {}
    V = loop.v.subs(sub).subs(sol)
    target = -(g.beta0 + g.beta1 * s + sum((k * s**2 / (s**2 + w) for k, w in
                                            zip(g.ka, g.omega_sq, strict=True)), sp.Integer(0))) * E
    ok = _is_zero(V - target)
    steps = ["Laplace-transform the absorbers of Eq. 14, $s^2 H_k = -\\Omega_k^2 (H_k - E)$, solve: "
             + (", ".join(f"$H_{k + 1} = {_tex(sp.factor(sol[H[k]]))}$" for k in range(n)) or "no absorber")
             + ".",
             f"Substitute in $v$: $$V(s) = {_tex(sp.factor(sp.simplify(V)))}$$",
             "Difference from $-(\\beta_0 + \\beta_1 s + \\sum_k k_{a,k}\\frac{s^2}{s^2+\\Omega_k^2})E$ "
             "simplifies to 0: " + ("yes" if ok else "no")
             + ". Each absorber is a resonant (internal-model) term with infinite gain at $\\Omega_k$."]
    return Proof(key="internal-model", title="Internal-model form of the absorber controller",
                 axis=loop.axis,
                 statement="$v = -\\left(\\beta_0 + \\beta_1 s + \\sum_k k_{a,k}\\,\\dfrac{s^2}{s^2 + \\Omega_k^2}"
                           "\\right) e$.",
                 steps=steps, verified=ok, reason="" if ok else "transfer function differs",
                 seconds=time.perf_counter() - t0)


# --------------------------------------------------------------------------- all

def prove_design(design: Design, *, coupling_sign: int = 1) -> DesignProofs:
    """Run every proof for ``design``: proof 1 once, proofs 2–6 on every axis.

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
                   prove_rejection(loop, hur), prove_internal_model(loop)]
    return DesignProofs(design=design, proofs=proofs)

