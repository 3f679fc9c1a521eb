"""Control effort of an axis loop in the paper's disturbed hover (Section 4.1), linear estimate.

In scenario 1 the harmonic disturbances switch on abruptly: f_x = f_y = sin 5t N,
f_z = sin 20t N for t > 20 s; τ_φd = 0.3 sin 100t N·m for t > 5 s,
τ_θd = 0.3 sin 80t N·m for t > 20 s, τ_ψd = sin 30t N·m for t > 16 s. Each axis of the
linearised closed loop (M ë = v + f, Eq. 14) is driven from rest by its
disturbance, and the peak |v| (N or N·m) is the effort the axis spends. With
perfect rejection v → −f in steady state, so the peak is at least the amplitude;
the excess is the transient the tuning pays at switch-on.

The response is computed exactly: the disturbance is the output of an undamped
oscillator appended to the loop, and the augmented autonomous system is stepped
with its matrix exponential.

Examples
--------
>>> from vdva_design.design import paper_design
>>> round(peak_effort(paper_design(), "x"), 2)
1.78
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.linalg import expm

from vdva_design.analysis.linear_loop import loop_matrices
from vdva_design.design import Design
from vdva_design.scenarios.presets import PRESETS as SCENARIO_PRESETS
from vdva_design.scenarios.scenario import Disturbance

__all__ = ["PAPER_HOVER_DISTURBANCES", "peak_effort"]


#: Scenario 1 (Section 4.1) disturbances per axis: the ``paper-1-disturbed`` preset's own.
PAPER_HOVER_DISTURBANCES: dict[str, Disturbance] = {
    d.axis: d for d in SCENARIO_PRESETS["paper-1-disturbed"].disturbances}


def peak_effort(design: Design, axis: str, disturbance: Disturbance | None = None, *,
                horizon: float | None = None, samples_per_period: int = 60,
                max_horizon: float = 200.0) -> float:
    """Peak |v| (N or N·m) of the linear loop of ``axis`` driven from rest by ``disturbance``.

    Parameters
    ----------
    design : Design
    axis : str
    disturbance : Disturbance, optional
        Default: the scenario-1 disturbance of ``axis``
        (:data:`PAPER_HOVER_DISTURBANCES`), at the axis' first absorber frequency
        when it has absorbers.
    horizon : float, optional
        Simulated time after switch-on, s. Default: twelve time constants of the
        slowest pole (at least ten disturbance periods, at most ``max_horizon``).
    samples_per_period : int
        Time steps per period of the fastest of disturbance and loop (at most 1 ms).
    max_horizon : float
        Cap on the default horizon, s.

    Returns
    -------
    float
        ``inf`` when the loop is unstable.
    """
    if disturbance is None:
        base = PAPER_HOVER_DISTURBANCES[axis]
        absorbers = design.axes[axis].absorbers
        omega = absorbers[0].omega if absorbers else base.omega
        disturbance = replace(base, omega=omega)
    A, B, C = loop_matrices(design, axis)
    alpha = -float(np.max(np.linalg.eigvals(A).real))
    if not alpha > 0:
        return math.inf
    w = disturbance.omega
    if horizon is None:
        horizon = min(max(12.0 / alpha, 20.0 * math.pi / w), max_horizon)
    n = A.shape[0]
    # Augmented system: loop states, then (s_w, c_w) with f = F·s_w, s_w = sin(w t).
    Aa = np.zeros((n + 2, n + 2))
    Aa[:n, :n] = A
    Aa[:n, n] = B[:, 0] * disturbance.amplitude
    Aa[n, n + 1] = w
    Aa[n + 1, n] = -w
    z0 = np.zeros(n + 2)
    z0[n] = math.sin(w * disturbance.start + disturbance.phase)
    z0[n + 1] = math.cos(w * disturbance.start + disturbance.phase)
    fastest = float(np.max(np.abs(np.linalg.eigvals(A))))
    dt = min(1e-3, 2.0 * math.pi / max(w, fastest) / samples_per_period)
    steps = math.ceil(horizon / dt)
    block = 512
    Phi = expm(Aa * dt)
    # Columns Φ^0 z0 … Φ^(block−1) z0, then advance whole blocks with Φ^block.
    Z = z0[:, None]
    P = Phi
    while Z.shape[1] < block:           # doubling: [Z, Φ^m Z] with m = width of Z
        Z = np.hstack((Z, P @ Z))
        P = P @ P
    Phi_block = P
    cv = C[1]
    peak = 0.0
    for _ in range(max(1, math.ceil(steps / block))):
        peak = max(peak, float(np.max(np.abs(cv @ Z[:n]))))
        Z = Phi_block @ Z
    return peak
