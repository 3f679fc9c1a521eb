r"""An absorber whose frequency moves: the frozen loop over a range, and a bound on the rate.

The absorbers of one axis move together, Ω_k' = λ Ω_k with λ ∈ Λ = [1 − r, 1 + r], the PD
gains fixed and a stiffness law (:data:`~vdva_design.proofs.frozen_range.LAWS`: constant m_a
or constant k_a). :func:`range_analysis` gives, on a grid of Λ, the decay rate
α(λ) = −max Re eig A(λ) of the error loop (state e, ė, η_k, η̇_k; :mod:`vdva_design.analysis.linear_loop`)
and the margins of the vehicle's loop (:func:`~vdva_design.analysis.vehicle_loop.lagged_margins`,
as the check has them); the exact Hurwitz verdict over all of Λ is
:func:`~vdva_design.proofs.frozen_range.frozen_range_proof`.

The rate bound (slowly varying systems)
---------------------------------------
With λ(t) moving, the loop is ẋ = A(λ(t)) x (the absorber realised as η̈ = −Ω'(t)²(η − e),
the realisation of the discrete step). Let A(λ) be Hurwitz on Λ and P(λ) = Pᵀ > 0 solve
A(λ)ᵀP + PA(λ) = −I; P is smooth in λ, with P' = dP/dλ the solution of
AᵀP' + P'A = −(A'ᵀP + PA'). For V = xᵀP(λ(t))x,

.. math:: \dot V = -|x|^2 + \dot λ\, x^T P'(λ) x \le -\bigl(1 - |\dot λ| \sup_Λ \|P'\|_2\bigr) |x|^2,

and p_min|x|² ≤ V ≤ p_max|x|² uniformly on Λ, so the loop is exponentially stable whenever

.. math:: |\dot λ(t)| < ρ^* = 1 / \sup_{λ∈Λ} \|P'(λ)\|_2, \quad\text{i.e.}\quad |\dot Ω'_k| < ρ^* Ω_k .

This is the Lyapunov argument for slowly varying systems of H. K. Khalil, *Nonlinear
Systems*, 3rd ed., Prentice Hall 2002, §9.6 (Slowly varying systems), in its linear form
(C. A. Desoer, "Slowly varying system ẋ = A(t)x", IEEE Trans. Autom. Control 14(6),
780–781, 1969). It is sufficient, not necessary, and depends on the coordinates: the bound
is computed in the coordinates z = T⁻¹x that balance A(1) (:func:`scipy.linalg.matrix_balance`),
in the raw ones and in a diagonal T searched from the balanced one (any constant T gives a
valid bound), and the largest is reported. The sup
is taken on the grid (refined around its largest value), so it is an estimate of the sup, not
an enclosure. :func:`floquet_radius` checks it: the spectral radius of the monodromy matrix
of a periodic triangle λ(t) at a given rate (< 1: stable for that schedule, exactly up to
the integration error). :func:`critical_triangle_rate` scans the rate for the first
Floquet radius ≥ 1 (parametric resonance of the absorber), and :func:`switching_radius`
switches λ between the ends of the range: a radius > 1 there shows that no common
Lyapunov function exists over the range, so some bound on the rate is necessary.

Examples
--------
>>> from vdva_design.design import paper_design
>>> ra = range_analysis(paper_design(), "x", 0.3, n_margin=3)
>>> bool(ra.worst_decay > 0.0 and ra.rate_bound > 0.0)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla
import scipy.optimize as so

from vdva_design.analysis.baseline_compare import VdvaAxis
from vdva_design.analysis.linear_loop import loop_matrices
from vdva_design.analysis.margins import Margins
from vdva_design.analysis.vehicle_loop import lagged_margins, vehicle_loop
from vdva_design.design import Absorber, Design
from vdva_design.proofs.frozen_range import LAWS

__all__ = ["REALISATIONS", "RangeAnalysis", "critical_triangle_rate", "floquet_radius", "lyapunov_derivative",
           "range_analysis", "scaled_design", "switching_radius", "triangle_schedule",
           "worst_switching"]


def scaled_design(design: Design, axis: str, lam: float, law: str = "mass") -> Design:
    """``design`` with every absorber of ``axis`` at Ω' = λΩ under ``law`` (constant m_a or k_a)."""
    if law not in LAWS:
        raise ValueError(f"law must be one of {', '.join(LAWS)}, got {law!r}")
    loop = design.axes[axis]
    absorbers = tuple(Absorber(a.omega * lam, a.mass if law == "mass" else a.mass / lam**2)
                      for a in loop.absorbers)
    return design.with_axes({**design.axes, axis: replace(loop, absorbers=absorbers)})


