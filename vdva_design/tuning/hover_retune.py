r"""Retune φ and θ for the whole vehicle's hover loop when the per-axis designs do not hold it.

The tuners hold each axis alone (the kept-decay rule with the motor lag
``tuner_lag_factor``·τ_m, :mod:`vdva_design.tuning.cascade`). The design check also holds
the vehicle's hover loop (:func:`vdva_design.analysis.hover_lag.hover_lag_limit`: x and y
through the lagged attitude loops, Eqs. 15–16; φ and θ mixed by the yaw up to |ψ| =
:attr:`~vdva_design.analysis.thresholds.Thresholds.lag_yaw_max` under the paper's attitude
law, Eq. 13), at the share
:attr:`~vdva_design.analysis.thresholds.Thresholds.hover_lag_factor` of its limit. When the
per-axis optimum does not cover τ_m there, :func:`hover_retune` searches φ and θ again with
that loop in the constraints, one axis at a time with the other kept (two passes, φ first
and θ first; the result whose slower attitude loop decays faster is kept):

* an axis without absorbers keeps the critically damped double pole (:func:`pd_loop`, the
  fastest decay for its largest pole) and lowers its bandwidth ω: the largest ω on a
  geometric grid (ratio ``_PD_RATIO``) that holds, bisected against the next one up;
* an axis with absorbers: seeded draws of (β0, β1, m_a) log-uniform over ×/÷ ``_SPREAD``
  around its design (Ω kept), taken fastest first until one holds, then a pattern search
  on their logarithms that keeps only steps that hold and decay faster.

"Holds": stable (Re p < 0), the bounds β0_min and β1_max, the pole floor the x, y
absorbers need (:func:`attitude_pole_floor`), the kept-decay rule sampled and with the
tuner's lag, and the hover map's spectral radius below 1 at the lag τ_m/``hover_lag_factor``
at each yaw the check tries; the position axes without absorbers follow the new attitude
bandwidth (:func:`position_bandwidth`). The result is verified against the check's own limit
by :func:`vdva_design.tuning.tune._verified`; if no design holds, the per-axis optimum is kept
and fails there, naming the binding constraint. The search is deterministic (seeded).
"""

from __future__ import annotations

import math

import numpy as np

from vdva_design.analysis.hover_lag import hover_lag_limit, hover_lag_radius
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import AxisLoop, Design
from vdva_design.model.coefficient_map import coefficient_map
from vdva_design.tuning.cascade import (
    attitude_bandwidth,
    keeps_decay,
    pd_loop,
    position_bandwidth,
)
from vdva_design.tuning.options import AxisBounds

__all__ = [
    "hover_covers",
    "hover_retune",
]

#: Draws of an absorber axis spread log-uniformly over ×/÷ this factor around its design.
_SPREAD = 30.0
#: Draws per absorber axis and pass (the region that holds can be small: on the 1.5 kg test
#: vehicle 400 draws find none, 1000 do).
_DRAWS = 1000
#: At most this many draws are tried on the hover loop per axis and pass (fastest first).
_TRIES = 1000
#: Grid ratio of a PD axis's bandwidth, and its least fraction of the starting bandwidth.
_PD_RATIO, _PD_LEAST = 0.9, 1e-3
#: Pattern-search steps on the logarithms of the gains.
_STEPS = (0.3, 0.1, 0.03, 0.01, 0.003)
#: Memo of the kept-decay rule by (vehicle, controller, axis, loop, lag): the draws repeat
#: over the passes and the two pole floors.
_KEPT: dict[tuple, bool] = {}
#: Yaws tried, as fractions of ``lag_yaw_max`` (those of the check, largest first).
_YAW_FRACTIONS = (1.0, 0.75, 0.5, 0.25, 0.0)


def _required(design: Design) -> float:
    """The hover loop's lag limit the check requires, s: τ_m/``hover_lag_factor``."""
    return float(design.vehicle.motor_time_constant) / THRESHOLDS.hover_lag_factor


