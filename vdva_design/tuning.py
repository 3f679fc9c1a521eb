"""Select β0, β1 and the absorbers of every axis: the ``paper``, ``place`` and ``optimal`` methods.

Each absorber's frequency stays at its disturbance frequency Ω_k (Eq. 6); the
free parameters of an axis are θ = (β0, β1, k_a,1 … k_a,N) with m_a,k = k_a,k/Ω_k².
The closed-loop polynomial is affine in θ (:mod:`vdva_design.reachable`), so

``paper``
    The gains and absorbers as the config gives them: Eq. 22's β0 = ω_n², β1 = 2ζω_n
    (raw, not scaled by M) and, in the paper's presets, m_a = M/2 (m/2 on x, y, z; J/2
    on φ, θ, ψ), k_a = m_a Ω².
``place``
    Poles (or a spec ω_n, ζ) → θ by linear least squares on the coefficients. The
    reachable set is the affine subspace whose odd part is a multiple of s·Q(s)
    (N = 1: a1 = Ω² a3), with positive gains; a request in it is placed exactly,
    otherwise the nearest feasible design is returned with its residual.
``optimal``
    Maximise the slowest decay rate (optionally mixed with the smallest damping
    ratio) under bounds: a floor on β0 (static stiffness), a ceiling on β1, on the
    peak effort in the disturbed hover (:mod:`vdva_design.effort`), a damping floor.
    For N = 1 the proved ceiling α ≤ Ω (:mod:`vdva_design.ceiling`) is reached by
    the quadruple pole at −Ω whenever the bounds admit it; otherwise, and for every
    N ≠ 1, a seeded multi-start search runs (:mod:`vdva_design.search`: SLSQP on the
    factored polynomial from Sobol starts, then a Nelder–Mead polish).

Options and the ``[tuning]`` table are validated in :mod:`vdva_design.tuning_config`.
Default bounds (:func:`default_bounds`): no β0 floor (β0 > 0), β1 ≤ M·ω_s/10 with
ω_s = 2π·rate (the loop's high-frequency gain β1/M a decade below the sampling
frequency), no effort ceiling, no damping floor. On the paper's vehicle at 1 kHz
they do not bind, and every axis gets the quadruple pole at −Ω. What that costs,
paper → optimal: peak |v| in the disturbed hover (linear estimate,
:mod:`vdva_design.effort`) x, y 1.78 → 1.07 N, z 1.38 → 1.11 N, φ 0.332 → 0.325 N·m,
θ 0.330 → 0.334 N·m, ψ 1.009 → 1.074 N·m; static stiffness β0 rises on x, y, z only
at Ω ≥ ω_n (z: 100 → 392 N/m) and falls on the angle axes (φ 900 → 124.5, θ 2500 →
79.7, ψ 1600 → 22.3 N·m/rad); the ≥ 20 dB band narrows (x: 0.88 → 0.50 rad/s).
Give ``beta0_min`` to keep the paper's stiffness; the decay rate then falls below
the ceiling: with β0 ≥ the paper's on every axis, x, y 4.26, z 20 (not binding),
φ 11.3, θ 2.52, ψ 1.10 1/s, and every check passes. Raising ``beta1_max`` above the
default buys decay until the loop sampled at the controller rate nears instability,
which the search then holds at spectral radius 0.999 (ψ with β1 ≤ 100: 3.49 1/s at
β1 = 49.5, bound ``sampled_stability``; without that constraint 7.06 1/s, unstable
when sampled at 1 kHz).

Examples
--------
>>> from vdva_design.config import paper_design
>>> res = tune(paper_design(), "optimal")
>>> round(res.axes["x"].decay_rate, 2), res.axes["x"].certified   # a quadruple pole: ±1e-4
(5.0, True)
>>> res.design.axes["x"].beta1 == 4 * 0.98 * 5.0
True
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import linear_sum_assignment, minimize

from .cascade import (
    SEPARATION_MIN,
    attitude_bandwidth,
    cluster_centroids,
    default_attitude_bandwidth,
    pd_loop,
    position_bandwidth,
    position_pole_max,
)
from .ceiling2 import decay_ceiling, two_absorber_ceiling
from .checks import sampled_radius
from .config import ANGLE_AXES, AXES, POSITION_AXES, AxisLoop, Design, validate_design
from .effort import peak_effort
from .reachable import CoefficientMap, coefficient_map
from .search import decay_floor, maximise_decay, nearest_reachable
from .thresholds import THRESHOLDS
from .tuning_config import (
    METHODS,
    AxisBounds,
    default_bounds,
    spec_poles,
    tuning_options,
    validate_options,
    validate_requests,
)

__all__ = [
    "METHODS",
    "AxisBounds",
    "AxisTuning",
    "TuningResult",
    "default_bounds",
    "pole_summary",
    "spec_poles",
    "tune",
    "tuning_options",
]

_EXACT = 1e-10          # relative coefficient residual below which a placement is exact


@dataclass(frozen=True)
class AxisTuning:
    """What tuning did on one axis.

    Attributes
    ----------
    axis, method : str
    loop : AxisLoop
        The gains and absorbers chosen.
    poles : ndarray of complex
        Closed-loop poles, 1/s.
    decay_rate : float
        −max Re(pole), 1/s.
    damping : float
        Smallest damping ratio −Re/|p|.
    ceiling : float or None
        Proved ceiling on the decay rate (Ω for N = 1), 1/s.
    residual : float
        Relative coefficient residual ‖W(c − d)‖/‖W d‖ of ``place`` (0 otherwise).
    pole_residual : float or None
        ``place``: RMS distance (1/s) between requested and achieved poles, matched.
    reachable : bool or None
        ``place``: whether the request is in the reachable set.
    requested : tuple of complex or None
        ``place``: the poles asked for.
    bounds : AxisBounds
        ``optimal``: the bounds used.
    binding : tuple of str
        ``optimal``: the bounds active at the optimum.
    certified : bool
        ``optimal``: the optimum is proved (the N = 1 ceiling is reached).
    effort : float
        Peak |v| in the disturbed hover (N or N·m), linear estimate.
    starts, evaluations : int
        ``optimal`` search effort (0 when the ceiling design was feasible).
    note : str
        One line for the user.
    """

    axis: str
    method: str
    loop: AxisLoop
    poles: np.ndarray
    decay_rate: float
    damping: float
    ceiling: float | None
    effort: float
    residual: float = 0.0
    pole_residual: float | None = None
    reachable: bool | None = None
    requested: tuple | None = None
    bounds: AxisBounds = field(default_factory=AxisBounds)
    binding: tuple[str, ...] = ()
    certified: bool = False
    starts: int = 0
    evaluations: int = 0
    note: str = ""


@dataclass(frozen=True)
class TuningResult:
    """Result of :func:`tune`: the tuned design and what was done per axis."""

    design: Design
    method: str
    axes: dict[str, AxisTuning]

    @property
    def residuals(self) -> dict[str, float]:
        """Relative coefficient residual per axis (non-zero only for unreachable placements)."""
        return {a: t.residual for a, t in self.axes.items()}

    @property
    def bounds(self) -> dict[str, AxisBounds]:
        """Bounds used per axis."""
        return {a: t.bounds for a, t in self.axes.items()}

    def notes(self) -> list[str]:
        """One line per axis, prefixed by the axis name."""
        return [f"{a}: {t.note}" for a, t in self.axes.items() if t.note]


# --------------------------------------------------------------------------- public

def pole_summary(poles) -> tuple[float, float]:
    """(decay rate −max Re p in 1/s, smallest damping ratio −Re p/|p|) of ``poles``."""
    poles = np.asarray(poles, dtype=complex)
    mags = np.abs(poles)
    zeta = np.where(mags > 0, -poles.real / np.where(mags > 0, mags, 1.0), -1.0)
    return float(-np.max(poles.real)), float(np.min(zeta))


def tune(design: Design, method: str | None = None, *, bounds: Mapping | None = None,
         poles: Mapping | None = None, spec: Mapping | None = None,
         damping_weight: float = 0.0, starts: int = 16, seed: int = 0) -> TuningResult:
    """Tune every axis of ``design`` by ``method`` (default: ``design.tuning``).

    Parameters
    ----------
    design : Design
        Vehicle, absorber frequencies Ω_k (kept) and starting gains.
    method : {"paper", "place", "optimal"}
    bounds : mapping, optional
        ``optimal``: bound name → value for every axis and/or axis name → mapping
        of bounds (see :class:`AxisBounds`); merged over :func:`default_bounds`.
    poles : mapping, optional
        ``place``: axis → 2N + 2 poles (complex, conjugate-closed, Re < 0), 1/s.
    spec : mapping, optional
        ``place``: axis → (ω_n rad/s, ζ[, separation]); see :func:`spec_poles`.
        Axes with neither get (Ω_1, 1) — for N = 1 the quadruple pole at −Ω.
    damping_weight : float
        ``optimal``: w in [0, 1); objective (1 − w)·α/α_ref + w·ζ_min.
    starts : int
        ``optimal``: Sobol starting points of the global search (seeded by ``seed``).
    seed : int

    Returns
    -------
    TuningResult

    Raises
    ------
    ConfigError
        Unknown method, non-positive bound, a right-half-plane or super-Nyquist
        pole or spec, a pole count that is not 2N + 2.
    """
    method = design.tuning if method is None else method
    validate_design(design)
    axis_bounds, weight, starts, seed = validate_options(design, method, bounds,
                                                          damping_weight, starts, seed)
    requests = validate_requests(design, poles or {}, spec or {}) if method == "place" else {}
    if method == "paper":
        results = {axis: _paper_axis(design, axis) for axis in AXES}
    elif method == "place":
        given = set(poles or {}) | set(spec or {})
        results = _place_vehicle(design, requests, given, axis_bounds)
    else:
        results = _optimal_vehicle(design, axis_bounds, weight, starts, seed)
    results = {a: results[a] for a in AXES}
    tuned = design.with_axes({a: r.loop for a, r in results.items()}, tuning=method)
    return TuningResult(design=validate_design(tuned), method=method, axes=results)


# --------------------------------------------------------------------------- the vehicle

def _optimal_vehicle(design: Design, bounds: Mapping[str, AxisBounds], weight: float,
                     starts: int, seed: int) -> dict[str, AxisTuning]:
    """``optimal`` in the cascade's order (:mod:`vdva_design.cascade`)."""
    n = {a: len(design.axes[a].absorbers) for a in AXES}
    out: dict[str, AxisTuning] = {}

    def optimal(axis, pole_max=None):
        return _optimal_axis(design, axis, bounds[axis], weight, starts, seed, pole_max=pole_max)

    for axis in ("phi", "theta", "psi", "z"):            # 1. loops with absorbers, inner first
        if n[axis]:
            out[axis] = optimal(axis)
    omega_att = attitude_bandwidth({a: out[a].poles for a in ("phi", "theta") if a in out})
    if omega_att is None:                                # 2. no attitude absorber: set from x, y
        for axis in ("x", "y"):
            if n[axis]:
                out[axis] = optimal(axis)
        tuned = [float(np.max(np.abs(cluster_centroids(out[a].poles)))) for a in ("x", "y") if a in out]
        omega_att = default_attitude_bandwidth(design.controller.rate, max(tuned, default=None))
    for axis in ANGLE_AXES:                              # 4. PD attitude axes at ω_att
        if not n[axis]:
            out[axis] = _pd_axis(design, axis, omega_att, bounds[axis], "attitude")
    omega_att = attitude_bandwidth({a: out[a].poles for a in ("phi", "theta")})
    pole_max = position_pole_max(omega_att)
    for axis in ("x", "y"):                              # 3. position loops inside the cascade
        if n[axis] and axis not in out:
            out[axis] = optimal(axis, pole_max=pole_max)
    for axis in POSITION_AXES:                           # 4. PD position axes at ω_pos
        if not n[axis]:
            out[axis] = _pd_axis(design, axis, position_bandwidth(omega_att), bounds[axis],
                                 "position", pole_max=pole_max if axis != "z" else None)
    return out


