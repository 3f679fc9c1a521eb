"""The largest motor lag of the exact sampled-data loop: ZOH plant and first-order motor
lag in closed form, absorbers stepped exactly, the radius bisected.
"""

from __future__ import annotations

import math

import numpy as np

from vdva_design.analysis.delay_margin import _phi, lag_limit
from vdva_design.analysis.linear_loop import loop_matrices
from vdva_design.analysis.margins import loop_polynomials
from vdva_design.design import Design
from vdva_design.model.absorber_zoh import absorber_zoh_matrix

__all__ = [
    "first_instability",
    "sampled_lag_limit",
    "sampled_lag_radius",
]


def sampled_lag_radius(design: Design, axis: str, tau: float) -> float:
    """Spectral radius of the loop of ``axis`` sampled at the controller rate, motor lag τ (s).

    State (e, ė, η_1, η̇_1, …, f): plant M ë = f with τ ḟ = v − f and v held over T
    (the exact ZOH in closed form), v_k = K z_k with K the v row of the
    model's loop (:func:`vdva_design.analysis.linear_loop.loop_matrices`), each absorber stepped by
    :func:`vdva_design.model.absorber_zoh.absorber_zoh_matrix`. Stable iff < 1.

    Parameters
    ----------
    design : Design
    axis : str
    tau : float
        Motor time constant, s (> 0).

    Returns
    -------
    float
        Dimensionless.
    """
    return _sampled_map(design, axis)(tau)


def sampled_lag_limit(design: Design, axis: str, *, estimate: float | None = None) -> float:
    """The largest motor time constant, s, for which the exact sampled loop stays stable.

    Bisection (relative width 1e-7) on :func:`sampled_lag_radius` < 1, from a bracket
    [estimate/1.25, 1.25·estimate] around the T/2 estimate (:func:`lag_limit`), widened
    by factors of 2 until it brackets a loss of stability.

    Parameters
    ----------
    design : Design
    axis : str
    estimate : float, optional
        The T/2 estimate, s (computed when not given).

    Returns
    -------
    float
        s; 0 when the loop is unstable at the smallest lag tried (estimate/1e3, or
        the estimate is 0), ``inf`` when still stable at 1e3 × the estimate.
    """
    if estimate is None:
        estimate = lag_limit(loop_polynomials(design, axis), 0.5 / float(design.controller.rate))[0]
    if not (estimate > 0 and math.isfinite(estimate)):
        return float(estimate) if estimate == math.inf else 0.0

    radius = _sampled_map(design, axis)
    return first_instability(lambda t: radius(t) < 1.0, estimate)


def first_instability(stable, estimate: float, *, rel: float = 1e-7) -> float:
    """The first lag τ, s, at which ``stable(τ)`` turns false, searched near ``estimate`` (s).

    The bracket [estimate/1.25, 1.25·estimate] is widened by factors of 2 until ``stable``
    holds at its low end and fails at its high end, then bisected to relative width ``rel``.

    Returns
    -------
    float
        s; 0 when still unstable below estimate/1e3, ``inf`` when stable above 1e3 × it.
    """
    lo, hi = estimate / 1.25, estimate * 1.25
    while not stable(lo):
        lo, hi = lo / 2.0, lo
        if lo < estimate * 1e-3:
            return 0.0
    while stable(hi):
        lo, hi = hi, hi * 2.0
        if hi > estimate * 1e3:
            return math.inf
    while hi - lo > rel * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


# --------------------------------------------------------------------------- internals

def _sampled_map(design: Design, axis: str):
    """τ ↦ spectral radius of the one-period map of :func:`sampled_lag_radius`.

    The absorber rows do not depend on τ and are built once.
    """
    A, _B, C = loop_matrices(design, axis)
    T, n, M = 1.0 / float(design.controller.rate), A.shape[0], design.vehicle.axis_inertia(axis)
    base = np.zeros((n + 1, n + 1))                    # (e, ė, η_1, η̇_1, …, f)
    for k, ab in enumerate(design.axes[axis].absorbers):
        i = 2 + 2 * k
        Z = absorber_zoh_matrix(ab.omega, T)           # columns (η, η̇, e)
        base[i:i + 2, i:i + 2] += Z[:, :2]
        base[i:i + 2, 0] += Z[:, 2]
    rows = (0, 1, n)
    K = C[1]

    def radius(tau: float) -> float:
        E = _lag_zoh(M, tau, T)
        phi = base.copy()
        for i, r in enumerate(rows):
            for j, c in enumerate(rows):
                phi[r, c] += E[i, j]
            phi[r, :n] += E[i, 3] * K
        return float(np.max(np.abs(np.linalg.eigvals(phi))))

    return radius


def _lag_zoh(M: float, tau: float, T: float) -> np.ndarray:
    """One period of M ë = f, τ ḟ = v − f with v held: rows e, ė, f; columns e, ė, f, v.

    The exact zero-order hold in closed form, with x = T/τ and the functions
    φ_k(x) = Σ_j (−x)^j/(j + k)! (:func:`_phi`): the matrix exponential without
    its cancellation at τ ≫ T.
    """
    x = T / tau
    p1, p2, p3 = _phi(1, x), _phi(2, x), _phi(3, x)
    return np.array([[1.0, T, T * T * p2 / M, T * T * x * p3 / M],
                     [0.0, 1.0, T * p1 / M, T * x * p2 / M],
                     [0.0, 0.0, math.exp(-x), x * p1]])
