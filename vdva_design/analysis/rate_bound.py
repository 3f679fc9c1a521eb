r"""How fast a moving absorber's frequency may move: the Floquet rate, and the runs that move faster.

The slowly-varying bound of :mod:`vdva_design.analysis.frequency_range` (ρ* = 1/sup‖P′‖,
Khalil §9.6) holds for *any* schedule λ(t) with |λ̇| < ρ*, and is far from necessary: on the
paper's x axis it is 11 %/s for ±30 %, while the loop flies a 20 %/s triangle and is stable
far beyond. What the scenarios fly is a triangle (a ``ramp`` with ``bounce``: λ between the
ends of the declared range at a constant |λ̇|), whose stability is decided exactly by its
monodromy matrix (Floquet theory): :func:`floquet_rate` scans |λ̇| and returns the largest
rate up to which every scanned triangle over the declared range [λ_min, λ_max] has a
monodromy spectral radius below 1, in the realisation the step runs, (η, η̇/Ω′).

*What is proved.* For each scanned rate, the triangle at that rate is exponentially stable
(the monodromy is the product of the exact frozen maps e^{A(λ_i)Δt} at the midpoints λ_i of
:data:`FLOQUET_STEPS` equal steps of λ per leg: exact for λ piecewise constant on them, an
approximation of the linear ramp of second order in the step). Between scanned rates, and for
schedules other than a triangle, nothing is claimed: the sufficient bound for any schedule
remains ρ*. A single pass over the range (a ramp without ``bounce``, a ``sweep``, a
``step``) takes finite time, after which the loop is the frozen one at the new frequency
(proved Hurwitz); what such a pass may cost is a transient, which no rate bound here covers.

A(λ) of the normalised realisation is a Laurent polynomial in λ (powers −1 … 3: the rate
realisation's is quadratic, the scaling η̇/Ω′ multiplies entries by λ^{±1}); it is fitted
exactly on :data:`_FIT_POINTS` frozen loops, so a scan costs matrix exponentials only.

:func:`rate_findings` names every moving disturbance of a scenario, on an axis whose
absorbers move, that moves faster than what is proved for its schedule: a bouncing ramp
faster than :func:`floquet_rate`, a one-way ramp or a sweep faster than ρ*, any step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vdva_design.analysis.frequency_range import _a
from vdva_design.design import Design
from vdva_design.scenarios.moving import FrequencyStep, Ramp, Sweep
from vdva_design.scenarios.scenario import Scenario

__all__ = ["FLOQUET_RATES", "FLOQUET_STEPS", "floquet_rate", "laurent_loop", "rate_findings",
           "triangle_radius"]

#: The triangle rates |dλ/dt| scanned by :func:`floquet_rate`, 1/s (1 %/s … 1000 %/s).
FLOQUET_RATES = tuple(float(r) for r in np.geomspace(0.01, 10.0, 25))
#: Equal steps of λ per leg of the triangle.
FLOQUET_STEPS = 200
#: The λ at which the frozen loop is evaluated to fit its Laurent polynomial (over Ω).
_FIT_POINTS = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
_POWERS = (-1, 0, 1, 2, 3)


def laurent_loop(design: Design, axis: str, law: str):
    """A function λ → A(λ) of ``axis``'s error loop in the step's realisation (η, η̇/Ω′),
    every absorber at λΩ under ``law`` ("mass" or "stiffness"), from its exact Laurent
    polynomial (module notes); ``ValueError`` if the fit is not exact to 1e-9."""
    mats = [_a(design, axis, lam, law, "normalised") for lam in _FIT_POINTS]
    basis = np.array([[lam ** p for p in _POWERS] for lam in _FIT_POINTS])
    stack = np.array(mats).reshape(len(_FIT_POINTS), -1)
    coef, *_ = np.linalg.lstsq(basis, stack, rcond=None)
    if np.abs(basis @ coef - stack).max() > 1e-9 * max(1.0, np.abs(stack).max()):
        raise ValueError(f"{axis}: the frozen loop is not a Laurent polynomial in λ of powers "
                         f"{_POWERS[0]}…{_POWERS[-1]}")
    shape = mats[0].shape
    return lambda lam: (np.array([lam ** p for p in _POWERS]) @ coef).reshape(shape)


def _frozen_modes(loop, bounds: tuple[float, float], steps: int):
    """(eigenvalues, V, V⁻¹) of A at the midpoints of ``steps`` equal steps of λ over
    ``bounds``, batched: e^{AΔt} = V e^{wΔt} V⁻¹ for any Δt without a matrix exponential each."""
    lo, hi = bounds
    mids = lo + (np.arange(steps) + 0.5) * (hi - lo) / steps
    w, v = np.linalg.eig(np.array([loop(float(lam)) for lam in mids]))
    return w, v, np.linalg.inv(v)


def triangle_radius(loop, bounds: tuple[float, float], rate: float, steps: int = FLOQUET_STEPS,
                    modes=None) -> float:
    """Spectral radius of the monodromy of λ(t) rising from λ_min to λ_max and back at
    |dλ/dt| = ``rate`` (1/s); ``loop``: λ → A(λ) (:func:`laurent_loop`); ``modes``: its
    :func:`_frozen_modes` on the same steps, when a scan has them."""
    w, v, v_inv = _frozen_modes(loop, bounds, steps) if modes is None else modes
    dt = (bounds[1] - bounds[0]) / steps / rate
    maps = v @ (np.exp(w * dt)[:, :, None] * v_inv)
    phi = np.eye(w.shape[1], dtype=complex)
    for m in (*maps, *maps[::-1]):
        phi = m @ phi
    return float(np.max(np.abs(np.linalg.eigvals(phi))))


def floquet_rate(design: Design, axis: str, bounds: tuple[float, float], law: str, *,
                 rates: Sequence[float] = FLOQUET_RATES) -> tuple[float, float | None]:
    """(the largest scanned rate up to which every triangle over ``bounds`` is stable, the
    first unstable one or None), 1/s: the triangle's rates checked by :func:`triangle_radius`.
    0.0 when even the slowest scanned one is not stable.

    >>> from vdva_design.design import paper_design
    >>> good, bad = floquet_rate(paper_design(), "x", (0.7, 1.3), "mass")
    >>> good >= 5.0, bad
    (True, None)
    """
    loop = laurent_loop(design, axis, law)
    modes = _frozen_modes(loop, bounds, FLOQUET_STEPS)
    good = 0.0
    for rate in rates:
        if triangle_radius(loop, bounds, float(rate), modes=modes) >= 1.0:
            return good, float(rate)
        good = float(rate)
    return good, None


def _pct(rate: float) -> str:
    return f"{100.0 * rate:.3g} %/s"


def rate_findings(scenario: Scenario, ranges) -> list[str]:
    """The verdict's lines of ``scenario`` against the proved rates of ``ranges``
    (:class:`~vdva_design.analysis.adaptive_range.MovingRange` per axis with moving
    absorbers): each moving disturbance on such an axis that moves faster than what is
    proved for its schedule (module notes). Empty when every change is covered."""
    by_axis = {m.axis: m for m in ranges if m.analysed}
    out = []
    for d in scenario.disturbances:
        m, f = by_axis.get(d.axis), d.frequency
        if m is None or f is None:
            continue
        head = f"{d.axis}'s disturbance at {d.omega:g} rad/s"
        if isinstance(f, FrequencyStep):
            out.append(f"{head} steps to {f.final:g} rad/s at {f.time:g} s: a step has no rate "
                       f"bound (the moving absorbers' loop is proved only frozen and below "
                       f"{_pct(m.rate_bound)})")
            continue
        bounce = isinstance(f, Ramp) and f.bounce
        rate = abs(f.rate) if isinstance(f, Ramp) else abs(f.final - d.omega) / (
            d.omega * max(f.stop - f.start, 1e-12)) if isinstance(f, Sweep) else math.nan
        bound = m.floquet_rate if bounce else m.rate_bound
        how = ("the largest triangle rate found stable over the declared range (Floquet)"
               if bounce else "the slowly-varying bound for any schedule")
        if not rate <= bound:
            out.append(f"{head} moves at {_pct(rate)}, faster than {_pct(bound)}, {how}")
    return out
