"""Symbolic proofs of the closed loop, all derived by SymPy from :mod:`vdva_design.model.equations`.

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

:func:`prove_design` runs them all for a :class:`~vdva_design.design.Design`.
"""

from __future__ import annotations

import time

import sympy as sp

from vdva_design.design import AXES
from vdva_design.model.axis_loop import AxisLoopModel
from vdva_design.model.equations import (
    attitude_references,
    control_inputs,
    disturbance_symbols,
    plant_accelerations,
    state_symbols,
    vehicle_symbols,
)
from vdva_design.proofs.proof import Proof, _axis_tex, _is_zero, _tex

__all__ = [
    "prove_error_polynomial",
    "prove_feedback_linearisation",
    "prove_internal_model",
    "prove_rejection",
]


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
