r"""Symmetric disk margins of a loop N(jω)/D(jω)·e^{−jωT_d}, evaluated exactly on the margin grid.

The disk margin α (skew σ = 0, the "balanced" one) is the largest α such that the closed
loop stays stable for every simultaneous gain and phase change f of the loop in the disk

    D_α = { f = (1 + δ α/2)/(1 − δ α/2) : |δ| ≤ 1 },

and for a closed-loop-stable loop it is (Blight et al. 1994; Seiler, Packard, Gahinet,
"An introduction to disk margins", IEEE Control Systems 2020)

    α = 1 / sup_ω |S(jω) − ½|,   S = 1/(1 + L),   S − ½ = (1 − L)/(2 (1 + L)),

so α = 2 inf_ω |D + N_d| / |D − N_d| with N_d = N(jω) e^{−jωT_d}. The disk meets the
real axis at the gain factors [(1 − α/2)/(1 + α/2), (1 + α/2)/(1 − α/2)] (the
disk-based gain margins; [0, ∞) for α ≥ 2) and its phase extent is ±2 arctan(α/2)
(the disk-based phase margin): the loop tolerates either alone, or any f in D_α at once,
so the disk margins are never larger than the classical ones.

**Poles on the jω axis.** An absorber puts poles of L at ±jΩ_k, where D(jΩ_k) = 0: there
L = ∞, S = 0 and |S − ½| = ½, and the ratio above is |N_d|/|N_d| = 1, continuous in ω. So
nothing is singular here (python-control's :func:`control.disk_margins` gets the same by
forming S as a state-space feedback, whose poles are the closed loop's); the grid never
samples ±jΩ_k itself (:func:`~vdva_design.analysis.margins.margin_grid`) and the limit at
ω → ∞ (L → 0, α → 2) is kept as in :func:`~vdva_design.analysis.margins.polynomial_margins`.

**The delay** is exact (the rotation e^{−jωT_d}), not a Padé approximation; the tests
cross-check α with :func:`control.disk_margins` on the loop with a Padé delay.

α is a margin only of a closed-loop-stable loop: the caller, who knows the loop's
stability, reports :data:`NO_DISK` (α = 0) for an unstable one.

Examples
--------
>>> import numpy as np
>>> from vdva_design.analysis.margins import LoopPolynomials
>>> lp = LoopPolynomials(num=np.array([1.0, 0.0, 0.0]), den=np.array([0.0, 0.0, 1.0]),
...                      scale=1.0, omegas=(), features=(1.0,))     # L = 1/s²·1: undamped
>>> disk = polynomial_disk_margins(lp)
>>> round(disk.alpha, 12)                    # |1 + L| → 0 at ω = 1: no margin at all
0.0
>>> round(disk_gains(0.5)[0], 4), round(disk_gains(0.5)[1], 4), round(disk_phase(0.5), 2)
(0.6, 1.6667, 28.07)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vdva_design.analysis.grid_search import grid_minimum
from vdva_design.analysis.margins import LoopPolynomials, delayed_parts, margin_grid

__all__ = ["NO_DISK", "DiskMargins", "disk_gains", "disk_phase", "polynomial_disk_margins"]


@dataclass(frozen=True)
class DiskMargins:
    """The symmetric (skew 0) disk margin of a loop and the gain and phase margins it implies.

    Attributes
    ----------
    alpha : float
        α = 1/sup_ω |S − ½|, dimensionless, in [0, ∞) (2: the limit at ω → ∞, the largest
        a strictly proper loop reaches); 0 for an unstable closed loop.
    gain_lower, gain_upper : float
        The disk-based gain margins, factors: the loop tolerates any gain in
        (``gain_lower``, ``gain_upper``) (:func:`disk_gains`).
    phase : float
        The disk-based phase margin, degrees: 2 arctan(α/2) (:func:`disk_phase`).
    frequency : float
        rad/s where sup |S − ½| is reached (``inf``: the limit at ω → ∞; ``nan``: unstable).
    """

    alpha: float
    gain_lower: float
    gain_upper: float
    phase: float
    frequency: float

    @property
    def stable(self) -> bool:
        """True iff α > 0 (the caller set :data:`NO_DISK` for an unstable closed loop)."""
        return self.alpha > 0.0


#: The disk margins reported for a closed loop that is unstable: none.
NO_DISK = DiskMargins(alpha=0.0, gain_lower=1.0, gain_upper=1.0, phase=0.0, frequency=math.nan)


def disk_gains(alpha: float) -> tuple[float, float]:
    """The disk-based gain margins of α: ((1 − α/2)/(1 + α/2), (1 + α/2)/(1 − α/2)), factors;
    (0, ∞) for α ≥ 2 (python-control's ``disk_margins`` reports max(1/lower, upper) in dB)."""
    a = 0.5 * alpha
    if a >= 1.0:
        return 0.0, math.inf
    return (1.0 - a) / (1.0 + a), (1.0 + a) / (1.0 - a)


def disk_phase(alpha: float) -> float:
    """The disk-based phase margin of α, degrees: 2 arctan(α/2) (90° at α = 2)."""
    return math.degrees(2.0 * math.atan(0.5 * alpha))


def polynomial_disk_margins(lp: LoopPolynomials, delay: float = 0.0) -> DiskMargins:
    """:class:`DiskMargins` of L = N(jω)/D(jω)·e^{−jωT_d}, T_d = ``delay`` (s), see the module notes.

    Parameters
    ----------
    lp : LoopPolynomials
        D even (real on the jω axis), L strictly proper.
    delay : float
        Pure delay in series, s (≥ 0), exact.

    Returns
    -------
    DiskMargins
        Valid for a closed-loop-stable loop (not checked here).
    """
    if not (math.isfinite(delay) and delay >= 0.0):
        raise ValueError(f"delay must be a finite number ≥ 0 s, got {delay!r}")
    w = margin_grid(lp)
    re, im, d = delayed_parts(lp, w, delay)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.hypot(d + re, im) / np.hypot(d - re, im)    # 1/(2|S − ½|)

    def at(x):
        a, b, c = (float(v) for v in delayed_parts(lp, x, delay))
        below = math.hypot(c - a, b)
        return math.hypot(c + a, b) / below if below > 0 else math.inf

    best, where = grid_minimum(w, ratio, at, limit=1.0)
    alpha = 2.0 * best
    lower, upper = disk_gains(alpha)
    return DiskMargins(alpha=alpha, gain_lower=lower, gain_upper=upper, phase=disk_phase(alpha),
                       frequency=where)
