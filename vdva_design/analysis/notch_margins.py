r"""The phase margin each rejection of a moving disturbance leaves (issue 13's comparison).

Four loops of one axis, each frozen at a disturbance frequency Ω' = λΩ of the declared range
λ ∈ [1 − r, 1 + r] (Ω the axis's first absorber frequency):

* ``pd``: vdva's PD alone, C = β0 + β1 s (it does not depend on Ω');
* ``fixed``: PD + absorbers at their nominal Ω (they do not follow Ω': one loop);
* ``rotor``: PD + absorbers at λΩ_k under the design's stiffness law (constant k_a or
  constant m_a: :func:`~vdva_design.analysis.frequency_range.scaled_design`), the loop a
  rotor-driven absorber (:mod:`vdva_design.model.adaptive_absorbers`) has at that frequency;
* ``pd-notch``: the PD behind the measurement notch at Ω',
  C = (β0 + β1 s)·N(s), N = (s² + Ω'²)/(s² + (Ω'/Q) s + Ω'²), Q =
  :data:`~vdva_design.model.dynamic_notch.NOTCH_Q`: the continuous prototype the flown RBJ
  biquad maps exactly (bilinear, prewarped at Ω': :mod:`vdva_design.model.dynamic_notch`).

**How the margin is computed: continuous, with the sample lag.** Each loop is
L(s) = C(s) e^{−sT/2} / (M s² (τ_m s + 1)): the axis M ë = v, the vehicle's motor lag τ_m
and the controller's zero-order hold as its exact delay T/2 (T = 1/rate, the step applies
its output within the period it measures): the loop the vehicle has,
:func:`~vdva_design.analysis.vehicle_loop.lagged_margins`, as in the design check and the
linear comparison (python-control's sign convention, the smallest phase margin over all
gain crossovers); the worst is the smallest over ``points`` frozen frequencies uniformly on
the range. A loop is ``stable`` when every frozen loop's closed-loop poles have negative
real parts, the poles with the lag and the hold as its rational equivalent 1/(T s/2 + 1)
(a pure delay has no finite set of poles). The notch's cost is visible in the numbers:
below Ω' a notch lags by up to 90°, and where the PD's gain at Ω' exceeds 1 the notch's dip
makes two extra gain crossovers around Ω', in that lag. There the notch's own lightly damped
poles, pulled by the PD's high gain towards the notch's zeros ±jΩ', can cross
into the right half plane (``max_real`` > 0): a measurement notch belongs above the
crossover, where PX4's and Betaflight's vibration notches sit, not below it.

**The cross-check, sampled.** Each frozen loop's spectral radius ρ at the controller period,
no motor lag: the absorber loops by :func:`vdva_design.analysis.checks.sampled_radius` (the
exact ZOH of the axis and the absorbers' exact map), the PD + notch loop by
:func:`vdva_design.model.baseline_law.sampled_radius` of
:func:`~vdva_design.model.baseline_law.discrete_axis_law` of its C(s) (the rate part on ė,
the rest by Tustin prewarped at Ω', the notch's map). ρ ≥ 1 where ``max_real`` > 0 tells
that the instability is the loop's, not the continuous model's.

Examples
--------
>>> from vdva_design.design import paper_design
>>> m = frozen_margins(paper_design(), "x", 0.3, points=5)
>>> [r.name for r in m]
['pd', 'fixed', 'rotor', 'pd-notch']
>>> m[3].phase_margin < m[0].phase_margin
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vdva_design.analysis.baseline_compare import VdvaAxis
from vdva_design.analysis.baseline_retune import closed_polynomials
from vdva_design.analysis.checks import sampled_radius
from vdva_design.analysis.frequency_range import scaled_design
from vdva_design.analysis.vehicle_loop import VehicleLoop, lagged_margins, vehicle_loop
from vdva_design.design import Design
from vdva_design.model.baseline_law import discrete_axis_law
from vdva_design.model.baseline_law import sampled_radius as law_radius
from vdva_design.model.dynamic_notch import NOTCH_Q, analog_notch

__all__ = ["LOOPS", "MARGIN_POINTS", "FrozenMargin", "frozen_margins"]

#: The loops compared, in the report's order.
LOOPS = ("pd", "fixed", "rotor", "pd-notch")
#: Frozen frequencies on the range (odd: the nominal Ω is one).
MARGIN_POINTS = 61
#: Absorber stiffness law → the law of :func:`scaled_design`.
_LAWS = {"constant-ka": "stiffness", "constant-ma": "mass"}


@dataclass(frozen=True)
class FrozenMargin:
    """The worst phase margin of one loop over the frozen frequencies of the range.

    Attributes
    ----------
    name : str
        One of :data:`LOOPS`.
    axis : str
    phase_margin : float
        The smallest phase margin over the range, degrees.
    omega : float
        The frozen disturbance frequency Ω' where it is smallest, rad/s.
    crossover : float
        Its gain crossover, rad/s.
    stable : bool
        Every frozen loop of the range is stable.
    max_real : float
        The largest real part of a closed-loop pole over the range, 1/s (> 0: unstable).
    sampled_radius : float
        The largest spectral radius of the *sampled* loop over the range (dimensionless,
        ≥ 1: unstable): the cross-check without the T/2 approximation (module notes).
    """

    name: str
    axis: str
    phase_margin: float
    omega: float
    crossover: float
    stable: bool
    max_real: float
    sampled_radius: float


@dataclass(frozen=True)
class _Loop:
    """C(s) as the linear comparison takes a controller: name, polynomials, jω frequencies."""

    name: str
    num: tuple[float, ...]
    den: tuple[float, ...]
    jw_frequencies: tuple[float, ...] = ()

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.num), np.array(self.den)


def _margin(c: _Loop, M: float, loop: VehicleLoop) -> tuple[float, float, float]:
    """(phase margin °, its crossover rad/s, max Re of the closed-loop poles 1/s): the margin
    with the exact delay, the poles with the hold's rational equivalent (module notes)."""
    m = lagged_margins(c, M, loop)
    held = _Loop(c.name, c.num, tuple(np.polymul(c.den, [loop.delay, 1.0])), c.jw_frequencies)
    worst = float(np.max(np.roots(closed_polynomials(held, M, loop.motor_time_constant)[2]).real))
    return float(m.phase_margin), float(m.crossover), worst


