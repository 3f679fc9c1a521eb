"""The tuning methods of one axis: ``paper`` (gains as given), ``place`` (poles placed,
or the nearest feasible) and ``optimal`` (decay maximised under the bounds).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import replace

import numpy as np
from scipy.optimize import linear_sum_assignment, minimize

from vdva_design.analysis.peak_effort import peak_effort
from vdva_design.analysis.robustness import ms
from vdva_design.design import AxisLoop, Design
from vdva_design.model.coefficient_map import CoefficientMap, coefficient_map
from vdva_design.proofs.two_absorber_ceiling import decay_ceiling, two_absorber_ceiling
from vdva_design.tuning.cascade import (
    DECAY_KEPT_MIN,
    SEPARATION_MIN,
    cluster_centroids,
    keeps_decay,
    lag_bandwidth,
    pd_loop,
    sampled_decay,
)
from vdva_design.tuning.options import AxisBounds
from vdva_design.tuning.result import AxisTuning, _summary, pole_summary
from vdva_design.tuning.search import decay_floor, maximise_decay, nearest_reachable

__all__ = [
]

_EXACT = 1e-10          # relative coefficient residual below which a placement is exact


def _pd_axis(design: Design, axis: str, omega: float, bounds: AxisBounds, role: str, *,
             pole_max: float | None = None, method: str = "optimal",
             lag: float | None = None) -> AxisTuning:
    """An axis without absorbers: the double pole at −ω (:func:`vdva_design.tuning.cascade.pd_loop`).

    ω is clipped to what the bounds allow: β0 = Mω² ≥ β0_min, β1 = 2Mω ≤ β1_max; and to
    the largest bandwidth that keeps the kept-decay rule sampled at the controller rate,
    with the motor ``lag`` (s) when given (:func:`vdva_design.tuning.cascade.lag_bandwidth`).
    A β0 floor above that bandwidth wins and the axis fails (:attr:`AxisTuning.failure`).
    """
    M = design.vehicle.axis_inertia(axis)
    wanted = omega
    if bounds.beta1_max is not None:
        omega = min(omega, bounds.beta1_max / (2.0 * M))
    bounded = omega
    omega = lag_bandwidth(design, axis, omega, lag)
    clipped = omega
    if bounds.beta0_min is not None:
        omega = max(omega, math.sqrt(bounds.beta0_min / M))
    cmap = coefficient_map(design, axis)
    loop = pd_loop(M, omega)
    violated = [v for v in _violations(design, axis, loop, cmap, bounds, pole_max=pole_max,
                                       lag=lag) if v != "damping_min"]
    note = (f"no absorber: critically damped double pole at −{omega:.4g} 1/s, the cascade's "
            f"{role} bandwidth")
    if omega != wanted:
        if clipped < bounded and omega < bounded:
            by = ("the motor lag" if lag is not None and lag_bandwidth(design, axis, bounded, None)
                  > clipped * (1 + 1e-6) else "the sampled loop")
            by += f" (kept-decay rule, fraction {DECAY_KEPT_MIN:g})"
        else:
            by = "the bounds"
        note += f" ({wanted:.4g} 1/s wanted; clipped by {by})"
    failure = ""
    if violated:
        lead = (f"the {_lag_words(design, lag)} allows no {role} bandwidth above "
                f"{clipped:.4g} 1/s (kept-decay rule), β0_min = {bounds.beta0_min:.4g} forces "
                f"{omega:.4g} 1/s" if {"sampled_stability", "motor_lag"} & set(violated)
                and bounds.beta0_min is not None else None)
        failure = _failure_text(design, axis, loop, cmap, bounds, violated, pole_max=pole_max,
                                lag=lag, lead=lead)
        note += f"; FAILS {', '.join(violated)}"
    return _summary(design, axis, loop, cmap, method=method, bounds=bounds,
                    binding=tuple(violated), violated=tuple(violated), failure=failure,
                    bandwidth=wanted, note=note)


def _lag_words(design: Design, lag: float | None) -> str:
    """'motor lag 39 ms (1.3 × τ_m = 30 ms)', or 'sampled loop at 1000 Hz' without a lag."""
    if lag is None:
        return f"sampled loop at {design.controller.rate:g} Hz"
    tau_m = float(design.vehicle.motor_time_constant)
    return f"motor lag {ms(lag)} ({lag / tau_m:.3g} × τ_m = {ms(tau_m)})"


def _paper_axis(design: Design, axis: str) -> AxisTuning:
    """The gains and absorbers as the design gives them (Eq. 22 and m_a = M/2 in the presets).

    ``paper`` chooses nothing: a config's own β0, β1 and m_a are kept, so every command
    flies exactly what the config says (the paper's presets carry m_a = M/2, Section 4.1).
    """
    loop = design.axes[axis]
    M = design.vehicle.axis_inertia(axis)
    halves = all(math.isclose(a.mass, M / 2.0, rel_tol=1e-12) for a in loop.absorbers)
    note = "gains as given" + (", m_a = M/2 (Section 4.1)" if loop.absorbers and halves else "")
    return _summary(design, axis, loop, coefficient_map(design, axis), method="paper", note=note)


def _place_axis(design: Design, axis: str, request) -> AxisTuning:
    requested, spec = request
    cmap = coefficient_map(design, axis)
    target = np.real(np.poly(np.asarray(requested)))[1:]
    theta_free, resid_free = cmap.least_squares(target, lower=-np.inf)
    reachable = bool(resid_free < _EXACT and np.all(theta_free > 0))
    if reachable:
        theta, resid = theta_free, resid_free
    else:
        theta = _nearest_feasible(cmap, target, np.asarray(requested))
        resid = _coefficient_residual(cmap, theta, target)
    loop = cmap.loop_of(theta)
    achieved = cmap.poles(theta)
    pole_resid = _pole_distance(achieved, np.asarray(requested))
    what = (f"spec ω_n = {spec[0]:g} rad/s, ζ = {spec[1]:g}" if spec else "requested poles")
    if reachable:
        note = f"{what}: placed exactly (residual {resid:.1e})"
    else:
        why = ("reachable only with a non-positive gain" if resid_free < _EXACT else
               "not reachable with Ω fixed (the odd part must be β1/M·s·Π(s²+Ω²)"
               + (", i.e. a1 = Ω²·a3" if cmap.n == 1 else "") + ")")
        note = (f"{what}: {why}; nearest feasible design returned, coefficient residual "
                f"{resid:.2e}, RMS pole distance {pole_resid:.3g} 1/s")
    return _summary(design, axis, loop, cmap, method="place", residual=float(resid),
                    pole_residual=float(pole_resid), reachable=reachable,
                    requested=tuple(requested), note=note)


def _coefficient_residual(cmap: CoefficientMap, theta, target) -> float:
    W = cmap._scaling(target)
    return float(np.linalg.norm(W * (cmap.coefficients(theta) - target)) / np.linalg.norm(W * target))


def _pole_distance(achieved: np.ndarray, requested: np.ndarray) -> float:
    cost = np.abs(achieved[:, None] - requested[None, :]) ** 2
    rows, cols = linear_sum_assignment(cost)
    return float(np.sqrt(cost[rows, cols].mean()))


def _nearest_feasible(cmap: CoefficientMap, target, requested) -> np.ndarray:
    """Positive θ nearest to the request (RMS pole distance), best of a fixed set of routes.

    (a) the reachable stable factors nearest to the requested ones
    (:func:`vdva_design.tuning.search.nearest_reachable`); (b) bounded least squares on the
    coefficients, refined by Nelder–Mead on the matched pole distance, started from the
    request and from the request scaled to each absorber frequency (the same damping at
    ω = Ω_k: for N = 1 a repeated pair at |p| = Ω is always reachable). A candidate that
    keeps the decay floor (:func:`vdva_design.tuning.search.decay_floor`) is preferred to one that
    does not; among those, the smallest distance, near-ties (1e-9 relative) going to the
    earlier route, so the choice does not depend on last-bit differences between machines.
    """
    requested = np.asarray(requested, dtype=complex)
    starts = [target]
    w_geo = float(np.exp(np.mean(np.log(np.abs(requested)))))
    for w in cmap.omegas:
        starts.append(np.real(np.poly(requested * (w / w_geo)))[1:])
    candidates = [_pole_matched(cmap, start, requested) for start in starts]
    with contextlib.suppress(ValueError, np.linalg.LinAlgError):
        candidates.append(nearest_reachable(cmap, requested))
    floor = decay_floor(cmap, requested)

    best, best_key = candidates[0], (True, math.inf)
    for theta in candidates:
        if not np.all(theta > 0):
            continue
        poles = cmap.poles(theta)
        key = (bool(-np.max(poles.real) < floor * (1 - 1e-6)), _pole_distance(poles, requested))
        if key[0] < best_key[0] or (key[0] == best_key[0] and key[1] < best_key[1] * (1 - 1e-9)):
            best, best_key = theta, key
    return best


def _pole_matched(cmap: CoefficientMap, start, requested) -> np.ndarray:
    """Bounded least squares on the coefficients ``start``, then Nelder–Mead on the pole distance."""
    M = cmap.inertia
    scale = np.array([M * max(abs(start[-1]) ** (1 / len(start)), 1e-9) ** e
                      for e in (2, 1, *([2] * cmap.n))])
    theta0, _ = cmap.least_squares(start, lower=0.0)
    theta0 = np.maximum(theta0, 1e-6 * scale)
    ref = np.abs(requested).mean()

    def cost(x):
        return _pole_distance(cmap.poles(np.exp(x)), requested) / ref

    best = minimize(cost, np.log(theta0), method="Nelder-Mead",
                    options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 4000, "adaptive": True})
    return np.exp(best.x) if best.fun < cost(np.log(theta0)) else theta0


def _optimal_axis(design: Design, axis: str, bounds: AxisBounds, weight: float,
                  starts: int, seed: int, *, pole_max: float | None = None,
                  pole_min: float | None = None, lag: float | None = None,
                  method: str = "optimal") -> AxisTuning:
    """``optimal`` on one axis, its result verified against every constraint the search held
    (:func:`_violations`); a violated one is named in :attr:`AxisTuning.violated` with its
    numbers in :attr:`AxisTuning.failure` (the check's own lag limit is verified on the
    tuned vehicle, :func:`vdva_design.tuning.tune._verified`)."""
    result = _optimal_search(design, axis, bounds, weight, starts, seed, pole_max=pole_max,
                             pole_min=pole_min, lag=lag, method=method)
    cmap = coefficient_map(design, axis)
    violated = _violations(design, axis, result.loop, cmap, bounds, pole_max=pole_max,
                           pole_min=pole_min, lag=lag)
    if not violated:
        return result
    failure = _failure_text(design, axis, result.loop, cmap, bounds, violated,
                            pole_max=pole_max, pole_min=pole_min, lag=lag)
    return replace(result, binding=tuple(dict.fromkeys((*result.binding, *violated))),
                   violated=tuple(violated), failure=failure,
                   note=result.note + f"; FAILS {', '.join(violated)}")


def _optimal_search(design: Design, axis: str, bounds: AxisBounds, weight: float,
                    starts: int, seed: int, *, pole_max: float | None = None,
                    pole_min: float | None = None, lag: float | None = None,
                    method: str = "optimal") -> AxisTuning:
    cmap = coefficient_map(design, axis)
    M = cmap.inertia
    ceiling = decay_ceiling(design, axis)
    common = {"method": method, "bounds": bounds}
    limits = {"pole_max": pole_max, "pole_min": pole_min, "lag": lag}
    if cmap.n == 1:
        # The proved optimum (quadruple pole at −Ω), when the bounds admit it.
        w = cmap.omegas[0]
        theta = np.array([M * w**2, 4 * M * w, 4 * M * w**2])
        loop = cmap.loop_of(theta)
        violated = _violations(design, axis, loop, cmap, bounds, **limits)
        if not violated:
            return _summary(design, axis, loop, cmap, certified=True,
                            note=f"decay-rate ceiling Ω = {w:g} 1/s reached (quadruple pole "
                                 "at −Ω); bounds do not bind", **common)
        if pole_max is not None and w > pole_max:
            # every N = 1 loop has a pole of magnitude ≥ Ω (cascade module notes): infeasible
            return _summary(design, axis, loop, cmap, binding=("separation",), **common,
                            note=f"no design meets the time-scale separation: one absorber at "
                                 f"Ω = {w:g} rad/s puts a pole at |s| ≥ Ω, above the "
                                 f"{pole_max:.4g} rad/s the attitude loops allow (ω_att/"
                                 f"{SEPARATION_MIN:g}); lower Ω or speed up the attitude loops")
    if cmap.n == 2:
        # The proved N = 2 ceiling (ceiling2): its design when the sup is attained and
        # the bounds admit it; otherwise the search below, measured against the ceiling.
        best = two_absorber_ceiling(*cmap.omegas)
        loop = cmap.loop_of(best.theta(M))
        if not _violations(design, axis, loop, cmap, bounds, **limits):
            reached = ("reached" if best.attained else
                       f"approached to {100 * best.rel_gap:.2g} % (a supremum, not attained)")
            return _summary(design, axis, loop, cmap, certified=best.proved and best.attained,
                            **common, note=f"decay-rate ceiling {best.value:.6g} 1/s {reached} "
                                           f"({best.method}); bounds do not bind")
    found = maximise_decay(design, axis, cmap, beta0_min=bounds.beta0_min,
                           beta1_max=bounds.beta1_max, effort_max=bounds.effort_max,
                           damping_min=bounds.damping_min, **limits,
                           damping_weight=weight, starts=starts, seed=seed)
    loop = cmap.loop_of(found.theta)
    result = _summary(design, axis, loop, cmap, binding=found.binding, starts=found.starts,
                      evaluations=found.evaluations, **common)
    gap = (f", {100 * result.decay_rate / ceiling:.1f} % of the ceiling {ceiling:g} 1/s"
           if ceiling else "")
    return replace(result, note=f"global search ({found.starts} starts): decay rate "
                                f"{result.decay_rate:.4g} 1/s{gap}; binding: "
                                f"{', '.join(found.binding) or 'none'}")


def _violations(design, axis, loop: AxisLoop, cmap: CoefficientMap, b: AxisBounds, *,
                pole_max: float | None = None, pole_min: float | None = None,
                lag: float | None = None) -> list[str]:
    """The constraints ``loop`` breaks, by bound name: the bounds ``b``, the separation
    (``pole_max``, ``pole_min``, rad/s) and the kept-decay rule sampled at the controller
    rate, without (``sampled_stability``) and with the motor ``lag`` (s; ``motor_lag``):
    :func:`vdva_design.tuning.cascade.keeps_decay` against the continuous decay rate."""
    out = []
    poles = cmap.poles(cmap.theta_of(loop))
    mags = np.abs(cluster_centroids(poles))
    alpha, zeta = pole_summary(poles)
    # the search's own tolerances (search_problem._Problem.feasible), so what it accepts passes
    if pole_max is not None and np.max(mags) > pole_max * (1 + 1e-6):
        out.append("separation")
    if pole_min is not None and np.min(mags) < pole_min * (1 - 1e-6):
        out.append("pole_floor")
    if b.beta0_min is not None and loop.beta0 < b.beta0_min * (1 - 1e-12):
        out.append("beta0_min")
    if b.beta1_max is not None and loop.beta1 > b.beta1_max * (1 + 1e-12):
        out.append("beta1_max")
    if b.damping_min is not None and zeta < b.damping_min - 1e-9:
        out.append("damping_min")
    trial = design.with_axes({**design.axes, axis: loop})
    if b.effort_max is not None and peak_effort(trial, axis) > b.effort_max:
        out.append("effort_max")
    if not (alpha > 0 and keeps_decay(trial, axis, alpha)):
        out.append("sampled_stability")
    if lag is not None and not (alpha > 0 and keeps_decay(trial, axis, alpha, lag)):
        out.append("motor_lag")
    return out


def _failure_text(design, axis, loop: AxisLoop, cmap: CoefficientMap, b: AxisBounds,
                  violated, *, pole_max: float | None = None, pole_min: float | None = None,
                  lag: float | None = None, lead: str | None = None) -> str:
    """One line (no axis prefix) with the numbers of every constraint in ``violated``."""
    poles = cmap.poles(cmap.theta_of(loop))
    mags = np.abs(cluster_centroids(poles))
    alpha, zeta = pole_summary(poles)
    trial = design.with_axes({**design.axes, axis: loop})
    kept = f"less than {DECAY_KEPT_MIN:g} × its decay rate {alpha:.4g} 1/s"
    say = {
        "separation": lambda: f"largest pole {np.max(mags):.4g} rad/s above the {pole_max:.4g} "
                              f"rad/s the attitude loops allow (ω_att/{SEPARATION_MIN:g})",
        "pole_floor": lambda: f"smallest pole {np.min(mags):.4g} rad/s below the {pole_min:.4g} "
                              "rad/s the x, y absorbers need of the attitude loops",
        "beta0_min": lambda: f"β0 = {loop.beta0:.4g} below β0_min = {b.beta0_min:.4g}",
        "beta1_max": lambda: f"β1 = {loop.beta1:.4g} above β1_max = {b.beta1_max:.4g}",
        "damping_min": lambda: f"damping {zeta:.3g} below damping_min = {b.damping_min:g}",
        "effort_max": lambda: f"peak effort {peak_effort(trial, axis):.4g} above effort_max = "
                              f"{b.effort_max:.4g}",
        "sampled_stability": lambda: f"sampled at {design.controller.rate:g} Hz the loop decays "
                                     f"at {sampled_decay(trial, axis):.4g} 1/s, {kept}",
        "motor_lag": lambda: f"with the {_lag_words(design, lag)} the sampled loop decays at "
                             f"{sampled_decay(trial, axis, lag):.4g} 1/s, {kept}",
    }
    parts = [lead] if lead else []
    parts += [say[v]() for v in violated if v in say and (v != "motor_lag" or lag is not None)]
    return f"{'; '.join(parts)}; binding: {', '.join(violated)}"
