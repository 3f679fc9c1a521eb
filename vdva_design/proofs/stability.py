"""Stability proofs of Eq. 17: Routh–Hurwitz conditions and the Lyapunov function
(Eqs. 10–11).
"""

from __future__ import annotations

import time

import sympy as sp

from vdva_design.design import Design
from vdva_design.model.axis_loop import AxisLoopModel
from vdva_design.proofs.proof import SYMBOLIC_HURWITZ_MAX_N, Proof, _axis_tex, _is_zero, _tex
from vdva_design.proofs.routh_hurwitz import hurwitz_determinants, is_hurwitz_exact

__all__ = [
    "prove_hurwitz",
    "prove_lyapunov",
]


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
