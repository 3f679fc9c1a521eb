"""Select β0, β1 and the absorbers of every axis: the ``paper``, ``place`` and ``optimal`` methods.

Each absorber's frequency stays at its disturbance frequency Ω_k (Eq. 6); the
free parameters of an axis are θ = (β0, β1, k_a,1 … k_a,N) with m_a,k = k_a,k/Ω_k².
The closed-loop polynomial is affine in θ (:mod:`vdva_design.model.coefficient_map`), so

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
    peak effort in the disturbed hover (:mod:`vdva_design.analysis.peak_effort`), a damping floor.
    For N = 1 the proved ceiling α ≤ Ω (:mod:`vdva_design.proofs.decay_ceiling`) is reached by
    the quadruple pole at −Ω whenever the bounds admit it; otherwise, and for every
    N ≠ 1, a seeded multi-start search runs (:mod:`vdva_design.tuning.search`: SLSQP on the
    factored polynomial from Sobol starts, then a Nelder–Mead polish).

Options and the ``[tuning]`` table are validated in :mod:`vdva_design.tuning.options`.
Default bounds (:func:`default_bounds`): no β0 floor (β0 > 0), β1 ≤ M·ω_s/10 with
ω_s = 2π·rate (the loop's high-frequency gain β1/M a decade below the sampling
frequency), no effort ceiling, no damping floor. On the paper's vehicle at 1 kHz
they do not bind, and every axis gets the quadruple pole at −Ω. What that costs,
paper → optimal: peak |v| in the disturbed hover (linear estimate,
:mod:`vdva_design.analysis.peak_effort`) x, y 1.78 → 1.07 N, z 1.38 → 1.11 N, φ 0.332 → 0.325 N·m,
θ 0.330 → 0.334 N·m, ψ 1.009 → 1.074 N·m; static stiffness β0 rises on x, y, z only
at Ω ≥ ω_n (z: 100 → 392 N/m) and falls on the angle axes (φ 900 → 124.5, θ 2500 →
79.7, ψ 1600 → 22.3 N·m/rad); the ≥ 20 dB band narrows (x: 0.88 → 0.50 rad/s).
Give ``beta0_min`` to keep the paper's stiffness; the decay rate then falls below
the ceiling: with β0 ≥ the paper's on every axis, x, y 4.26, z 20 (not binding),
φ 11.3, θ 2.52, ψ 1.10 1/s, and every check passes. Raising ``beta1_max`` above the
default buys decay until the loop sampled at the controller rate loses it: the search
holds the kept-decay rule of :mod:`vdva_design.tuning.cascade` (sampled, the loop decays
at least at ``DECAY_KEPT_MIN`` = 1/4 of its continuous decay rate α; ψ with β1 ≤ 100:
3.49 1/s at β1 = 49.5, the sampled loop at 0.873 1/s, bound ``sampled_stability``;
without that constraint 7.06 1/s, unstable when sampled at 1 kHz). With a motor lag the
same rule holds for the lagged sampled loop (bound ``motor_lag``), and when the per-axis
designs leave the whole vehicle's hover loop (:mod:`vdva_design.analysis.hover_lag`: x, y
through φ, θ, the yaw mixing φ and θ under the paper's attitude law) unstable at the lag the
design check requires, φ and θ are searched again with that loop a constraint
(:mod:`vdva_design.tuning.hover_retune`; ``hover_lag`` among the binding bounds), the
position axes without absorbers following the new attitude bandwidth.

A tuned axis that breaks a constraint the tuner holds says so: its
:attr:`~vdva_design.tuning.result.AxisTuning.violated` names the constraints and
:meth:`~vdva_design.tuning.result.TuningResult.failures` gives one line per such axis
with the numbers; the note ends "FAILS …".

Examples
--------
>>> from vdva_design.design import paper_design
>>> res = tune(paper_design(), "optimal")
>>> round(res.axes["x"].decay_rate, 2), res.axes["x"].certified   # a quadruple pole: ±1e-4
(5.0, True)
>>> res.design.axes["x"].beta1 == 4 * 0.98 * 5.0
True
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from vdva_design.analysis.robustness import MODEL, axis_robustness, ms
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import ANGLE_AXES, AXES, POSITION_AXES, AxisLoop, Design
from vdva_design.model.coefficient_map import coefficient_map
from vdva_design.tuning.axis_methods import (
    _optimal_axis,
    _paper_axis,
    _pd_axis,
    _place_axis,
    _violations,
)
from vdva_design.tuning.cascade import (
    LAG_FLOOR_MARGIN,
    attitude_bandwidth,
    attitude_pole_floor,
    cluster_centroids,
    default_attitude_bandwidth,
    keeps_decay,
    motor_lag,
    position_bandwidth,
    position_pole_max,
)
from vdva_design.tuning.hover_retune import hover_covers, hover_retune
from vdva_design.tuning.options import AxisBounds, validate_options, validate_requests
from vdva_design.tuning.result import AxisTuning, TuningResult, _summary
from vdva_design.validation import validate_design

__all__ = [
    "tune",
]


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
    lag = motor_lag(design)
    given = set(poles or {}) | set(spec or {})
    if method == "paper":
        results = {axis: _paper_axis(design, axis) for axis in AXES}
    elif method == "place":
        results = _place_vehicle(design, requests, given, axis_bounds, lag, weight, starts, seed)
    else:
        results = _optimal_vehicle(design, axis_bounds, weight, starts, seed, lag)
    results = {a: results[a] for a in AXES}
    if lag is not None and method != "paper":
        results = _hover_vehicle(design, results, axis_bounds, lag, given, method, seed)
    tuned = validate_design(design.with_axes(
        {a: _keep_sources(design.axes[a], r.loop) for a, r in results.items()}, tuning=method))
    chosen = () if method == "paper" else [a for a in AXES if method != "place" or a not in given]
    return TuningResult(design=tuned, method=method, axes=_verified(tuned, results, chosen))


def _verified(design: Design, results: dict[str, AxisTuning],
              chosen) -> dict[str, AxisTuning]:
    """``results`` with each ``chosen`` axis checked on the tuned vehicle against τ_m itself.

    The tuners hold each axis alone (the kept-decay rule at ``tuner_lag_factor``·τ_m) and
    search φ, θ again against the whole vehicle's hover loop (:func:`_hover_vehicle`); the
    design check's limit (:meth:`vdva_design.analysis.robustness.AxisRobustness.covers`) is
    verified here all the same. An axis it fails gets ``motor_lag`` in
    :attr:`AxisTuning.violated` and the numbers in its failure line and note, so
    :meth:`TuningResult.failures` never calls a design passing that the check fails on τ_m.
    """
    tau_m = float(design.vehicle.motor_time_constant)
    if not tau_m > 0:
        return results
    out = dict(results)
    for axis in chosen:
        rob = axis_robustness(design, axis, motor_time_constant=tau_m)   # as the check
        if rob.covers(tau_m):
            continue
        alone = min(rob.tau_max, rob.tau_max_sampled)
        if alone > tau_m:                # the axis alone tolerates τ_m, the vehicle does not
            why = (f"unstable with the motor time constant τ_m = {ms(tau_m)}: the check allows "
                   f"up to {ms(rob.tau_limit)} by the vehicle's hover loop, the axis alone "
                   f"{ms(alone)} ({MODEL}); the tuner's search of φ and θ against the hover "
                   "loop found no design that holds it" + _floor_words(design, axis)
                   + ("; with controller.attitude_model = \"rigid-body\" the yaw does not mix "
                      "φ and θ" if design.controller.attitude_model == "paper" else ""))
        else:
            why = (f"no design found that tolerates the motor time constant τ_m = {ms(tau_m)} "
                   f"(this one: up to {ms(rob.tau_limit)}, PD baseline {ms(rob.tau_limit_pd)}): "
                   "lower Ω or use faster motors")
        out[axis] = _fails(results[axis], "motor_lag", why)
    return out


def _floor_words(design: Design, axis: str) -> str:
    """' while keeping φ, θ's poles above …' when the x, y absorbers hold them up (the
    separation's own floor, which the hover retune tries last)."""
    floor = attitude_pole_floor(design)
    if floor is None or axis not in ("phi", "theta"):
        return ""
    return (f" while keeping φ, θ's poles above the {floor / LAG_FLOOR_MARGIN:.4g} rad/s the "
            "x, y absorbers need (s_min × their Ω, the time-scale separation): lower their Ω "
            "or use faster motors")