def hover_covers(design: Design) -> bool:
    """True iff the check's hover-loop share covers τ_m: ``hover_lag_factor``·limit > τ_m."""
    tau_m = float(design.vehicle.motor_time_constant)
    if not tau_m > 0:
        return True
    return bool(THRESHOLDS.hover_lag_factor * hover_lag_limit(design) > tau_m)   # as the check


def hover_retune(design: Design, loops: dict[str, AxisLoop], bounds: dict[str, AxisBounds], *,
                 lag: float, floor: float | None, axes=("phi", "theta"),
                 seed: int = 0) -> dict[str, AxisLoop] | None:
    """φ, θ (of ``axes``) retuned so the hover loop holds τ_m (module notes), or None.

    Parameters
    ----------
    design : Design
        The vehicle (its ``axes`` are replaced by ``loops``).
    loops : dict
        Axis → the per-axis optimum (every axis).
    bounds : dict
        Axis → :class:`AxisBounds`.
    lag : float
        The motor lag the tuner holds, s (the kept-decay rule).
    floor : float or None
        Least pole magnitude of φ, θ, rad/s (:func:`attitude_pole_floor`).
    axes : tuple of str
        The attitude axes the tuner chose (a requested placement is kept).
    seed : int

    Returns
    -------
    dict or None
        Axis → loop for every axis (position PD axes at the new ω_att) when a design holds
        and the check's own limit covers τ_m; None otherwise.
    """
    found = [r for r in (_passes(design, loops, bounds, lag, floor, order, seed)
                         for order in dict.fromkeys((tuple(axes), tuple(reversed(axes)))))
             if r is not None]
    if not found:
        return None
    # either axis first: keep the one whose slower attitude loop is faster, then ω_att
    best = max(found, key=lambda t: (min(_decay(t, a, t.axes[a]) for a in ("phi", "theta")),
                                     attitude_bandwidth({a: _poles(t, a) for a in ("phi", "theta")})))
    return dict(best.axes)


def _passes(design, loops, bounds, lag, floor, order, seed) -> Design | None:
    """Up to two passes over ``order``, each axis searched with the others kept (module
    notes); the cascaded design when it holds and the check's own limit covers τ_m."""
    current = dict(loops)
    for _ in range(2):
        changed = False
        for axis in order:
            new = _best_axis(design, current, axis, bounds[axis], lag, floor,
                             seed + ("phi", "theta").index(axis))
            if new is not None:
                current[axis], changed = new, True
        if not changed or _holds(_cascaded(design, current), None):
            break           # a second pass from the same loops would find the same
    trial = _cascaded(design, current)
    return trial if _holds(trial, None) and hover_covers(trial) else None


def _cascaded(design: Design, loops: dict[str, AxisLoop]) -> Design:
    """``design`` with ``loops``, its x, y without absorbers at the new position bandwidth."""
    trial = design.with_axes(loops)
    poles = {a: _poles(trial, a) for a in ("phi", "theta")}
    omega_pos = position_bandwidth(attitude_bandwidth(poles))
    new = dict(loops)
    for a in ("x", "y"):
        if not design.axes[a].absorbers:
            M = design.vehicle.axis_inertia(a)
            new[a] = pd_loop(M, min(omega_pos, math.sqrt(loops[a].beta0 / M)))
    return design.with_axes(new)


def _poles(design: Design, axis: str) -> np.ndarray:
    cmap = coefficient_map(design, axis)
    return cmap.poles(cmap.theta_of(design.axes[axis]))


