r"""The motor-lag limit along a manoeuvre: the hover loop of :mod:`~vdva_design.analysis.hover_lag` tilted.

A manoeuvre holds the vehicle tilted while it accelerates: θ = θ₀ with ẍ = −g tan θ₀
(Eq. 3 with u = m g/cos θ₀; z stays level). Along that steady flight the errors of the
discrete step are at rest, so its linearisation is an operating point like hover, but a
different one: the thrust leans (ẍ and z̈ both take δu: −sin θ₀/m and cos θ₀/m, so z
couples into x), θ moves z (z̈ = −g tan θ₀ δθ), and the rigid body's torque map is
ë = W(θ₀, ψ)⁻¹ J⁻¹ τ (:mod:`vdva_design.model.attitude_law`), which at θ₀ ≠ 0 mixes roll
and yaw as well. The map is the whole plant (16 states with the lagged wrench) held over T
by the matrix exponential, and every controller state.

On quad-1500g (``tests/test_lag_onset.py``) the level hover tolerates 31.5 ms at
|ψ| ≤ 0.5 rad, and its build scenario without disturbances diverges from 20.2 ms: the
manoeuvre holds 0.48 rad of pitch, where this limit is 18.9 ms. The design check does not
take it (it needs the pitch a flight holds, which is the scenario's, not the design's);
:func:`tilted_lag_limit` is for a caller that knows it.

Examples
--------
>>> from vdva_design.design import paper_design
>>> d = paper_design()
>>> level = tilted_lag_limit(d, pitch_max=0.0, yaw_max=0.0)
>>> from vdva_design.analysis.hover_lag import hover_lag_limit
>>> abs(level / hover_lag_limit(d, yaw_max=0.0) - 1.0) < 1e-4    # level: the hover block's
True
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from vdva_design.analysis.hover_lag import full_jacobians
from vdva_design.analysis.sampled_lag import first_instability
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import Design
from vdva_design.model.attitude_law import kinematic_matrix

__all__ = ["tilted_lag_limit", "tilted_lag_radius", "tilted_map"]

#: Pitches and yaws tried, as fractions of their largest.
_FRACTIONS = (0.0, 0.5, 1.0)


def tilted_map(design: Design, tau: float, pitch: float, yaw: float = 0.0,
               jacobians=None) -> np.ndarray:
    """The one-period map of the whole loop along the steady flight at pitch ``pitch`` (rad).

    Parameters
    ----------
    design : Design
    tau : float
        Motor time constant, s (> 0).
    pitch, yaw : float
        θ₀ and ψ of the operating point, rad.
    jacobians : tuple, optional
        :func:`~vdva_design.analysis.hover_lag.full_jacobians` at that point (computed when
        not given).

    Returns
    -------
    ndarray
        (x, y, z, φ, θ, ψ and rates, u − u₀, τ_φ, τ_θ, τ_ψ), then every controller state.
    """
    Dy, Dxi, By, Axi = jacobians if jacobians is not None else full_jacobians(design, yaw, pitch)
    v = design.vehicle
    T, c, s = 1.0 / float(design.controller.rate), math.cos(pitch), math.sin(pitch)
    A = np.zeros((20, 20))                             # (state, held command)
    A[0:6, 6:12] = np.eye(6)
    # Eq. 3's translational rows at θ₀, φ = 0, u₀ = m g/cos θ₀
    A[6, 4], A[6, 12] = -v.g, -s / v.mass
    A[7, 3] = v.g
    A[8, 4], A[8, 12] = -v.g * s / c, c / v.mass
    W = np.array(kinematic_matrix(pitch, yaw).evalf(), dtype=float)
    A[9:12, 13:16] = np.linalg.solve(W, np.diag([1.0 / j for j in v.inertia]))
    A[12:16, 12:16], A[12:16, 16:20] = -np.eye(4) / tau, np.eye(4) / tau
    E = expm(A * T)
    n, nxi = 16, Axi.shape[0]
    phi = np.zeros((n + nxi, n + nxi))
    phi[:n, :n] = E[:n, :n]
    phi[:n, :12] += E[:n, n:] @ Dy
    phi[:n, n:] = E[:n, n:] @ Dxi
    phi[n:, :12], phi[n:, n:] = By, Axi
    return phi


def tilted_lag_radius(design: Design, tau: float, pitch: float, yaw: float = 0.0,
                      jacobians=None) -> float:
    """Spectral radius of :func:`tilted_map` (dimensionless; stable iff < 1)."""
    return float(np.max(np.abs(np.linalg.eigvals(tilted_map(design, tau, pitch, yaw, jacobians)))))


def tilted_lag_limit(design: Design, *, pitch_max: float, yaw_max: float | None = None,
                     estimate: float = 0.02) -> float:
    """The largest motor time constant, s, of the steady flights up to ``pitch_max``.

    The least over θ₀ ∈ (0, ½, 1)·``pitch_max`` and ψ ∈ (0, ½, 1)·``yaw_max`` (default
    :attr:`~vdva_design.analysis.thresholds.Thresholds.lag_yaw_max`; 0 with
    ``attitude_model = "rigid-body"``) of the first loss of stability near ``estimate`` (s),
    to 1e-4 relative.
    """
    yaw_max = THRESHOLDS.lag_yaw_max if yaw_max is None else float(yaw_max)
    if design.controller.attitude_model != "paper":
        yaw_max = 0.0
    best = math.inf
    for pitch in sorted({abs(pitch_max) * f for f in _FRACTIONS}):
        for yaw in sorted({abs(yaw_max) * f for f in _FRACTIONS}):
            jac = full_jacobians(design, yaw, pitch)
            best = min(best, first_instability(
                lambda t, p=pitch, y=yaw, j=jac: tilted_lag_radius(design, t, p, y, j) < 1.0,
                estimate, rel=1e-4))
    return best
