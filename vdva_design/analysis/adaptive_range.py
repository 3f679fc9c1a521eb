"""The design check of absorbers that follow the rotor speed: their declared range, proved and bounded.

For every axis with ``source = "rotor"`` absorbers (:mod:`vdva_design.model.adaptive_absorbers`)
the frozen loop is checked over the declared range: all absorbers of the axis move together,
Ω_k' = λΩ_k with λ ∈ [omega_min/Ω, omega_max/Ω] (they follow one rotor speed, so they do
when every absorber of the axis is driven with the same Ω_k/harmonic_k and declares the same
relative range; otherwise the axis is reported as not analysed, with the reason), under the
declared stiffness law.

* **Proved**: Hurwitz for every frozen λ in the range, exactly
  (:func:`~vdva_design.proofs.frozen_range.frozen_range_proof`: Sturm counts on the
  Routh–Hurwitz determinants as polynomials in λ²). The proof runs on the symmetric interval
  [1 − r, 1 + r] with r = max(1 − λ_min, λ_max − 1) ⊇ the declared range (conservative);
  when r ≥ 1 only the proof for every λ > 0 is accepted.
* **Computed on a grid**: the worst decay rate and margins over the declared range, and the
  slowly-varying rate bound ρ* (:func:`~vdva_design.analysis.frequency_range.range_analysis`)
  in the discrete step's realisation (η, η̇/Ω'): the loop stays exponentially stable while
  |dΩ'/dt| < ρ*·Ω (rad/s²) under any schedule, a sufficient condition (Khalil §9.6),
  estimated on the grid, and conservative (11 %/s on the paper's x over ±30 %).
* **Floquet**: the triangle the scenarios fly (a bouncing ramp over the declared range),
  stable by its monodromy at every scanned rate up to ``floquet_rate``
  (:mod:`vdva_design.analysis.rate_bound`: ≥ 1000 %/s on every axis of the paper's design).

A design check failure when the proof fails, and when the range is not analysed
(:func:`moving_failures`): a range nothing proved is not a pass. In particular an axis with
more than one ``source = "estimate"`` absorber (a 1× and a 2× harmonic) is refused: each
SOGI-FLL adapts on its own (:mod:`vdva_design.model.estimating_absorbers`), so nothing keeps
them moving together and neither the proof nor the lock logic covers them apart (measured on
``paper-1-moving`` with 1× and 2× estimated on x: the 2× estimate on its clamp, 0.1 dB). The
rate bound is reported, not judged here (the step does not know how fast the rotor speed
will move); a scenario that moves faster is named by the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vdva_design.analysis.frequency_range import range_analysis
from vdva_design.analysis.rate_bound import floquet_rate
from vdva_design.design import AXES, Design
from vdva_design.proofs.frozen_range import frozen_range_proof

__all__ = ["MovingRange", "moving_failures", "moving_ranges"]

#: The stiffness law of a design (``Absorber.stiffness_law``) → the law of the range analyses.
_LAWS = {"constant-ma": "mass", "constant-ka": "stiffness"}


@dataclass(frozen=True)
class MovingRange:
    """The declared range of one axis' moving absorbers, proved and analysed.

    Attributes
    ----------
    axis : str
    lambda_range : tuple of float
        (λ_min, λ_max): the declared range over the nominal Ω, dimensionless.
    omega_range : tuple of (float, float)
        Per absorber, the declared [omega_min, omega_max], rad/s.
    omegas : tuple of float
        Per absorber, the nominal Ω, rad/s.
    law : str
        ``"constant-ma"`` or ``"constant-ka"``.
    analysed : bool
        False when the axis' absorbers do not move together (see ``reason``).
    reason : str
    proved : bool
        Hurwitz for every frozen frequency in the range (exact).
    worst_decay : float
        min over the range of the decay rate, 1/s (grid).
    phase_margin_min : float
        deg (grid).
    stability_margin_min : float
        Distance to −1 (grid).
    rate_bound : float
        ρ*, fraction of Ω per s: |dΩ'/dt| < ρ*·Ω keeps the loop stable under any schedule
        (grid estimate).
    floquet_rate : float
        The largest triangle rate |dλ/dt| (fraction of Ω per s) up to which every scanned
        triangle over the declared range is stable, by its monodromy
        (:func:`~vdva_design.analysis.rate_bound.floquet_rate`); the scan's top
        (10 /s) when none is unstable.
    floquet_unstable : float or None
        The first scanned triangle rate found unstable, 1/s; None: none up to the top.
    """

    axis: str
    lambda_range: tuple[float, float]
    omega_range: tuple[tuple[float, float], ...]
    omegas: tuple[float, ...]
    law: str
    analysed: bool = True
    reason: str = ""
    proved: bool = False
    worst_decay: float = math.nan
    phase_margin_min: float = math.nan
    stability_margin_min: float = math.nan
    rate_bound: float = math.nan
    floquet_rate: float = math.nan
    floquet_unstable: float | None = None

    def omega_rate_bounds(self) -> tuple[float, ...]:
        """ρ*·Ω_k of each absorber: the |dΩ_k'/dt| below which the loop stays stable, rad/s²."""
        return tuple(self.rate_bound * omega for omega in self.omegas)


