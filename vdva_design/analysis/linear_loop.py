"""Each axis loop as a python-control system, built from the one SymPy model.

The error loop of one axis (M ë = v + f with the axis law of Eq. 14) has the
disturbance f (N or N·m) as input. :func:`axis_statespace` gives it with two
outputs, the error e (m or rad) and the virtual control v (N or N·m);
:func:`axis_transfer` gives E(s)/F(s), whose numerator carries the zeros at ±jΩ_k;
:func:`open_loop_transfer` gives the loop gain L(s) = C(s)/(M s²) broken at the
plant input, with C(s) = β0 + β1 s + Σ k_a,k s²/(s² + Ω_k²) (η eliminated).

Examples
--------
>>> from vdva_design.design import paper_design
>>> sys = axis_statespace(paper_design(), "x")
>>> sys.nstates, sys.output_labels
(4, ['e', 'v'])
>>> tf = axis_transfer(paper_design(), "x")
>>> bool(abs(tf(5j)) < 1e-12)        # the notch at Ω = 5 rad/s
True
"""

from __future__ import annotations

import functools

import control as ct
import numpy as np
import sympy as sp

from vdva_design.design import Design
from vdva_design.model.axis_loop import cached_axis_loop
from vdva_design.model.numbers import axis_numbers

__all__ = ["axis_statespace", "axis_transfer", "characteristic_coefficients",
           "loop_matrices", "open_loop_transfer"]


@functools.cache
def _matrix_function(axis: str, n: int):
    """Lambdified (A, B, C) of the loop, C = ∂(e, v)/∂state, in the gain symbols."""
    loop = cached_axis_loop(axis, n)
    C = sp.Matrix([[1] + [0] * (len(loop.state) - 1),
                   [sp.diff(loop.v, x) for x in loop.state]])
    args = [loop.M, loop.gains.beta0, loop.gains.beta1, *loop.gains.ka, *loop.gains.ma]
    return sp.lambdify(args, [loop.A, loop.B, C], "numpy")


def loop_matrices(design: Design, axis: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of the error loop of ``axis`` as float arrays.

    State (e, ė, η_1, η̇_1, …), input f, outputs (e, v). Same numbers as
    :func:`vdva_design.model.axis_loop.numeric_state_space`, but lambdified once per (axis, N)
    so the tuner can call it in its inner loop.
    """
    n = len(design.axes[axis].absorbers)
    A, B, C = _matrix_function(axis, n)(*axis_numbers(design, axis))
    return (np.array(A, dtype=float), np.array(B, dtype=float).reshape(-1, 1),
            np.array(C, dtype=float))


def axis_statespace(design: Design, axis: str) -> ct.StateSpace:
    """The error loop of ``axis``: input f (N or N·m), outputs e (m or rad) and v (N or N·m)."""
    A, B, C = loop_matrices(design, axis)
    n = A.shape[0]
    names = ["e", "de"] + [f"{p}{k + 1}" for k in range((n - 2) // 2) for p in ("eta", "deta")]
    return ct.ss(A, B, C, np.zeros((2, 1)), inputs=["f"], outputs=["e", "v"], states=names,
                 name=f"{axis}_loop")


def axis_transfer(design: Design, axis: str) -> ct.TransferFunction:
    """E(s)/F(s) of ``axis`` (m/N or rad/(N·m)) from the model's symbolic transfer function."""
    args = axis_numbers(design, axis)
    num_f, den_f = _transfer_function(axis, len(design.axes[axis].absorbers))
    num_c = np.array(np.broadcast_arrays(*num_f(*args)), dtype=float)
    den_c = np.array(np.broadcast_arrays(*den_f(*args)), dtype=float)
    return ct.tf(num_c, den_c, inputs=["f"], outputs=["e"], name=f"{axis}_E_over_F")


def characteristic_coefficients(design: Design, axis: str) -> np.ndarray:
    """Monic coefficients (highest power first) of the error polynomial (Eq. 17 for N = 1).

    The denominator of :func:`axis_transfer`, lambdified from the model; the same
    numbers as :func:`vdva_design.model.axis_loop.numeric_polynomial`, without a SymPy substitution.
    """
    _num_f, den_f = _transfer_function(axis, len(design.axes[axis].absorbers))
    return np.array(np.broadcast_arrays(*den_f(*axis_numbers(design, axis))), dtype=float)


@functools.cache
def _transfer_function(axis: str, n: int):
    """Lambdified numerator and denominator coefficients of the model's E(s)/F(s)."""
    loop = cached_axis_loop(axis, n)
    args = [loop.M, loop.gains.beta0, loop.gains.beta1, *loop.gains.ka, *loop.gains.ma]
    num, den = loop.transfer
    return (sp.lambdify(args, num.all_coeffs(), "numpy"),
            sp.lambdify(args, den.all_coeffs(), "numpy"))


def open_loop_transfer(design: Design, axis: str) -> ct.TransferFunction:
    """L(s) = C(s)·P(s), P = 1/(M s²): the loop broken at the plant input.

    C(s) = β0 + β1 s + Σ_k k_a,k s²/(s² + Ω_k²) is the axis law of Eq. 14 with η
    eliminated, built from the gains by products and sums: (β0 + β1 s)·Q(s) +
    Σ_k k_a,k s² Q(s)/(s² + Ω_k²) over M s² Q(s), Q = Π (s² + Ω_k²). (Deriving it as
    1/G − M s² from E/F cancels badly for N ≥ 3.) The margins themselves are
    :func:`vdva_design.analysis.margins.loop_margins`, which works in a scaled variable.
    """
    loop = design.axes[axis]
    M = design.vehicle.axis_inertia(axis)
    factors = [np.array([1.0, 0.0, float(a.omega) ** 2]) for a in loop.absorbers]
    Q = functools.reduce(np.polymul, factors, np.array([1.0]))
    num = np.polymul([loop.beta1, loop.beta0], Q)
    for k, ab in enumerate(loop.absorbers):
        others = functools.reduce(np.polymul, [f for j, f in enumerate(factors) if j != k],
                                  np.array([1.0]))
        num = np.polyadd(num, float(ab.stiffness) * np.polymul([1.0, 0.0, 0.0], others))
    return ct.tf(num, np.polymul([M, 0.0, 0.0], Q), name=f"{axis}_L")
