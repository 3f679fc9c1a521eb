"""The report's section on absorbers whose frequency moves (issue 13): ranges, rate bounds, lock.

For every axis with a ``"rotor"`` or ``"estimate"`` absorber: its declared range, whether the
frozen-frequency loop is proved Hurwitz over it, the worst decay and phase margin over it and
the slowly-varying rate bound (:mod:`vdva_design.analysis.adaptive_range`). For every
estimated absorber: its estimator's rate Γ, and its lock and hold from a ±30 % initial error
in the closed loop (:mod:`vdva_design.sim.estimator_lock`), against :data:`LOCK_TIME_BOUND`.
"""

from __future__ import annotations

from collections.abc import Sequence

from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import Design
from vdva_design.model.estimator_defaults import estimator_rate
from vdva_design.sim.estimator_lock import LockRun

__all__ = ["ESTIMATOR_SEPARATION", "HOLD_DRIFT", "LOCK_TIME_BOUND", "moving_section"]

#: The lock time the report and the tests hold every estimator to, s: from a ±30 % initial
#: error, locked for good within it.
LOCK_TIME_BOUND = THRESHOLDS.lock_time_max
#: The drift after a loss (fraction of W) the section calls holding.
HOLD_DRIFT = THRESHOLDS.hold_drift_max
#: The smallest ratio of the loop's worst decay over the range to an estimator's rate Γ below
#: which the section warns: each change of the frequency then excites absorber modes that
#: outlast many estimator time constants, and the absorber lags its own frequency (measured
#: on paper-1-moving with the default estimators: the `optimal` tuning, 0.38–1.9, keeps
#: ≥ 24 dB estimated on z, φ, θ, ψ; the paper's, 0.003–0.13, loses φ, θ and ψ estimated, and
#: θ (9.9 dB) and ψ (4.4 dB) even rotor-driven, with the frequency known).
ESTIMATOR_SEPARATION = THRESHOLDS.estimator_separation


def _rate(ab) -> float:
    """Γ of estimated absorber ``ab``, 1/s."""
    return estimator_rate(ab.estimator_settings(), ab.omega_min)


def _g(v, fmt: str = ".3g") -> str:
    return "—" if v is None else format(v, fmt)


def _separation(design: Design, m) -> float | None:
    """The worst decay over the range over the smallest Γ of the axis's estimators (None
    without an estimated absorber on the axis, or when the range was not analysed)."""
    rates = [_rate(ab) for ab in design.axes[m.axis].absorbers
             if ab.estimated]
    return m.worst_decay / max(rates) if rates and m.analysed else None


def _range_rows(design: Design, ranges) -> list[str]:
    rows = ["| axis | range Ω′ (rad/s) | stiffness law | frozen loop Hurwitz over it | worst decay (1/s) | "
            "worst phase margin (°) | rate bound |dΩ′/dt| (rad/s²) | triangle stable up to (Floquet) | "
            "worst decay / Γ |",
            "|---|---|---|---|---|---|---|---|---|"]
    for m in ranges:
        span = ", ".join(f"{lo:.4g}–{hi:.4g}" for lo, hi in m.omega_range)
        if not m.analysed:
            rows.append(f"| {m.axis} | {span} | {m.law} | {m.reason} | — | — | — | — | — |")
            continue
        bounds = ", ".join(f"{b:.3g}" for b in m.omega_rate_bounds())
        sep = _separation(design, m)
        cell = "—" if sep is None else f"**{sep:.2g}**" if sep < ESTIMATOR_SEPARATION else f"{sep:.2g}"
        floquet = ("—" if not m.floquet_rate > 0 else f"≥ {100 * m.floquet_rate:.3g} %/s"
                   if m.floquet_unstable is None else f"{100 * m.floquet_rate:.3g} %/s "
                   f"(**unstable at {100 * m.floquet_unstable:.3g} %/s**)")
        rows.append(f"| {m.axis} | {span} | {m.law} | {'proved' if m.proved else '**not proved**'} | "
                    f"{m.worst_decay:.3g} | {m.phase_margin_min:.1f} | {bounds} | {floquet} | {cell} |")
    return rows