#: How the loop realises a moving absorber (the rate bound depends on it, the frozen loop not):
#: ``"rate"`` the state (η, η̇), ``"normalised"`` (η, η̇/Ω'), the discrete step's for a
#: ``source = "rotor"`` absorber (:mod:`vdva_design.model.adaptive_absorbers`).
REALISATIONS = ("rate", "normalised")


def _a(design, axis, lam, law, realisation="rate") -> np.ndarray:
    a = loop_matrices(scaled_design(design, axis, lam, law), axis)[0]
    if realisation == "rate":
        return a
    # z = S x with S = diag(1, 1, 1, 1/Ω'_1, …): η̇_k/Ω'_k in place of η̇_k, at this λ
    s = np.ones(a.shape[0])
    s[3::2] = [1.0 / (ab.omega * lam) for ab in design.axes[axis].absorbers]
    return (s[:, None] * a) / s[None, :]


def lyapunov_derivative(a: np.ndarray, da: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P, P') of AᵀP + PA = −I and its derivative along dA = ``da``."""
    n = a.shape[0]
    p = sla.solve_continuous_lyapunov(a.T, -np.eye(n))
    dp = sla.solve_continuous_lyapunov(a.T, -(da.T @ p + p @ da))
    return p, dp


def _sup_dp(design, axis, law, lams, t_inv, t, realisation="rate") -> tuple[float, float]:
    """(sup ‖P'‖₂ on ``lams`` in coordinates z = T⁻¹x, where it is reached)."""
    best, where = 0.0, float(lams[0])
    for lam in lams:
        h = 1e-5 * lam     # A is quadratic in λ: the central difference is exact up to rounding
        a = t_inv @ _a(design, axis, lam, law, realisation) @ t
        da = t_inv @ (_a(design, axis, lam + h, law, realisation)
                      - _a(design, axis, lam - h, law, realisation)) @ t / (2 * h)
        norm = float(np.linalg.norm(lyapunov_derivative(a, da)[1], 2))
        if norm > best:
            best, where = norm, float(lam)
    return best, where


@dataclass
class RangeAnalysis:
    """The frozen loop of one axis over λ ∈ [1 − r, 1 + r] and the rate bound.

    Attributes
    ----------
    axis, law : str
    spread : float
        r.
    lambdas, decay : ndarray
        The grid of λ and α(λ) there, 1/s.
    worst_decay : float
        min α over the grid, 1/s; at ``worst_lambda``.
    worst_lambda : float
    phase_margin_min, gain_margin_min, stability_margin_min : float
        Worst margins over the margin grid: deg, dB-free ratio, distance to −1.
    rate_bound : float
        ρ* = 1/sup‖P'‖: |dλ/dt| below it keeps the loop stable, 1/s (fraction of Ω per s).
    rate_bound_coordinates : str
        ``"balanced"``, ``"raw"`` or ``"optimised diagonal"``: the coordinates of the bound.
    sup_dp_lambda : float
        Where the sup of ‖P'‖ is reached.
    scaling : ndarray
        The diagonal of T in those coordinates, z = T⁻¹x.
    """

    axis: str
    law: str
    spread: float
    lambdas: np.ndarray
    decay: np.ndarray
    worst_decay: float
    worst_lambda: float
    phase_margin_min: float
    gain_margin_min: float
    stability_margin_min: float
    rate_bound: float
    rate_bound_coordinates: str
    sup_dp_lambda: float
    scaling: np.ndarray

    def omega_rate_bound(self, omega: float) -> float:
        """|dΩ'/dt| bound for an absorber of nominal ``omega`` (rad/s), rad/s²."""
        return self.rate_bound * omega


def range_analysis(design: Design, axis: str, spread: float, law: str = "mass", *,
                   n_grid: int = 201, n_margin: int = 21, optimise: bool = True,
                   realisation: str = "rate", bounds: tuple[float, float] | None = None
                   ) -> RangeAnalysis:
    """Decay, margins and the rate bound of ``axis`` over λ ∈ [1 − r, 1 + r] (module notes).

    Parameters
    ----------
    design : Design
    axis : str
    spread : float
        r, 0 < r < 1.
    law : {"mass", "stiffness"}
    n_grid, n_margin : int
        Grid points for the decay and ‖P'‖, and for the margins.
    optimise : bool
        Also search a diagonal T (Nelder–Mead on 21 points of the range) for a larger bound.
    realisation : {"rate", "normalised"}
        :data:`REALISATIONS`: the absorber's state (η, η̇) or (η, η̇/Ω').
    bounds : (float, float), optional
        λ over [bounds[0], bounds[1]] instead of [1 − r, 1 + r] (a declared range
        [omega_min, omega_max] over Ω; ``spread`` is then only recorded).
    """
    if not design.axes[axis].absorbers:
        raise ValueError(f"axis {axis!r} has no absorber")
    if realisation not in REALISATIONS:
        raise ValueError(f"realisation must be one of {', '.join(REALISATIONS)}, got {realisation!r}")
    lo, hi = (1.0 - spread, 1.0 + spread) if bounds is None else bounds
    lams = np.linspace(lo, hi, n_grid)
    decay = np.array([-np.linalg.eigvals(_a(design, axis, lam, law)).real.max() for lam in lams])
    margins = [_vehicle_margins(scaled_design(design, axis, lam, law), axis)   # the check's loop
               for lam in np.linspace(lo, hi, n_margin)]
    n = _a(design, axis, 1.0, law).shape[0]
    base = np.diag(sla.matrix_balance(_a(design, axis, 1.0, law, realisation), permute=False)[1])
    candidates = [("balanced", base), ("raw", np.ones(n))]
    if optimise:     # any constant T gives a valid bound: take the best diagonal one found
        coarse = np.linspace(lo, hi, 21)

        def cost(z):
            diag = base * np.exp(np.concatenate([[0.0], z]))
            return math.log(_sup_dp(design, axis, law, coarse, np.diag(1.0 / diag),
                                    np.diag(diag), realisation)[0])

        res = so.minimize(cost, np.zeros(n - 1), method="Nelder-Mead",
                          options={"maxiter": 300, "xatol": 1e-3, "fatol": 1e-4})
        candidates.append(("optimised diagonal", base * np.exp(np.concatenate([[0.0], res.x]))))
    best = None
    for name, diag in candidates:
        t, t_inv = np.diag(diag), np.diag(1.0 / diag)
        sup, where = _sup_dp(design, axis, law, lams, t_inv, t, realisation)
        step = lams[1] - lams[0] if lams.size > 1 else spread
        fine = np.clip(np.linspace(where - step, where + step, 41), lo, hi)
        sup, where = max((sup, where), _sup_dp(design, axis, law, fine, t_inv, t, realisation))
        if best is None or 1.0 / sup > best[0]:
            best = (1.0 / sup, name, where, diag)
    k = int(np.argmin(decay))
    return RangeAnalysis(
        axis=axis, law=law, spread=float(spread), lambdas=lams, decay=decay,
        worst_decay=float(decay[k]), worst_lambda=float(lams[k]),
        phase_margin_min=min(m.phase_margin for m in margins),
        gain_margin_min=min(m.gain_margin for m in margins),
        stability_margin_min=min(m.stability_margin for m in margins),
        rate_bound=best[0], rate_bound_coordinates=best[1], sup_dp_lambda=best[2],
        scaling=best[3])


def triangle_schedule(spread: float, rate: float):
    """λ(t) of a triangle between 1 ± r at |dλ/dt| = ``rate`` (1/s), up first; and its period, s."""
    period = 4.0 * spread / rate

    def lam(t):
        u = (np.asarray(t, dtype=float) * rate / spread + 1.0) % 4.0    # 1 → 2 at λ = 1 + r
        return 1.0 + spread * np.where(u < 2.0, u - 1.0, 3.0 - u)

    return lam, period


def floquet_radius(design: Design, axis: str, spread: float, rate: float, law: str = "mass", *,
                   steps: int | None = None) -> float:
    """Spectral radius of the monodromy matrix of ẋ = A(λ(t))x over one triangle period.

    :func:`triangle_schedule` at ``rate`` (1/s); the product of exp(A(λ(t_mid)) Δt) over
    ``steps`` (default 4000: λ moves by r/1000 per step; each factor is exact for the frozen
    A, the product second order in Δt). < 1: exponentially stable under that schedule.
    """
    lam, period = triangle_schedule(spread, rate)
    steps = 4000 if steps is None else steps
    dt = period / steps
    mids = lam((np.arange(steps) + 0.5) * dt)
    phi = np.eye(_a(design, axis, 1.0, law).shape[0])
    for lm in mids:
        phi = sla.expm(_a(design, axis, float(lm), law) * dt) @ phi
    return float(np.max(np.abs(np.linalg.eigvals(phi))))


def switching_radius(design: Design, axis: str, spread: float, dwell: float,
                     law: str = "mass") -> float:
    """Spectral radius of e^{A(1+r)h} e^{A(1−r)h}: λ switched between the range's ends every
    ``dwell`` = h s.

    > 1 for some h certifies that no common Lyapunov function (quadratic or not) exists over
    the range: the loop is not stable under arbitrary variation of Ω' in it, so a bound on
    the rate is necessary, not an artefact of the proof.
    """
    lo, hi = _a(design, axis, 1.0 - spread, law), _a(design, axis, 1.0 + spread, law)
    return float(np.max(np.abs(np.linalg.eigvals(sla.expm(hi * dwell) @ sla.expm(lo * dwell)))))


def worst_switching(design: Design, axis: str, spread: float, law: str = "mass",
                    n: int = 300) -> tuple[float, float]:
    """(largest :func:`switching_radius`, its dwell in s) over dwells 0.01 … 10 nominal periods."""
    omega = min(a.omega for a in design.axes[axis].absorbers)
    dwells = np.geomspace(0.01, 10.0, n) * 2.0 * math.pi / omega
    radii = [switching_radius(design, axis, spread, float(h), law) for h in dwells]
    k = int(np.argmax(radii))
    return float(radii[k]), float(dwells[k])


def critical_triangle_rate(design: Design, axis: str, spread: float, law: str = "mass", *,
                           rates=None, steps: int = 800) -> float | None:
    """The smallest triangle rate |dλ/dt| (1/s) found with :func:`floquet_radius` ≥ 1.

    Scanned on ``rates`` (default 40 values, 0.05 … 200 /s, geometric) and refined by
    bisection between the last stable rate and the first unstable one. A scan, not a proof:
    a narrow unstable band between two scanned rates would be missed. None: all stable.
    """
    rates = np.geomspace(0.05, 200.0, 40) if rates is None else np.asarray(rates, dtype=float)
    prev = None
    for rate in rates:
        if floquet_radius(design, axis, spread, float(rate), law, steps=steps) >= 1.0:
            if prev is None:
                return float(rate)
            lo, hi = prev, float(rate)
            for _ in range(12):
                mid = math.sqrt(lo * hi)
                if floquet_radius(design, axis, spread, mid, law, steps=steps) >= 1.0:
                    hi = mid
                else:
                    lo = mid
            return hi
        prev = float(rate)
    return None


def _vehicle_margins(design: Design, axis: str) -> Margins:
    """The margins the design check reports: the vehicle's loop (motor lag, the hold's T/2)."""
    return lagged_margins(VdvaAxis(design, axis), design.vehicle.axis_inertia(axis), vehicle_loop(design))