def _place_vehicle(design: Design, requests, given: set[str],
                   bounds: Mapping[str, AxisBounds]) -> dict[str, AxisTuning]:
    """``place``: the requested axes as asked; unspecified PD axes inside the cascade."""
    out = {a: _place_axis(design, a, requests[a]) for a in AXES
           if a in given or design.axes[a].absorbers}
    omega_att = attitude_bandwidth({a: out[a].poles for a in ("phi", "theta") if a in out})
    if omega_att is None:
        tuned = [float(np.max(np.abs(cluster_centroids(out[a].poles)))) for a in ("x", "y") if a in out]
        omega_att = default_attitude_bandwidth(design.controller.rate, max(tuned, default=None))
    for axis in ANGLE_AXES:
        if axis not in out:
            out[axis] = _pd_axis(design, axis, omega_att, bounds[axis], "attitude",
                                 method="place")
    omega_att = attitude_bandwidth({a: out[a].poles for a in ("phi", "theta")})
    for axis in POSITION_AXES:
        if axis not in out:
            out[axis] = _pd_axis(design, axis, position_bandwidth(omega_att), bounds[axis],
                                 "position", method="place")
    return out


def _pd_axis(design: Design, axis: str, omega: float, bounds: AxisBounds, role: str, *,
             pole_max: float | None = None, method: str = "optimal") -> AxisTuning:
    """An axis without absorbers: the double pole at −ω (:func:`vdva_design.cascade.pd_loop`).

    ω is clipped to what the bounds allow: β0 = Mω² ≥ β0_min, β1 = 2Mω ≤ β1_max.
    """
    M = design.vehicle.axis_inertia(axis)
    wanted = omega
    if bounds.beta1_max is not None:
        omega = min(omega, bounds.beta1_max / (2.0 * M))
    if bounds.beta0_min is not None:
        omega = max(omega, math.sqrt(bounds.beta0_min / M))
    cmap = coefficient_map(design, axis)
    loop = pd_loop(M, omega)
    violated = [v for v in _violations(design, axis, loop, cmap, bounds, pole_max=pole_max)
                if v != "damping_min"]
    note = (f"no absorber: critically damped double pole at −{omega:.4g} 1/s, the cascade's "
            f"{role} bandwidth")
    if omega != wanted:
        note += f" ({wanted:.4g} 1/s wanted; clipped by the bounds)"
    if violated:
        note += f"; FAILS {', '.join(violated)}"
    return _summary(design, axis, loop, cmap, method=method, bounds=bounds,
                    binding=tuple(violated), note=note)