def _holds(trial: Design, axis: str | None, *, bounds: AxisBounds | None = None,
           lag: float | None = None, floor: float | None = None) -> bool:
    """The candidate ``trial`` meets the constraints of the module notes (on ``axis`` if given)
    and its hover map is stable at the required lag at every yaw the check tries."""
    if axis is not None:
        loop, poles = trial.axes[axis], _poles(trial, axis)
        alpha = float(-np.max(poles.real))
        if not alpha > 0:
            return False
        if bounds is not None and ((bounds.beta1_max is not None and loop.beta1 > bounds.beta1_max)
                                   or (bounds.beta0_min is not None
                                       and loop.beta0 < bounds.beta0_min)):
            return False
        if floor is not None and float(np.min(np.abs(poles))) < floor * (1 - 1e-6):
            return False
        key = (repr(trial.vehicle), repr(trial.controller), axis, repr(loop), lag)
        if key not in _KEPT:             # the axis's own loop: the same for every other axis
            if len(_KEPT) > 8192:
                _KEPT.clear()
            _KEPT[key] = bool((lag is None or keeps_decay(trial, axis, alpha, lag))
                              and keeps_decay(trial, axis, alpha))
        if not _KEPT[key]:
            return False
    tau = _required(trial) * (1.0 + 1e-3)
    yaw_max = THRESHOLDS.lag_yaw_max if trial.controller.attitude_model == "paper" else 0.0
    yaws = sorted({yaw_max * f for f in _YAW_FRACTIONS}, reverse=True)
    return all(hover_lag_radius(trial, t, y) < 1.0 for y in yaws for t in (tau, 0.5 * tau))


def _decay(design: Design, axis: str, loop: AxisLoop) -> float:
    cmap = coefficient_map(design, axis)
    return float(-np.max(cmap.poles(cmap.theta_of(loop)).real))


def _best_axis(design, current, axis, bounds, lag, floor, seed) -> AxisLoop | None:
    """The fastest-decaying loop of ``axis`` found that holds, the others kept, or None."""
    def holds(loop: AxisLoop) -> bool:
        trial = _cascaded(design, {**current, axis: loop})
        return _holds(trial, axis, bounds=bounds, lag=lag, floor=floor)

    start = current[axis]
    if not start.absorbers:
        return _best_pd(design.vehicle.axis_inertia(axis), start, holds)
    rng = np.random.default_rng([seed, 7])
    size = 2 + len(start.absorbers)
    draws = [np.zeros(size)] + [rng.uniform(-1.0, 1.0, size) * math.log(_SPREAD)
                                for _ in range(_DRAWS)]
    rated = [(_decay(design, axis, _scaled(start, x)), i) for i, x in enumerate(draws)]
    rated = sorted((r for r in rated if r[0] > 0), key=lambda r: (-r[0], r[1]))
    best = None
    for _, i in rated[:_TRIES]:
        if holds(_scaled(start, draws[i])):
            best = draws[i]
            break
    if best is None:
        return None
    alpha = _decay(design, axis, _scaled(start, best))
    for step in _STEPS:                  # pattern search: keep steps that hold and decay faster
        improved = True
        while improved:
            improved = False
            for k in range(size):
                for sign in (1.0, -1.0):
                    x = best.copy()
                    x[k] += sign * step
                    a = _decay(design, axis, _scaled(start, x))
                    if a > alpha * (1 + 1e-9) and holds(_scaled(start, x)):
                        best, alpha, improved = x, a, True
    return _scaled(start, best)


def _scaled(loop: AxisLoop, x) -> AxisLoop:
    """``loop`` with β0, β1 and each m_a multiplied by e^x (Ω kept)."""
    f = np.exp(x)
    absorbers = tuple(type(a)(a.omega, a.mass * float(g)) for a, g in zip(loop.absorbers, f[2:],
                                                                          strict=True))
    return AxisLoop(beta0=loop.beta0 * float(f[0]), beta1=loop.beta1 * float(f[1]),
                    absorbers=absorbers)


def _best_pd(M: float, start: AxisLoop, holds) -> AxisLoop | None:
    """The largest bandwidth ≤ the start's whose double pole holds (grid, then bisection)."""
    w0 = math.sqrt(start.beta0 / M)
    hi, w = w0, w0 * _PD_RATIO
    while w > _PD_LEAST * w0 and not holds(pd_loop(M, w)):
        hi, w = w, w * _PD_RATIO
    if not w > _PD_LEAST * w0:
        return None
    for _ in range(10):
        mid = math.sqrt(w * hi)
        w, hi = (mid, hi) if holds(pd_loop(M, mid)) else (w, mid)
    return pd_loop(M, w)
