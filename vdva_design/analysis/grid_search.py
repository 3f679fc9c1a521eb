"""Roots and minima of a function sampled on a frequency grid: bracket on the grid, then polish.

The margin computations (:mod:`~vdva_design.analysis.margins`,
:mod:`~vdva_design.analysis.disk_margins`, :mod:`~vdva_design.analysis.delay_margin`) sample
a smooth function of ω on a logarithmic grid refined around the loop's features, and need
its roots (crossovers) and its least value (|1 + L|, the disk margin's ratio) to machine
precision: a sign change between two grid points is polished by Brent's method, a grid
minimum by a bounded scalar minimisation between its neighbours.

Examples
--------
>>> import numpy as np
>>> w = np.geomspace(0.1, 10.0, 50)
>>> [round(r, 12) for r in bracketed_roots(lambda x: x * x - 2.0, w, w * w - 2.0)]
[1.414213562373]
>>> best, where = grid_minimum(w, (w - 3.0) ** 2 + 0.5, lambda x: (x - 3.0) ** 2 + 0.5, limit=1e9)
>>> round(best, 12), round(where, 6)
(0.5, 3.0)
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq, minimize_scalar

__all__ = ["bracketed_roots", "grid_minimum"]


def bracketed_roots(fn, w: np.ndarray, vals: np.ndarray) -> list[float]:
    """Roots of ``fn`` bracketed by sign changes of ``vals`` on ``w``, polished by brentq."""
    s = np.sign(vals)
    out = []
    for i in np.flatnonzero(s[:-1] * s[1:] < 0):
        a, b = float(w[i]), float(w[i + 1])
        out.append(float(brentq(fn, a, b, xtol=1e-15 * b, rtol=4 * np.finfo(float).eps)))
    for i in np.flatnonzero(s[1:-1] == 0) + 1:         # a grid point on an isolated root
        if s[i - 1] * s[i + 1] < 0:
            out.append(float(w[i]))
    return sorted(set(out))


def grid_minimum(w: np.ndarray, values: np.ndarray, at, limit: float) -> tuple[float, float]:
    """inf_ω of a function on the grid ``w`` (rad/s), its ``values`` there and ``at(ω)``
    pointwise, whose limit at ω → ∞ is ``limit``; and where it is reached (``inf`` for the
    limit). Every local minimum of the grid below 1.001·``limit`` is refined by a bounded
    scalar minimisation between its neighbours (e.g. |1 + L| with limit 1), unless it is
    both shallow (its neighbours within 5 % of it) and 5 % above the grid's least value:
    such a minimum cannot become the least one (the many shallow minima of a loop with
    a delay, where |L| ≪ 1 turns with the delay's phase, are skipped so)."""
    dist = np.where(np.isfinite(values), values, np.inf)
    best, where = limit, math.inf                      # the limit at ω → ∞
    interior = np.flatnonzero((dist[1:-1] <= dist[:-2]) & (dist[1:-1] <= dist[2:])) + 1
    low = 1.05 * float(np.min(dist)) if dist.size else math.inf
    candidates = [int(i) for i in interior if dist[i] < limit * (1.0 + 1e-3)
                  and (dist[i] < low or min(dist[i - 1], dist[i + 1]) > 1.05 * dist[i])]
    if dist.size and int(np.argmin(dist)) not in candidates:
        candidates.append(int(np.argmin(dist)))
    for i in candidates:
        if dist[i] < best:
            best, where = float(dist[i]), float(w[i])
        # minimise over the offset t from w[i], so that Brent's relative tolerance
        # √eps·|t| resolves minima far narrower than √eps·ω
        c = float(w[i])
        a, b = float(w[max(i - 1, 0)]) - c, float(w[min(i + 1, len(w) - 1)]) - c
        if b > a:
            res = minimize_scalar(lambda t, c=c: at(c + t), bounds=(a, b), method="bounded",
                                  options={"xatol": 1e-15 * c})
            if res.fun < best:
                best, where = float(res.fun), c + float(res.x)
    return best, where