def _hover_vehicle(design: Design, results: dict[str, AxisTuning], bounds, lag: float,
                   given: set[str], method: str, seed: int) -> dict[str, AxisTuning]:
    """``results`` with φ, θ retuned for the vehicle's hover loop when it does not cover τ_m
    (:func:`vdva_design.tuning.hover_retune.hover_retune`), the position PD axes following the
    new attitude bandwidth; unchanged when it covers τ_m or no design found holds it."""
    loops = {a: results[a].loop for a in AXES}
    if hover_covers(design.with_axes(loops)):
        return results
    axes = tuple(a for a in ("phi", "theta") if a not in given)
    tuner_floor = attitude_pole_floor(design)
    # the tuner's floor, else the separation's own (the x, y absorbers' poles at ω_att/s_min)
    floors = (None,) if tuner_floor is None else (tuner_floor, tuner_floor / LAG_FLOOR_MARGIN)
    for floor in floors:
        new = hover_retune(design, loops, dict(bounds), lag=lag, floor=floor, axes=axes,
                           seed=seed)
        if new is not None:
            break
    if new is None:
        return results
    out = dict(results)
    why = (f"retuned for the vehicle's hover loop (x, y through φ, θ, the yaw mixing them): "
           f"stable at τ_m/{THRESHOLDS.hover_lag_factor:g}")
    if floor is not None and floor < tuner_floor:
        why += (f", the pole floor lowered to the separation's own {floor:.4g} rad/s "
                f"(s_min × the x, y absorbers' Ω)")
    for axis in axes:
        loop = new[axis]
        if loop == loops[axis]:
            continue
        if not loop.absorbers:
            M = design.vehicle.axis_inertia(axis)
            t = _pd_axis(design, axis, (loop.beta0 / M) ** 0.5, bounds[axis], "attitude",
                         method=method, lag=lag)
            out[axis] = replace(t, note=f"{t.note}; {why}",
                                binding=tuple(dict.fromkeys((*t.binding, "motor_lag", "hover_lag"))))
            continue
        cmap = coefficient_map(design, axis)
        violated = _violations(design, axis, loop, cmap, bounds[axis],
                               pole_min=floor, lag=lag)
        t = _summary(design, axis, loop, cmap, method=method, bounds=bounds[axis],
                     binding=tuple(dict.fromkeys(("motor_lag", "hover_lag", *violated))),
                     violated=tuple(violated))
        out[axis] = replace(t, note=f"{why}: decay rate {t.decay_rate:.4g} 1/s (the axis alone: "
                                    f"{results[axis].decay_rate:.4g} 1/s)")
    omega_att = attitude_bandwidth({a: out[a].poles for a in ("phi", "theta")})
    for axis in ("x", "y"):
        if not design.axes[axis].absorbers and axis not in given:
            out[axis] = _pd_axis(design, axis, position_bandwidth(omega_att), bounds[axis],
                                 "position", pole_max=position_pole_max(omega_att),
                                 method=method, lag=lag)
    return out