def _axis_range(design: Design, axis: str, n_grid: int) -> MovingRange:
    absorbers = design.axes[axis].absorbers
    spans = tuple((float(a.omega_min or a.omega), float(a.omega_max or a.omega)) for a in absorbers)
    omegas = tuple(float(a.omega) for a in absorbers)
    rel = {(round(lo / w, 12), round(hi / w, 12)) for w, (lo, hi) in zip(omegas, spans, strict=True)}
    laws = {a.stiffness_law for a in absorbers}
    law = absorbers[0].stiffness_law
    lam = (min(r[0] for r in rel), max(r[1] for r in rel))
    # what moves them: a rotor speed (its nominal value), or each estimate on its own
    speeds = {None if not a.adaptive else ("estimate", k) if a.estimated
              else round(a.omega / a.harmonic, 12) for k, a in enumerate(absorbers)}
    estimated = sum(a.estimated for a in absorbers)
    why = ("a fixed absorber beside a moving one" if None in speeds else
           f"{estimated} estimated absorbers on one axis, each with its own estimator"
           if estimated > 1 else
           "absorbers driven at different nominal rotor speeds, or an estimated one beside a "
           "driven one" if len(speeds) > 1 else
           "different relative ranges" if len(rel) > 1 else
           "different stiffness laws" if len(laws) > 1 else "")
    if why:
        return MovingRange(axis, lam, spans, omegas, law, analysed=False,
                           reason=f"not analysed: {why} (they do not move together)" + (
                               "; estimate one per axis, or drive them all from the rotor speed "
                               "(source = \"rotor\", harmonic = k)" if estimated > 1 else ""))
    r = max(1.0 - lam[0], lam[1] - 1.0)
    proof = frozen_range_proof(design, axis, min(r, 0.999) if r > 0 else 1e-6, _LAWS[law])
    proved = proof.holds_for_all_positive if r >= 1.0 else proof.holds
    ra = range_analysis(design, axis, r, _LAWS[law], n_grid=n_grid, n_margin=11, optimise=False,
                        realisation="normalised", bounds=lam)
    floquet, unstable = floquet_rate(design, axis, lam, _LAWS[law]) if proved else (0.0, None)
    return MovingRange(axis, lam, spans, omegas, law, proved=bool(proved), worst_decay=ra.worst_decay,
                       phase_margin_min=ra.phase_margin_min,
                       stability_margin_min=ra.stability_margin_min, rate_bound=ra.rate_bound,
                       floquet_rate=floquet, floquet_unstable=unstable)


def moving_ranges(design: Design, *, n_grid: int = 101) -> tuple[MovingRange, ...]:
    """:class:`MovingRange` of every axis with a moving absorber, in :data:`AXES` order
    (empty for a design of fixed absorbers)."""
    axes = [a for a in AXES if any(ab.adaptive for ab in design.axes[a].absorbers)]
    return tuple(_axis_range(design, a, n_grid) for a in axes)


def moving_failures(ranges) -> list[str]:
    """The design check's failure lines of ``ranges``: a range not proved Hurwitz, or not
    analysed (nothing proved: a failure, with the reason)."""
    return [f"{m.axis}: the moving absorbers' declared range λ ∈ [{m.lambda_range[0]:.4g}, "
            f"{m.lambda_range[1]:.4g}] is not proved Hurwitz at every frozen frequency "
            + (f"({m.law})" if m.analysed else f"({m.reason})")
            for m in ranges if not (m.analysed and m.proved)]
