"""Per-axis linear error loops derived from the model's axis law (Eq. 14).

After feedback linearisation (proof 1) every axis obeys M·ë = v + f with
M = m (x, y, z) or J (φ, θ, ψ). With the axis law of :func:`vdva_design.model.equations.axis_law`
this is a linear system of order 2 + 2N in (e, ė, η_1, η̇_1, …, η_N, η̇_N).
This module builds that system symbolically, its characteristic polynomial
(eliminating η — Eq. 17 for N = 1) and the disturbance-to-error transfer
function, and evaluates them for a :class:`~vdva_design.design.Design`.

Examples
--------
>>> loop = axis_loop("x", 1)
>>> sp.degree(loop.characteristic_polynomial(), loop.s)
4
>>> import numpy as np
>>> from vdva_design.design import paper_design
>>> A, B = numeric_state_space(paper_design(), "x")
>>> bool(np.all(np.linalg.eigvals(A).real < 0))
True
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import sympy as sp

from vdva_design.design import Design
from vdva_design.model.equations import AxisSymbols, axis_law, axis_symbols, vehicle_symbols
from vdva_design.model.numbers import axis_numbers

__all__ = ["AxisLoopModel", "axis_loop", "cached_axis_loop", "numeric_polynomial", "numeric_state_space"]


@dataclass
class AxisLoopModel:
    """The linear error loop of one axis with N absorbers, as SymPy objects.

    Attributes
    ----------
    axis : str
    gains : AxisSymbols
        β0, β1, k_a,k, m_a,k symbols.
    M : sympy.Symbol
        m or J of the axis (kg or kg·m²).
    state : list of sympy.Symbol
        (e, ė, η_1, η̇_1, …).
    rhs : list of sympy.Expr
        Time derivative of ``state`` with disturbance ``f`` (Eq. 14 in M ë = v + f).
    f : sympy.Symbol
        The disturbance force/torque of the axis (N or N·m).
    s : sympy.Symbol
        The Laplace variable.
    """

    axis: str
    gains: AxisSymbols
    M: sp.Symbol
    state: list
    rhs: list
    f: sp.Symbol
    v: sp.Expr
    s: sp.Symbol

    @property
    def n_absorbers(self) -> int:
        """N."""
        return len(self.gains.ka)

    @cached_property
    def A(self) -> sp.Matrix:
        """State matrix ∂rhs/∂state (exact: the loop is linear)."""
        return sp.Matrix(self.rhs).jacobian(sp.Matrix(self.state))

    @cached_property
    def B(self) -> sp.Matrix:
        """Disturbance input matrix ∂rhs/∂f."""
        return sp.Matrix(self.rhs).diff(self.f)

    @cached_property
    def transfer(self) -> tuple[sp.Poly, sp.Poly]:
        """E(s)/F(s) as (numerator, monic denominator) polynomials in s.

        Derived by Laplace-transforming ``rhs`` (zero initial state) and solving
        the linear equations for E and every H_k — eliminating η.
        """
        s = self.s
        n = self.n_absorbers
        E = sp.Symbol("E")
        H = sp.symbols(f"H0:{n}") if n else ()
        F = sp.Symbol("F")
        # ë = rhs[1]; η̈_k = rhs[3 + 2k]; replace x ↦ X(s), ẋ ↦ s X(s), f ↦ F(s).
        sub = {self.state[0]: E, self.state[1]: s * E, self.f: F}
        for k in range(n):
            sub[self.state[2 + 2 * k]] = H[k]
            sub[self.state[3 + 2 * k]] = s * H[k]
        eqs = [sp.Eq(s**2 * E, self.rhs[1].subs(sub))]
        eqs += [sp.Eq(s**2 * H[k], self.rhs[3 + 2 * k].subs(sub)) for k in range(n)]
        sol = sp.solve(eqs, [E, *H], dict=True)[0]
        ratio = sp.cancel(sp.together(sol[E] / F))
        num, den = sp.fraction(ratio)
        den_p = sp.Poly(sp.expand(den), s)
        num_p = sp.Poly(sp.expand(num), s)
        lc = den_p.LC()
        return (sp.Poly(sp.expand(num_p.as_expr() / lc), s),
                sp.Poly(sp.expand(den_p.as_expr() / lc), s))

    def characteristic_polynomial(self) -> sp.Expr:
        """The monic error polynomial of degree 2 + 2N (Eq. 17 for N = 1)."""
        return self.transfer[1].as_expr()

    def numeric_subs(self, design: Design) -> dict:
        """Numbers of ``design`` for this loop's symbols (:func:`~vdva_design.model.numbers.axis_numbers`)."""
        symbols = (self.M, self.gains.beta0, self.gains.beta1, *self.gains.ka, *self.gains.ma)
        return dict(zip(symbols, axis_numbers(design, self.axis), strict=True))


def axis_loop(axis: str, n: int, *, coupling_sign: int = 1) -> AxisLoopModel:
    """The linear error loop of ``axis`` with ``n`` absorbers, from :func:`axis_law`."""
    p = vehicle_symbols()
    gains = axis_symbols(axis, n)
    M = p.axis_inertia(axis)
    e, de = sp.symbols("e \\dot{e}", real=True)
    eta = [sp.Symbol(f"\\eta_{k + 1}", real=True) for k in range(n)]
    deta = [sp.Symbol(f"\\dot\\eta_{k + 1}", real=True) for k in range(n)]
    f = sp.Symbol("f", real=True)
    v, eta_dd = axis_law(e, de, eta, gains, coupling_sign=coupling_sign)
    state = [e, de]
    rhs = [de, (v + f) / M]          # M ë = v + f (proof 1)
    for h, dh, dd in zip(eta, deta, eta_dd, strict=True):
        state += [h, dh]
        rhs += [dh, dd]
    return AxisLoopModel(axis=axis, gains=gains, M=M, state=state, rhs=rhs, f=f, v=v,
                         s=sp.Symbol("s"))


@functools.cache
def cached_axis_loop(axis: str, n: int, coupling_sign: int = 1) -> AxisLoopModel:
    """:func:`axis_loop`, built once per (axis, N, sign); its transfer function is solved once too.

    Share it read-only: callers must not mutate the returned model.
    """
    return axis_loop(axis, n, coupling_sign=coupling_sign)


def numeric_state_space(design: Design, axis: str) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the error loop of ``axis`` for the numbers of ``design`` (float arrays)."""
    loop = cached_axis_loop(axis, len(design.axes[axis].absorbers))
    sub = loop.numeric_subs(design)
    A = np.array(loop.A.subs(sub).evalf(), dtype=float)
    B = np.array(loop.B.subs(sub).evalf(), dtype=float)
    return A, B


def numeric_polynomial(design: Design, axis: str) -> np.ndarray:
    """Coefficients (highest power first, monic) of the error polynomial of ``axis``."""
    loop = cached_axis_loop(axis, len(design.axes[axis].absorbers))
    sub = loop.numeric_subs(design)
    den = loop.transfer[1]
    return np.array([float(c.subs(sub)) for c in den.all_coeffs()], dtype=float)