# --------------------------------------------------------------------------- methods

def _summary(design: Design, axis: str, loop: AxisLoop, cmap: CoefficientMap, **fields):
    poles = _sorted(cmap.poles(cmap.theta_of(loop)))
    decay, damping = pole_summary(poles)
    trial = design.with_axes({**design.axes, axis: loop})
    return AxisTuning(axis=axis, loop=loop, poles=poles, decay_rate=decay, damping=damping,
                      ceiling=decay_ceiling(design, axis), effort=peak_effort(trial, axis),
                      **fields)


def _sorted(poles) -> np.ndarray:
    poles = np.asarray(poles, dtype=complex)
    return poles[np.lexsort((poles.imag, poles.real))]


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
    (:func:`vdva_design.search.nearest_reachable`); (b) bounded least squares on the
    coefficients, refined by Nelder–Mead on the matched pole distance, started from the
    request and from the request scaled to each absorber frequency (the same damping at
    ω = Ω_k: for N = 1 a repeated pair at |p| = Ω is always reachable). A candidate that
    keeps the decay floor (:func:`vdva_design.search.decay_floor`) is preferred to one that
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
                  starts: int, seed: int, *, pole_max: float | None = None) -> AxisTuning:
    cmap = coefficient_map(design, axis)
    M = cmap.inertia
    ceiling = decay_ceiling(design, axis)
    common = {"method": "optimal", "bounds": bounds}
    if cmap.n == 1:
        # The proved optimum (quadruple pole at −Ω), when the bounds admit it.
        w = cmap.omegas[0]
        theta = np.array([M * w**2, 4 * M * w, 4 * M * w**2])
        loop = cmap.loop_of(theta)
        violated = _violations(design, axis, loop, cmap, bounds, pole_max=pole_max)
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
        if not _violations(design, axis, loop, cmap, bounds, pole_max=pole_max):
            reached = ("reached" if best.attained else
                       f"approached to {100 * best.rel_gap:.2g} % (a supremum, not attained)")
            return _summary(design, axis, loop, cmap, certified=best.proved and best.attained,
                            **common, note=f"decay-rate ceiling {best.value:.6g} 1/s {reached} "
                                           f"({best.method}); bounds do not bind")
    found = maximise_decay(design, axis, cmap, beta0_min=bounds.beta0_min,
                           beta1_max=bounds.beta1_max, effort_max=bounds.effort_max,
                           damping_min=bounds.damping_min, pole_max=pole_max,
                           damping_weight=weight, starts=starts, seed=seed)
    loop = cmap.loop_of(found.theta)
    binding = found.binding
    n_starts = found.starts
    result = _summary(design, axis, loop, cmap, binding=binding, starts=n_starts,
                      evaluations=found.evaluations, **common)
    gap = (f", {100 * result.decay_rate / ceiling:.1f} % of the ceiling {ceiling:g} 1/s"
           if ceiling else "")
    note = (f"global search ({n_starts} starts): decay rate {result.decay_rate:.4g} 1/s{gap}; "
            f"binding: {', '.join(binding) or 'none'}")
    radius = sampled_radius(design.with_axes({**design.axes, axis: loop}), axis)
    if not radius < 1.0:
        note += (f"; WARNING: no design found that is stable when sampled at "
                 f"{design.controller.rate:g} Hz (spectral radius {radius:.4g}): raise the "
                 "controller rate")
    if pole_max is not None and np.max(np.abs(result.poles)) > pole_max * (1 + 1e-6):
        note += (f"; no design found inside the time-scale separation (largest pole "
                 f"{np.max(np.abs(result.poles)):.4g} rad/s > {pole_max:.4g} rad/s = "
                 f"ω_att/{SEPARATION_MIN:g})")
        result = replace(result, binding=tuple(dict.fromkeys((*result.binding, "separation"))))
    return replace(result, note=note)


def _violations(design, axis, loop: AxisLoop, cmap: CoefficientMap, b: AxisBounds, *,
                pole_max: float | None = None) -> list[str]:
    out = []
    if pole_max is not None and np.max(np.abs(cluster_centroids(cmap.poles(cmap.theta_of(loop))))) > \
            pole_max * (1 + 1e-9):
        out.append("separation")
    if b.beta0_min is not None and loop.beta0 < b.beta0_min * (1 - 1e-12):
        out.append("beta0_min")
    if b.beta1_max is not None and loop.beta1 > b.beta1_max * (1 + 1e-12):
        out.append("beta1_max")
    if b.damping_min is not None and pole_summary(cmap.poles(cmap.theta_of(loop)))[1] < \
            b.damping_min - 1e-9:
        out.append("damping_min")
    trial = design.with_axes({**design.axes, axis: loop})
    if b.effort_max is not None and peak_effort(trial, axis) > b.effort_max:
        out.append("effort_max")
    if sampled_radius(trial, axis) > THRESHOLDS.tuner_radius_max:
        out.append("sampled_stability")
    return out
