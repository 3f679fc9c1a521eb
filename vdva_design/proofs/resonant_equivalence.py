"""Proof 7: the absorber controller is a phase-compensated proportional-resonant controller.

Proof 6 (:func:`~vdva_design.proofs.error_dynamics.prove_internal_model`) derives from the
model that Eq. 14 with its absorbers is the linear law v = −C(s) e,

    C(s) = β0 + β1 s + Σ_k k_a,k s²/(s² + Ω_k²).

This proof shows, symbolically for all positive parameters, that the same C(s) is a PD with
phase-compensated resonant terms (Yepes et al., IEEE TPEL 2010):

    k s²/(s² + Ω²) = k − k Ω²/(s² + Ω²),
    R(s) = k_r (s cos φ − Ω sin φ)/(s² + Ω²) with φ = 90°, k_r = k Ω:  R = −k Ω²/(s² + Ω²),

so C(s) = (β0 + Σ_k k_a,k) + β1 s + Σ_k R_k(s): kp = β0 + Σ k_a,k, kd = β1, one resonant
term per absorber at Ω_k with gain k_a,k Ω_k and phase 90°. The two forms are one transfer
function, so the loop, the error E/F = 1/(M s² + C), the poles and every margin are
identical; the numeric cross-check evaluates |E/F(jω)| of both forms with the design's
numbers on 2,001 log-spaced points over [Ω/10, 10 Ω] (largest relative difference stated).

What follows for the comparison (stated in the proof and by ``vdva compare``): vdva's
rejection mechanism is the internal model of a resonant controller, not a different one.
What vdva adds is around that term: the mechanical design rule (m_a, k_a from Eq. 6), the
proofs (Routh–Hurwitz, Lyapunov, the decay ceilings), the tuners and the generated,
verified C step.

Examples
--------
>>> from vdva_design.design import paper_design
>>> p = prove_resonant_equivalence(paper_design(), "x")
>>> p.verified, p.key
(True, 'resonant-equivalence')
"""

from __future__ import annotations

import math
import time

import numpy as np
import sympy as sp

from vdva_design.design import Design
from vdva_design.proofs.proof import Proof

__all__ = ["CHECK_POINTS", "CHECK_TOLERANCE", "equivalent_resonant_gains",
           "prove_resonant_equivalence"]

#: Points of the numeric cross-check over [Ω/10, 10 Ω].
CHECK_POINTS = 2001
#: Largest relative difference of |E/F| the numeric cross-check accepts (rounding only).
CHECK_TOLERANCE = 1e-9


def equivalent_resonant_gains(design: Design, axis: str) -> dict:
    """The PR form of ``axis``'s C(s): ``kp`` = β0 + Σ k_a,k (N/m or N·m/rad), ``kd`` = β1
    (N·s/m or N·m·s/rad), and per absorber (Ω_k rad/s, k_r,k = k_a,k Ω_k N/(m·s) or
    N·m/(rad·s), φ_k = π/2 rad) in ``resonant``; k_a,k = m_a,k Ω_k² (Eq. 6)."""
    loop = design.axes[axis]
    ka = [a.mass * a.omega**2 for a in loop.absorbers]
    return {"kp": loop.beta0 + sum(ka), "kd": loop.beta1,
            "resonant": [(float(a.omega), k * a.omega, math.pi / 2)
                         for a, k in zip(loop.absorbers, ka, strict=True)]}


def _symbolic_identity(n: int) -> tuple[bool, sp.Expr, sp.Expr]:
    """(holds, C_vdva, C_PR) for n absorbers, every symbol positive."""
    s = sp.Symbol("s")
    b0, b1 = sp.symbols("beta_0 beta_1", positive=True)
    k = sp.symbols(f"k_a1:{n + 1}", positive=True)
    w = sp.symbols(f"Omega_1:{n + 1}", positive=True)
    phi = sp.pi / 2
    c_vdva = b0 + b1 * s + sum((k[i] * s**2 / (s**2 + w[i]**2) for i in range(n)), sp.Integer(0))
    c_pr = (b0 + sum(k, sp.Integer(0))) + b1 * s + sum(
        (k[i] * w[i] * (s * sp.cos(phi) - w[i] * sp.sin(phi)) / (s**2 + w[i]**2) for i in range(n)),
        sp.Integer(0))
    return sp.cancel(sp.together(c_vdva - c_pr)) == 0, c_vdva, c_pr


def _numeric_difference(design: Design, axis: str) -> float:
    """Largest relative difference of |E/F(jω)| between the two forms, design's numbers.

    Both as polynomials over D(s) = Π_k (s² + Ω_k²), E/F = D/(M s² D + n_C), so the grid
    may hold Ω_k itself (E/F = 0 there for both; those points are compared absolutely)."""
    loop, M = design.axes[axis], design.vehicle.axis_inertia(axis)
    pr = equivalent_resonant_gains(design, axis)
    factors = [np.array([1.0, 0.0, a.omega**2]) for a in loop.absorbers]

    def product(skip=None):
        out = np.array([1.0])
        for i, f in enumerate(factors):
            out = out if i == skip else np.polymul(out, f)
        return out
    d = product()
    n_vdva = np.polymul([loop.beta1, loop.beta0], d)
    n_pr = np.polymul([pr["kd"], pr["kp"]], d)
    for i, a in enumerate(loop.absorbers):
        n_vdva = np.polyadd(n_vdva, np.polymul([a.mass * a.omega**2, 0.0, 0.0], product(i)))
        om, kr, ph = pr["resonant"][i]
        n_pr = np.polyadd(n_pr, np.polymul(kr * np.array([math.cos(ph), -om * math.sin(ph)]), product(i)))
    omegas = [a.omega for a in loop.absorbers]
    s = 1j * np.geomspace(min(omegas) / 10.0, max(omegas) * 10.0, CHECK_POINTS)
    plant_d = np.polymul([M, 0.0, 0.0], d)
    e_vdva = np.abs(np.polyval(d, s) / np.polyval(np.polyadd(plant_d, n_vdva), s))
    e_pr = np.abs(np.polyval(d, s) / np.polyval(np.polyadd(plant_d, n_pr), s))
    scale = np.maximum(e_vdva, float(np.max(e_vdva)) * 1e-12)
    return float(np.max(np.abs(e_vdva - e_pr) / scale))