def _fails(t: AxisTuning, name: str, why: str) -> AxisTuning:
    """``t`` with the constraint ``name`` broken for the reason ``why`` (failure line, note)."""
    violated = tuple(dict.fromkeys((*t.violated, name)))
    said = t.failure.rsplit("; binding: ", 1)[0] if t.failure else ""
    note = t.note.rsplit("; FAILS ", 1)[0] if t.violated else t.note
    return replace(t, violated=violated, binding=tuple(dict.fromkeys((*t.binding, name))),
                   failure=f"{said + '; ' if said else ''}{why}; binding: {', '.join(violated)}",
                   note=f"{note}; {why}; FAILS {', '.join(violated)}")


def _keep_sources(given: AxisLoop, tuned: AxisLoop) -> AxisLoop:
    """``tuned`` with each absorber's frequency source (and range, stiffness law) of ``given``:
    the tuners choose β0, β1 and m_a at the nominal Ω, the frequency source is the design's."""
    absorbers = tuple(replace(old, omega=new.omega, mass=new.mass)
                      for old, new in zip(given.absorbers, tuned.absorbers, strict=True))
    return replace(tuned, absorbers=absorbers)


# --------------------------------------------------------------------------- the vehicle

def _optimal_vehicle(design: Design, bounds: Mapping[str, AxisBounds], weight: float,
                     starts: int, seed: int, lag: float | None,
                     att_lag: Mapping[str, float] | None = None) -> dict[str, AxisTuning]:
    """``optimal`` in the cascade's order (:mod:`vdva_design.tuning.cascade`); ``att_lag``
    (axis → s) the lag φ and θ are tuned for instead of ``lag`` (the hover loop's retune)."""
    n = {a: len(design.axes[a].absorbers) for a in AXES}
    out: dict[str, AxisTuning] = {}
    floor = attitude_pole_floor(design) if lag is not None else None

    def lag_of(axis):
        return (att_lag or {}).get(axis, lag)

    def optimal(axis, pole_max=None, pole_min=None):
        return _optimal_axis(design, axis, bounds[axis], weight, starts, seed, pole_max=pole_max,
                             pole_min=pole_min, lag=lag_of(axis))

    for axis in ("phi", "theta", "psi", "z"):            # 1. loops with absorbers, inner first
        if n[axis]:
            out[axis] = optimal(axis, pole_min=floor if axis in ("phi", "theta") else None)
    omega_att = attitude_bandwidth({a: out[a].poles for a in ("phi", "theta") if a in out})
    if omega_att is None:                                # 2. no attitude absorber: set from x, y
        for axis in ("x", "y"):
            if n[axis]:
                out[axis] = optimal(axis)
        tuned = [float(np.max(np.abs(cluster_centroids(out[a].poles)))) for a in ("x", "y") if a in out]
        omega_att = default_attitude_bandwidth(design.controller.rate, max(tuned, default=None))
    for axis in ANGLE_AXES:                              # 4. PD attitude axes at ω_att
        if not n[axis]:
            out[axis] = _pd_axis(design, axis, omega_att, bounds[axis], "attitude",
                                 lag=lag_of(axis))
    omega_att = attitude_bandwidth({a: out[a].poles for a in ("phi", "theta")})
    pole_max = position_pole_max(omega_att)
    for axis in ("x", "y"):                              # 3. position loops inside the cascade
        if n[axis] and axis not in out:
            out[axis] = optimal(axis, pole_max=pole_max)
    for axis in POSITION_AXES:                           # 4. PD position axes at ω_pos
        if not n[axis]:
            out[axis] = _pd_axis(design, axis, position_bandwidth(omega_att), bounds[axis],
                                 "position", pole_max=pole_max if axis != "z" else None, lag=lag)
    return out