def _lock_rows(design: Design, runs: Sequence[LockRun]) -> list[str]:
    rows = ["| axis | Γ (1/s) | start Ω (rad/s) | disturbance W (rad/s) | initial error | lock time (s) | "
            "error at the loss | drift after it | hold flagged after (s) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        ab = design.axes[r.axis].absorbers[r.k]
        rows.append(f"| {r.axis} | {_rate(ab):.3g} | {r.omega:.4g} | "
                    f"{r.disturbance:.4g} | {r.initial_error:+.0%} | {_g(r.lock_time, '.2f')} | "
                    f"{r.error_at_loss:.2%} | {r.drift:.2%} | {_g(r.flagged_after, '.2f')} |")
    return rows


def moving_section(design: Design, ranges, runs: Sequence[LockRun]) -> list[str]:
    """Markdown lines of the section (empty for a design of fixed absorbers). ``ranges``: the
    design check's :class:`~vdva_design.analysis.adaptive_range.MovingRange` per axis;
    ``runs``: :func:`~vdva_design.sim.estimator_lock.estimator_lock_runs` of ``design``."""
    if not design.adaptive_absorbers():
        return []
    lines = ["## Absorbers that follow the disturbance", "",
             "Each moving absorber's frequency Ω′ follows the rotor speed (`source = \"rotor\"`) or "
             "its own SOGI-FLL on the axis's observed disturbance force (`source = \"estimate\"`), clamped "
             "to its declared range. At every frozen Ω′ of the range the loop is the paper's with "
             "that absorber; the Routh–Hurwitz determinants as polynomials in (Ω′/Ω)² are checked "
             "by Sturm counts over the range. The rate bound is the slowly-varying argument "
             "(Khalil §9.6): |dλ/dt| < 1/sup‖dP/dλ‖, λ = Ω′/Ω, from a grid of the range (an "
             "estimate of the sup, not an enclosure); it holds for any schedule, and is "
             "conservative. The Floquet column is the schedule the moving scenarios fly, a "
             "triangle between the range's ends (a bouncing ramp): the largest rate |dλ/dt| up "
             "to which every scanned triangle's monodromy has spectral radius below 1 (a scan "
             "from 1 %/s to 1000 %/s, exact for each rate scanned, nothing claimed between them "
             "or for other schedules). A run whose frequency moves faster than what is proved "
             "for its schedule, or steps, says so in its verdict.", "", *_range_rows(design, ranges), ""]
    close = [m.axis for m in ranges if (_separation(design, m) or 1.0) < ESTIMATOR_SEPARATION]
    if close:
        lines += [f"**On {', '.join(close)} the loop's slowest decay is below "
                  f"{ESTIMATOR_SEPARATION:g} of the estimator's rate Γ** (last column): every "
                  "change of the frequency excites the loop's own slow absorber modes, which "
                  "outlast many estimator time constants, and the absorber lags its own "
                  "frequency: the rejection is lost on a ramp even when the frequency is known "
                  "(rotor-driven). A tuning with faster absorber modes (`[tuning] method = "
                  "\"optimal\"`) separates them.", ""]
    fast = [(m.axis, rate, bound) for m in ranges if m.analysed
            for ab, bound in zip(design.axes[m.axis].absorbers, m.omega_rate_bounds(), strict=True)
            if ab.estimated and (rate := _rate(ab) * 0.3 * ab.omega) > bound]
    if fast:
        lines += ["While an estimator locks from a 30 % error it moves at about Γ·0.3·Ω, above the "
                  "rate bound on " + ", ".join(f"{a} ({r:.3g} > {b:.3g} rad/s²)" for a, r, b in fast)
                  + ": the bound is sufficient, and does not cover the lock transient; the lock "
                  "runs below are the evidence that the loop stays stable through it.", ""]
    if not runs:
        return lines
    slow = [r for r in runs if r.lock_time is None or r.lock_time > LOCK_TIME_BOUND]
    lines += ["### Estimators: lock and hold", "",
              "Each estimated absorber in the closed loop (sampled, hovering): a disturbance of "
              "1 N or N·m at W = Ω(1 ± 0.3) on its axis from 1 s, vanishing at 11 s; the estimator "
              "starts at Ω. Lock: locked for good (tracking, not frozen, filtered normalised "
              "error below its lock threshold) from that time after the start. Drift: how far the "
              "estimate moves after the loss, as a fraction of W; the hold flag is status bit 12.",
              "", *_lock_rows(design, runs), "",
              (f"Every estimator locked within {LOCK_TIME_BOUND:g} s."
               if not slow else f"**{len(slow)} run(s) did not lock within {LOCK_TIME_BOUND:g} s.**"),
              *_hold_summary(design, runs), ""]
    return lines


def _hold_summary(design: Design, runs: Sequence[LockRun]) -> list[str]:
    """What the drift column shows: which estimators hold within :data:`HOLD_DRIFT`, and why
    the others do not."""
    loose = list(dict.fromkeys((r.axis, r.k) for r in runs if r.drift > HOLD_DRIFT))
    if not loose:
        return [f"Every estimator held its frequency within {HOLD_DRIFT:.0%} after the loss."]
    absorbers = [(a, design.axes[a].absorbers[k]) for a, k in loose]
    rates = ", ".join(f"{a} {_rate(ab):.3g}" for a, ab in absorbers)
    loose = [a for a, _ in loose]
    return [f"**The estimators of {', '.join(loose)} drift by more than {HOLD_DRIFT:.0%} after "
            f"the loss** (Γ: {rates} 1/s): a locked estimator freezes when the residual of its "
            "observed force jumps above `loss_ratio` of the amplitude, and holds once the SOGI "
            "has rung down; these went on tracking a component of the observed force that "
            "outlasts the disturbance (the observer's model, Eq. 3, against the plant: the "
            "attitude loop's own error for x, y on a slow attitude loop), above "
            "`amplitude_min`. A larger `amplitude_min` holds them."]