def prove_resonant_equivalence(design: Design, axis: str) -> Proof:
    """Proof 7 on ``axis``: C(s) of proof 6 ≡ a PD plus phase-compensated resonant terms.

    Symbolic for the axis's number of absorbers (all positive parameters), then checked on
    the design's numbers (:func:`_numeric_difference` ≤ :data:`CHECK_TOLERANCE`). An axis
    without absorbers has nothing to prove: verified, with a one-step note.
    """
    t0 = time.perf_counter()
    n = len(design.axes[axis].absorbers)
    title = "Equivalence to a phase-compensated resonant controller"
    statement = ("$\\beta_0 + \\beta_1 s + \\sum_k k_{a,k}\\dfrac{s^2}{s^2+\\Omega_k^2} = "
                 "\\Big(\\beta_0 + \\sum_k k_{a,k}\\Big) + \\beta_1 s + \\sum_k k_{r,k}"
                 "\\dfrac{s\\cos\\varphi_k - \\Omega_k \\sin\\varphi_k}{s^2 + \\Omega_k^2}$ with "
                 "$\\varphi_k = 90^\\circ$, $k_{r,k} = k_{a,k}\\Omega_k$: the absorbers are "
                 "phase-compensated resonant terms, and the two controllers have the same "
                 "$E/F$, poles and margins.")
    if n == 0:
        return Proof(key="resonant-equivalence", title=title, axis=axis, statement=statement,
                     steps=["The axis has no absorber: $C(s) = \\beta_0 + \\beta_1 s$ is a PD, "
                            "the PR form with no resonant term."], verified=True,
                     seconds=time.perf_counter() - t0)
    ok, c_vdva, c_pr = _symbolic_identity(n)
    diff = _numeric_difference(design, axis)
    numeric_ok = diff <= CHECK_TOLERANCE
    gains = equivalent_resonant_gains(design, axis)
    terms = "; ".join(f"$\\Omega = {om:.6g}$ rad/s, $k_r = {kr:.6g}$" for om, kr, _ph in gains["resonant"])
    steps = [
        "Each absorber term splits as $k\\dfrac{s^2}{s^2+\\Omega^2} = k - \\dfrac{k\\Omega^2}"
        "{s^2+\\Omega^2}$ (add and subtract $k\\Omega^2$ in the numerator).",
        "The phase-compensated resonant term $k_r\\dfrac{s\\cos\\varphi - \\Omega\\sin\\varphi}"
        "{s^2+\\Omega^2}$ at $\\varphi = 90^\\circ$, $k_r = k\\Omega$ is $-\\dfrac{k\\Omega^2}"
        "{s^2+\\Omega^2}$: the second part of step 1.",
        f"SymPy, for {n} absorber(s) and all positive parameters: "
        f"$$C_{{vdva}}(s) = {sp.latex(c_vdva)}$$ $$C_{{PR}}(s) = {sp.latex(c_pr)}$$ "
        "$C_{vdva} - C_{PR}$ cancels to 0: " + ("yes" if ok else "no") + ".",
        f"With this design's numbers: $k_p = {gains['kp']:.6g}$, $k_d = {gains['kd']:.6g}$, {terms}; "
        f"$|E/F(j\\omega)| = |1/(M(j\\omega)^2 + C(j\\omega))|$ of the two forms on {CHECK_POINTS:,} "
        f"log-spaced points over $[\\Omega/10, 10\\,\\Omega]$ differs by at most {diff:.3g} "
        f"(relative; accepted up to {CHECK_TOLERANCE:g}): " + ("yes" if numeric_ok else "no") + ".",
        "So vdva rejects by the internal model of a resonant controller, as proportional-resonant "
        "control does: its mechanism is not a different one. What vdva adds is around that term: "
        "a mechanical design rule for its gains ($m_a$, $k_a = m_a\\Omega^2$, Eq. 6), these proofs "
        "(Routh–Hurwitz, Lyapunov, the decay-rate ceilings), the tuners and the generated, verified "
        "C step. A PR controller with $k_p$, $k_d$ and its resonant poles placed freely has one "
        "more parameter per term ($k_r\\cos\\varphi$): it can reproduce vdva exactly or trade that "
        "freedom for margin.",
    ]
    verified = ok and numeric_ok
    reason = "" if verified else ("symbolic identity fails" if not ok else
                                  f"numeric difference {diff:.3g} above {CHECK_TOLERANCE:g}")
    return Proof(key="resonant-equivalence", title=title, axis=axis, statement=statement,
                 steps=steps, verified=verified, reason=reason, seconds=time.perf_counter() - t0)
