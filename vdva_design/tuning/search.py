"""Global maximisation of the slowest decay rate of one axis under bounds (any N).

The slowest decay rate α = −max Re(pole) is not smooth in the gains (it is
decided by whichever pole is slowest, and optima have coalescing poles). The
search therefore works on the closed-loop polynomial instead, as in the proof of
the N = 1 ceiling (:mod:`vdva_design.proofs.decay_ceiling`): write

    p(s) = Π_{i=1}^{N+1} (s² + 2 a_i s + c_i)

All roots decay at rate ≥ α iff every shifted factor has non-negative
coefficients: a_i ≥ α and c_i − 2 a_i α + α² ≥ 0 — polynomial, smooth. The
reachable set (:mod:`vdva_design.model.coefficient_map`) adds N equalities Im p(jΩ_k) = 0 and
positive gains; the bounds are β0 = M·p(0)/Q(0) ≥ β0_min, β1 = M·Σ 2a_i ≤ β1_max,
a damping floor a_i² ≥ ζ_min² c_i, the peak effort, and — when the optimum would
break it — the kept-decay rule of :mod:`vdva_design.tuning.cascade`: the loop sampled at the
controller rate decays at −ln ρ/T ≥ ``DECAY_KEPT_MIN``·α (ρ its spectral radius,
:func:`vdva_design.analysis.checks.sampled_radius`; bound ``sampled_stability``), and with a
motor lag the same for the lagged sampled loop (bound ``motor_lag``). Maximising α is then a
smooth nonlinear programme, solved by SLSQP from Sobol starts (seeded) and
heuristic ones; the best point is mapped back to gains by the exact
least-squares solve of the affine map and polished by a bounded Nelder–Mead in
log-gains on the true α.

Examples
--------
>>> from vdva_design.design import paper_design
>>> from vdva_design.model.coefficient_map import coefficient_map
>>> d = paper_design()
>>> res = maximise_decay(d, "psi", coefficient_map(d, "psi"), beta0_min=1600.0,
...                      beta1_max=15.0, starts=4)
>>> round(res.decay_rate, 3), res.binding
(1.058, ('beta0_min', 'beta1_max'))
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from vdva_design.design import Design
from vdva_design.model.coefficient_map import CoefficientMap
from vdva_design.tuning.search_problem import _Problem

__all__ = [
    "SearchResult",
    "decay_floor",
    "maximise_decay",
    "nearest_reachable",
]


@dataclass(frozen=True)
class SearchResult:
    """Outcome of :func:`maximise_decay`.

    Attributes
    ----------
    theta : ndarray
        (β0, β1, k_a,1 …) in SI units.
    decay_rate : float
        Slowest decay rate of ``theta``, 1/s.
    damping : float
        Smallest damping ratio of ``theta``.
    binding : tuple of str
        Bounds active at the optimum.
    starts, evaluations : int
        Starting points used and objective/constraint evaluations.
    """

    theta: np.ndarray
    decay_rate: float
    damping: float
    binding: tuple[str, ...]
    starts: int
    evaluations: int


def maximise_decay(design: Design, axis: str, cmap: CoefficientMap, *,
                   beta0_min: float | None = None, beta1_max: float | None = None,
                   effort_max: float | None = None, damping_min: float | None = None,
                   pole_max: float | None = None, pole_min: float | None = None,
                   lag: float | None = None, damping_weight: float = 0.0, starts: int = 16,
                   seed: int = 0) -> SearchResult:
    """Maximise (1 − w)·α/ω_ref + w·ζ_min over the gains of ``axis`` under the bounds.

    Parameters
    ----------
    design : Design
        Supplies the vehicle, the absorber frequencies and a starting point.
    axis : str
    cmap : CoefficientMap
        :func:`vdva_design.model.coefficient_map.coefficient_map` of ``design`` and ``axis``.
    beta0_min, beta1_max, effort_max, damping_min : float, optional
        Bounds (SI units; effort as :func:`vdva_design.analysis.peak_effort.peak_effort`).
    pole_max : float, optional
        Largest closed-loop pole magnitude allowed, rad/s: the time-scale separation
        of the cascade (:mod:`vdva_design.tuning.cascade`) on a position axis. Per factor
        s² + 2a s + c both roots lie in |s| ≤ R iff c ≤ R², a ≤ R and R² − 2aR + c ≥ 0.
    pole_min : float, optional
        Smallest closed-loop pole magnitude allowed, rad/s: the separation from the
        attitude side, when the motor lag slows the attitude loops (both roots of a
        factor have |s| ≥ r iff c ≥ r² and c − 2ar + r² ≥ 0); bound ``pole_floor``.
    lag : float, optional
        A motor time constant, s, the loop must tolerate: when the optimum does not,
        the search is re-solved with the kept-decay rule on the loop sampled at the
        controller rate *with* that first-order lag
        (:func:`vdva_design.analysis.sampled_lag.sampled_lag_radius`): its decay rate
        −ln ρ/T ≥ ``DECAY_KEPT_MIN``·α, bound ``motor_lag``.
    damping_weight : float
        w in [0, 1).
    starts : int
        Sobol starting points (plus heuristic ones), seeded by ``seed``.

    Returns
    -------
    SearchResult
    """
    problem = _Problem(design, axis, cmap, beta0_min, beta1_max, effort_max, damping_min,
                       damping_weight, pole_max=pole_max, pole_min=pole_min, lag=lag)
    x_best, n_starts = problem.multistart(starts, seed)
    theta = problem.theta(x_best)
    theta = problem.polish(theta)
    decay, damping = problem.summary(theta)
    return SearchResult(theta=theta, decay_rate=decay, damping=damping,
                        binding=problem.binding(theta), starts=n_starts,
                        evaluations=problem.evaluations)


def nearest_reachable(cmap: CoefficientMap, requested) -> np.ndarray:
    """Positive gains θ whose poles are nearest to ``requested`` (an unreachable set).

    Works on the factored polynomial (see the module notes): the requested poles
    are paired into factors s² + 2a*_i s + c*_i, and the reachable factors nearest
    to them (in a_i/ω, √c_i/ω) are found by SLSQP under Im p(jΩ_k) = 0, positive
    gains and a decay floor (:func:`decay_floor`) that keeps the answer away from
    the degenerate, marginally stable designs (an absorber switched off leaves
    poles at ±jΩ), starting from the request itself.

    Returns
    -------
    ndarray
        θ = (β0, β1, k_a,1 …) in SI units.
    """
    requested = np.asarray(requested, dtype=complex)
    ref = float(np.exp(np.mean(np.log(np.abs(requested)))))
    problem = _Problem(None, None, cmap, None, None, None, None, 0.0, ref=ref)
    target = problem._from_poles(requested / ref)
    a_t, c_t = target[1::2], target[2::2]
    m = problem.m

    def distance(x):
        a, c = x[1:1 + 2 * m:2], x[2:2 + 2 * m:2]
        return float(np.sum((a - a_t) ** 2) + np.sum((np.sqrt(np.maximum(c, 0)) - np.sqrt(c_t)) ** 2))

    floor = decay_floor(cmap, requested) / ref

    def ineq(x):
        a, c = x[1:1 + 2 * m:2], x[2:2 + 2 * m:2]
        b0, _a3, kappa = problem.gains_scaled(problem.poly(x))
        return np.concatenate((a - floor, c - 2 * a * floor + floor**2, [b0], kappa))

    def equality(x):
        return np.array([np.polyval(problem.poly(x), 1j * o).imag / o for o in problem.om])

    cons = [{"type": "ineq", "fun": ineq}]
    if cmap.n:
        cons.append({"type": "eq", "fun": equality})
    # Deterministic multi-start: the request itself, and the request with one of its
    # factors moved out to each absorber frequency (|p| = Ω_k, same real part), where the
    # structural constraint Im p(jΩ_k) = 0 is nearly met. The best feasible local
    # optimum wins; near-ties (1e-9 relative) go to the earlier start, so the answer
    # does not hang on which local optimum one machine's rounding reached first.
    starts = [target]
    for i in range(m):
        for o in problem.om:
            x = target.copy()
            x[2 + 2 * i] = max(o**2, x[1 + 2 * i] ** 2 * 1.0001)
            starts.append(x)
    best, best_d = None, math.inf
    for x0 in starts:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = minimize(distance, x0, method="SLSQP", constraints=cons,
                           options={"maxiter": 500, "ftol": 1e-14})
        x = res.x
        if not np.all(np.isfinite(x)) or np.min(ineq(x)) < -1e-7 or (
                cmap.n and np.max(np.abs(equality(x))) > 1e-7):
            continue
        d = distance(x)
        if d < best_d * (1 - 1e-9):
            best, best_d = x, d
    return problem.theta(target if best is None else best)


def decay_floor(cmap: CoefficientMap, requested) -> float:
    """Least decay rate (1/s) a nearest-feasible placement must keep.

    Half the requested slowest decay rate, but at most Ω_min/4 (reachable for
    every N tried; the N = 1 ceiling is Ω).
    """
    alpha = float(-np.max(np.real(requested)))
    return min(0.5 * alpha, 0.25 * min(cmap.omegas)) if cmap.n else 0.5 * alpha