def frozen_margins(design: Design, axis: str, span: float, *, points: int = MARGIN_POINTS,
                   q: float = NOTCH_Q) -> tuple[FrozenMargin, ...]:
    """:class:`FrozenMargin` of each of :data:`LOOPS` on ``axis`` (see the module notes).

    Parameters
    ----------
    design : Design
        Its absorbers on ``axis`` are the fixed ones; the rotor-driven loop scales them by
        the first absorber's ``stiffness_law`` (constant k_a for a fixed absorber).
    axis : str
        An axis with an absorber.
    span : float
        r: the range λ ∈ [1 − r, 1 + r], 0 ≤ r < 1.
    points : int
        Frozen frequencies on the range.
    q : float
        The notch's quality factor.
    """
    absorbers = design.axes[axis].absorbers
    if not absorbers:
        raise ValueError(f"axis {axis!r} has no absorber")
    law = _LAWS[absorbers[0].stiffness_law if absorbers[0].adaptive else "constant-ka"]
    loop = vehicle_loop(design)
    half = loop.hold_delay
    M = design.vehicle.axis_inertia(axis)
    omega = float(absorbers[0].omega)
    pd_num, pd_den = VdvaAxis(design, axis, True).polynomials()
    pd = _Loop("pd", tuple(map(float, pd_num)), tuple(map(float, pd_den)))

    def absorber_loop(d: Design, name: str) -> _Loop:
        v = VdvaAxis(d, axis)
        n, dd = v.polynomials()
        return _Loop(name, tuple(map(float, n)), tuple(map(float, dd)), v.jw_frequencies)

    def notch_loop(w: float) -> _Loop:
        nn, nd = analog_notch(w, q)
        return _Loop("pd-notch", tuple(map(float, np.polymul(pd_num, nn))),
                     tuple(map(float, np.polymul(pd_den, nd))), (w,))

    def notch_radius(w: float) -> float:
        nn, nd = analog_notch(w, q)
        law_ = discrete_axis_law(np.polymul(pd_num, nn), np.polymul(pd_den, nd), 2.0 * half, w)
        return law_radius(law_, M, 2.0 * half)

    lams = np.linspace(1.0 - span, 1.0 + span, points) if span > 0 else np.ones(1)
    out = []
    for name in LOOPS:
        if name in ("pd", "fixed"):
            d = design.without_absorbers() if name == "pd" else design
            loops = [(omega, pd if name == "pd" else absorber_loop(design, "fixed"),
                      sampled_radius(d, axis))]
        elif name == "rotor":
            scaled = [scaled_design(design, axis, lam, law) for lam in lams]
            loops = [(lam * omega, absorber_loop(d, "rotor"), sampled_radius(d, axis))
                     for lam, d in zip(lams, scaled, strict=True)]
        else:
            loops = [(lam * omega, notch_loop(lam * omega), notch_radius(lam * omega)) for lam in lams]
        found = [(w, *_margin(c, M, loop), rho) for w, c, rho in loops]
        w, pm, wc, _, _ = min(found, key=lambda f: f[1] if math.isfinite(f[1]) else math.inf)
        worst = max(f[3] for f in found)
        out.append(FrozenMargin(name=name, axis=axis, phase_margin=pm, omega=float(w),
                                crossover=wc, stable=worst < 0.0, max_real=worst,
                                sampled_radius=max(f[4] for f in found)))
    return tuple(out)
