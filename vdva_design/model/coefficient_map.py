"""Which closed-loop polynomials an axis can reach with its absorber frequencies fixed.

With every absorber frequency Ω_k fixed by its disturbance (Eq. 6), the free
parameters of one axis are θ = (β0, β1, k_a,1 … k_a,N), m_a,k = k_a,k/Ω_k². The
error polynomial of the loop (Eq. 17 for N = 1) is then *affine* in θ::

    p(s) = c0 + G·θ        (coefficients below the leading 1, highest power first)

This module derives c0 and G from the one SymPy model (:func:`vdva_design.model.axis_loop.axis_loop`),
proves the map affine, and characterises its image. Eliminating η (Eq. 17)::

    M·p(s) = (M s² + β1 s + β0)·Q(s) + s²·Σ_k k_a,k Q(s)/(s² + Ω_k²),   Q = Π_k (s² + Ω_k²)

so the odd part of p is always (β1/M)·s·Q(s): a monic polynomial of degree
2N + 2 is reachable iff its odd part is a multiple of s·Q(s) (for N = 1:
a1 = Ω²·a3), with β1 > 0, β0 = M·p(0)/Q(0) > 0 and every
k_a,k = −M·p(jΩ_k)/(Ω_k² Q_k(jΩ_k)) > 0. The even part is unrestricted.

Examples
--------
>>> from vdva_design.design import paper_design
>>> cmap = coefficient_map(paper_design(), "x")
>>> [round(float(c), 4) for c in cmap.coefficients(cmap.theta_of(paper_design().axes["x"]))]
[1.0204, 63.0102, 25.5102, 637.7551]
>>> round(cmap.odd_defect([4 * 5.0, 6 * 25.0, 4 * 125.0, 625.0]), 12)   # (s + 5)⁴
0.0
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.optimize import lsq_linear

from vdva_design.design import Absorber, AxisLoop, Design
from vdva_design.model.axis_loop import cached_axis_loop

__all__ = ["CoefficientMap", "coefficient_map", "symbolic_coefficient_map"]


@functools.cache
def symbolic_coefficient_map(axis: str, n: int):
    """(c0, G, θ, M, Ω) of ``axis`` with ``n`` absorbers, as SymPy objects.

    Substitutes m_a,k = k_a,k/Ω_k² (Eq. 6) into the characteristic polynomial of
    :func:`~vdva_design.model.axis_loop.axis_loop` and splits it into c0 + G·θ. Raises
    ``AssertionError`` if the map were not affine in θ (it is, for every N).
    """
    loop = cached_axis_loop(axis, n)
    omegas = sp.symbols(f"Omega_1:{n + 1}", positive=True) if n else ()
    sub = {m: k / w**2 for k, m, w in zip(loop.gains.ka, loop.gains.ma, omegas, strict=True)}
    coeffs = sp.Matrix([sp.cancel(c.subs(sub)) for c in loop.transfer[1].all_coeffs()[1:]])
    theta = [loop.gains.beta0, loop.gains.beta1, *loop.gains.ka]
    G = coeffs.jacobian(theta).applyfunc(sp.cancel)
    assert not (G.free_symbols & set(theta)), "coefficients must be affine in (β0, β1, k_a)"
    c0 = coeffs.subs(dict.fromkeys(theta, 0)).applyfunc(sp.cancel)
    assert (coeffs - c0 - G * sp.Matrix(theta)).applyfunc(sp.cancel) == sp.zeros(len(coeffs), 1)
    return c0, G, theta, loop.M, omegas


@functools.cache
def _numeric_map(axis: str, n: int):
    c0, G, _theta, M, omegas = symbolic_coefficient_map(axis, n)
    return sp.lambdify([M, *omegas], [c0, G], "numpy")


@dataclass(frozen=True)
class CoefficientMap:
    """The affine map θ ↦ coefficients of one axis, for fixed M and Ω_k.

    Attributes
    ----------
    axis : str
    inertia : float
        M: m (kg) on x, y, z or J (kg·m²) on φ, θ, ψ.
    omegas : tuple of float
        Absorber frequencies Ω_k, rad/s.
    c0 : ndarray, shape (2N + 2,)
        Coefficients at θ = 0 (the lower ones of s²·Q(s)).
    G : ndarray, shape (2N + 2, N + 2)
        ∂ coefficients / ∂θ, θ = (β0, β1, k_a,1 … k_a,N) in SI units.
    """

    axis: str
    inertia: float
    omegas: tuple[float, ...]
    c0: np.ndarray
    G: np.ndarray

    @property
    def n(self) -> int:
        """Number of absorbers N."""
        return len(self.omegas)

    def coefficients(self, theta) -> np.ndarray:
        """Monic coefficients below the leading 1 for gains ``theta`` (highest power first)."""
        return self.c0 + self.G @ np.asarray(theta, dtype=float)

    def polynomial(self, theta) -> np.ndarray:
        """Full monic coefficient vector (with the leading 1)."""
        return np.concatenate(([1.0], self.coefficients(theta)))

    def poles(self, theta) -> np.ndarray:
        """Closed-loop poles (1/s) for ``theta``."""
        return np.roots(self.polynomial(theta))

    def theta_of(self, loop: AxisLoop) -> np.ndarray:
        """θ = (β0, β1, k_a,1 …) of an :class:`AxisLoop` with these absorber frequencies."""
        return np.array([loop.beta0, loop.beta1, *(a.stiffness for a in loop.absorbers)])

    def loop_of(self, theta) -> AxisLoop:
        """The :class:`AxisLoop` for ``theta``: m_a,k = k_a,k/Ω_k² (Eq. 6)."""
        theta = [float(t) for t in theta]
        absorbers = tuple(Absorber(omega=w, mass=k / w**2)
                          for w, k in zip(self.omegas, theta[2:], strict=True))
        return AxisLoop(beta0=theta[0], beta1=theta[1], absorbers=absorbers)

    def odd_defect(self, coeffs) -> float:
        """Relative distance of ``coeffs`` (below the leading 1) from the reachable subspace.

        Zero iff the odd part of the polynomial is a multiple of s·Q(s) — the
        structural condition a1 = Ω²·a3 for N = 1 (positivity aside).
        """
        d = np.asarray(coeffs, dtype=float)
        W = self._scaling(d)
        A = W[:, None] * self.G
        rhs = W * (d - self.c0)
        sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
        return float(np.linalg.norm(A @ sol - rhs) / max(np.linalg.norm(W * d), 1e-300))

    def is_reachable(self, coeffs, *, tol: float = 1e-10) -> bool:
        """True iff ``coeffs`` (below the leading 1) are reached by positive gains.

        The structural condition (:meth:`odd_defect` ≤ ``tol``) and β0, β1, every
        k_a > 0. For example (N = 1, Ω = 5) (s + 5)⁴ is reachable, (s + 1)(s + 2)(s + 3)(s + 4)
        is not (a1 = 50 ≠ Ω² a3 = 250).
        """
        if self.odd_defect(coeffs) > tol:
            return False
        theta, _ = self.least_squares(coeffs, lower=-np.inf)
        return bool(np.all(theta > 0))

    def least_squares(self, coeffs, *, lower: float = 0.0) -> tuple[np.ndarray, float]:
        """θ ≥ ``lower`` nearest to ``coeffs`` in scaled coefficient space, and the residual.

        Rows are scaled by ω_ref^−i (ω_ref: geometric mean root magnitude) so that
        every coefficient a_i ~ ω^i weighs alike. The residual is relative
        (‖W(c(θ) − d)‖ / ‖W d‖); it is ~1e-16 when the request is reachable.
        """
        d = np.asarray(coeffs, dtype=float)
        W = self._scaling(d)
        A = W[:, None] * self.G
        rhs = W * (d - self.c0)
        sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
        if np.any(sol < lower):
            col = np.maximum(np.linalg.norm(A, axis=0), 1e-300)
            res = lsq_linear(A / col, rhs, bounds=(lower * col, np.inf), method="bvls",
                             tol=1e-14)
            sol = res.x / col
        resid = float(np.linalg.norm(A @ sol - rhs) / max(np.linalg.norm(W * d), 1e-300))
        return sol, resid

    def _scaling(self, d: np.ndarray) -> np.ndarray:
        n = len(d)
        w_ref = abs(d[-1]) ** (1.0 / n) if d[-1] != 0 else 1.0
        return w_ref ** -np.arange(1.0, n + 1.0)


def coefficient_map(design: Design, axis: str) -> CoefficientMap:
    """The :class:`CoefficientMap` of ``axis`` for the vehicle and absorbers of ``design``."""
    loop = design.axes[axis]
    omegas = tuple(float(a.omega) for a in loop.absorbers)
    M = float(design.vehicle.axis_inertia(axis))
    c0, G = _numeric_map(axis, len(omegas))(M, *omegas)
    n = 2 * len(omegas) + 2
    c0 = np.broadcast_to(np.asarray(c0, dtype=float).reshape(-1), (n,)).copy()
    G = np.array(np.asarray(G, dtype=object).tolist(), dtype=float).reshape(n, len(omegas) + 2)
    return CoefficientMap(axis=axis, inertia=M, omegas=omegas, c0=c0, G=G)