def _place_vehicle(design: Design, requests, given: set[str], bounds: Mapping[str, AxisBounds],
                   lag: float | None, weight: float, starts: int,
                   seed: int) -> dict[str, AxisTuning]:
    """``place``: the requested axes as asked; unspecified PD axes inside the cascade.

    With a motor lag, an axis with absorbers but no request whose default placement
    (the (Ω_1, 1) spec) does not tolerate it gets the lag-constrained ``optimal`` design
    instead; a requested placement is kept, and fails the check if it does not tolerate it.
    """
    out = {a: _place_axis(design, a, requests[a]) for a in AXES
           if a in given or design.axes[a].absorbers}
    floor = attitude_pole_floor(design) if lag is not None else None
    for a in list(out):
        if lag is None or a in given:
            continue
        trial = design.with_axes({**design.axes, a: out[a].loop})
        alpha = out[a].decay_rate
        if not (keeps_decay(trial, a, alpha) and keeps_decay(trial, a, alpha, lag)):
            res = _optimal_axis(design, a, bounds[a], weight, starts, seed, lag=lag,
                                pole_min=floor if a in ("phi", "theta") else None, method="place")
            out[a] = replace(res, note="the default placement (Ω_1, ζ = 1) does not tolerate "
                                       f"the motor lag; the lag-constrained optimum: {res.note}")
    omega_att = attitude_bandwidth({a: out[a].poles for a in ("phi", "theta") if a in out})
    if omega_att is None:
        tuned = [float(np.max(np.abs(cluster_centroids(out[a].poles)))) for a in ("x", "y") if a in out]
        omega_att = default_attitude_bandwidth(design.controller.rate, max(tuned, default=None))
    for axis in ANGLE_AXES:
        if axis not in out:
            out[axis] = _pd_axis(design, axis, omega_att, bounds[axis], "attitude",
                                 method="place", lag=lag)
    omega_att = attitude_bandwidth({a: out[a].poles for a in ("phi", "theta")})
    for axis in POSITION_AXES:
        if axis not in out:
            out[axis] = _pd_axis(design, axis, position_bandwidth(omega_att), bounds[axis],
                                 "position", method="place", lag=lag)
    return out
