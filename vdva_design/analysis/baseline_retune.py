"""Every baseline stable: the fairness rule's tuning, or the nearest stable one of its family.

The fairness rule (:data:`~vdva_design.analysis.baseline_designs.FAIRNESS`) gives each
baseline the crossover of vdva's PD. For some it is not a working controller: a measurement
notch at an Ω near that crossover takes its phase margin (``pid-notch`` on φ, θ, ψ of the
paper's design), and an observer tuned in continuous time can lose its stability to
the sampling (``adrc`` on ψ at 1 kHz). Nobody would fly those, and comparing vdva with them
would be comparing it with a broken controller. So each baseline is checked and, where it
fails, retuned along its own family, with every fixed ratio of the rule kept:

* **stable** means the closed loop of the linearised axis M ë = v + f is stable in
  continuous time with the vehicle's actuator lag 1/(τ_m s + 1) (roots of
  M s² d_C (τ_m s + 1) + n_C), *and* its sampled loop at the controller period, with the
  law discretised as it flies (:func:`vdva_design.model.baseline_law.discrete_axis_law`), has
  a spectral radius below 1 (:func:`vdva_design.model.baseline_law.sampled_radius`);
* the family's one free frequency scale (PID: its pole a; ADRC: ω_a; DOB: a) is multiplied
  by the factors 1, 1/r, r, 1/r², r², … (r = :data:`RETUNE_RATIO`) up to
  :data:`RETUNE_RANGE` either way, and the first stable one is taken: the nearest stable
  member of the family, in the ratio of its scale to the fair one, that is stable with a
  peak sensitivity M_s ≤ :data:`RETUNE_MS` of the loop with the controller's sample-and-hold
  delay T/2, as the comparison reports it (a usable loop, not one at the edge of
  instability; when none is, the nearest stable one). Its crossover is what the comparison
  reports; the factor and the reason are stated beside it.
* a baseline with no stable member in that range is kept at the fair tuning and reported
  unstable.

Examples
--------
>>> from vdva_design.design import paper_design
>>> r = stable_baselines(paper_design(), "x", 5.0)
>>> r["pid"].factor, r["pid"].reason
(1.0, '')
>>> notch = stable_baselines(paper_design(), "phi", 100.0)["pid-notch"]
>>> notch.factor < 1.0 and "unstable" in notch.reason
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vdva_design.analysis.baseline_designs import (
    BASELINES,
    tune_adrc,
    tune_dob,
    tune_pid,
    tune_pid_notch,
)
from vdva_design.analysis.resonant_designs import tune_pid_peak, tune_pr
from vdva_design.design import Design
from vdva_design.model.baseline_law import discrete_axis_law, sampled_radius

__all__ = ["RETUNE_MS", "RETUNE_RANGE", "RETUNE_RATIO", "RETUNE_RULE", "Retuned", "closed_polynomials",
           "fair_controllers", "is_stable", "sensitivity_peak", "stable_baselines"]

#: Ratio between two scales tried (3 % steps).
RETUNE_RATIO = 1.03
#: The farthest a scale is moved from the fair one, either way (factor).
RETUNE_RANGE = 100.0
#: Peak sensitivity a retuned loop must keep (6 dB: the usual robustness target).
RETUNE_MS = 2.0

#: The rule, stated once (the comparison prints it under the fairness rule).
RETUNE_RULE = (
    "A baseline whose fair tuning is not stable (in continuous time with the actuator lag, or "
    "sampled at the controller rate with the law as it flies) cannot be flown, so it is replaced "
    f"by the nearest member of its own family (its one frequency scale times {RETUNE_RATIO:g}^k, "
    f"k = ±1, ±2, …, up to ×{RETUNE_RANGE:g}) that is stable with M_s ≤ {RETUNE_MS:g}; the table "
    "marks it and gives the factor, and its rule cell says that it no longer has the equal "
    "crossover.")

_TUNERS = {
    "pid": lambda d, a, w, f: tune_pid(d, a, factor=f),
    "pid-notch": lambda d, a, w, f: tune_pid_notch(d, a, w, factor=f),
    "pid-peak": lambda d, a, w, f: tune_pid_peak(d, a, w, factor=f),
    "pr": lambda d, a, w, f: tune_pr(d, a, w, factor=f),
    "adrc": lambda d, a, w, f: tune_adrc(d, a, factor=f),
    "dob": lambda d, a, w, f: tune_dob(d, a, factor=f),
}


@dataclass(frozen=True)
class Retuned:
    """One baseline as the comparison flies it.

    Attributes
    ----------
    controller
        The baseline (a class of :mod:`~vdva_design.analysis.baseline_designs`).
    factor : float
        Its frequency scale over the fair one (1: the fairness rule's own tuning).
    stable : bool
        Stable in continuous time (with the actuator lag) and sampled.
    reason : str
        Why the fair tuning was not kept ('' when it was).
    """

    controller: object
    factor: float
    stable: bool
    reason: str = ""


def fair_controllers(design: Design, axis: str, omega: float) -> dict:
    """Every baseline of :data:`BASELINES` at the fairness rule's own tuning (scale factor 1),
    its frequency-selective term at ``omega`` (rad/s)."""
    return {name: _TUNERS[name](design, axis, float(omega), 1.0) for name in BASELINES}


def closed_polynomials(c, M: float, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n_C, q, M s² q + n_C) of controller ``c`` on the axis of inertia ``M`` (kg or
    kg·m²) with actuator lag ``tau`` (s): q = d_C·(τ s + 1), highest power first."""
    num, den = c.polynomials()
    q = np.polymul(den, [tau, 1.0]) if tau > 0 else np.asarray(den, dtype=float)
    q = np.trim_zeros(q, "f")
    return num, q, np.polyadd(np.polymul([M, 0.0, 0.0], q), num)


def is_stable(c, M: float, tau: float, period: float, omega: float) -> tuple[bool, str]:
    """(stable, what fails) of ``c``: continuous with the lag, then sampled at ``period`` s
    (the law discretised with its Tustin map prewarped at ``omega`` rad/s)."""
    if np.max(np.roots(closed_polynomials(c, M, tau)[2]).real) >= 0.0:
        return False, "unstable in continuous time"
    rho = sampled_radius(discrete_axis_law(*c.polynomials(), period, omega), M, period)
    if not rho < 1.0:
        return False, f"unstable when sampled at {1.0 / period:g} Hz (spectral radius {rho:.4g})"
    return True, ""


_MEMO: dict = {}        # (repr(design), axis, omega) → the result (the search is ~0.1–1 s)
_MEMO_SIZE = 64


def sensitivity_peak(c, M: float, tau: float, omega: float, delay: float = 0.0) -> float:
    """M_s = max |1/(1 + L(jω))| of ``c``'s loop L = n_C e^{−jω·delay}/(M s² q), on 4,001
    log-spaced points from 10⁻³ to 10³ times ``omega`` (rad/s) and the jω-axis zeros of q
    excluded: the search's criterion (the comparison reports the exact value), dimensionless.
    ``delay`` (s) is the controller's sample-and-hold T/2, as the vehicle's loop has it
    (:func:`vdva_design.analysis.vehicle_loop.vehicle_loop`)."""
    num, q, _char = closed_polynomials(c, M, tau)
    s = 1j * np.geomspace(omega * 1e-3, omega * 1e3, 4001)
    plant = M * s * s * np.polyval(q, s)
    return float(np.max(np.abs(plant / (plant + np.polyval(num, s) * np.exp(-s * delay)))))


def stable_baselines(design: Design, axis: str, omega: float) -> dict[str, Retuned]:
    """Every baseline of :data:`BASELINES` on ``axis``, its frequency-selective term at
    ``omega`` (rad/s), at the fair tuning or the nearest stable one (see the module notes)."""
    key = (repr(design), axis, float(omega))
    if key not in _MEMO:
        if len(_MEMO) >= _MEMO_SIZE:
            _MEMO.pop(next(iter(_MEMO)))
        _MEMO[key] = _search(design, axis, float(omega))
    return dict(_MEMO[key])


def _search(design: Design, axis: str, omega: float) -> dict[str, Retuned]:
    M, tau = design.vehicle.axis_inertia(axis), float(design.vehicle.motor_time_constant)
    period = 1.0 / design.controller.rate
    steps = math.ceil(math.log(RETUNE_RANGE) / math.log(RETUNE_RATIO))
    factors = [1.0] + [RETUNE_RATIO ** (s * k) for k in range(1, steps + 1) for s in (-1, 1)]
    out = {}
    for name in BASELINES:
        fair = _TUNERS[name](design, axis, omega, 1.0)
        ok, why = is_stable(fair, M, tau, period, omega)
        if ok:
            out[name] = Retuned(fair, 1.0, True)
            continue
        out[name] = Retuned(fair, 1.0, False, f"the fair tuning is {why}; no stable scale within "
                                            f"×{RETUNE_RANGE:g} of it")
        nearest = None
        for f in factors[1:]:
            c = _TUNERS[name](design, axis, omega, f)
            if not is_stable(c, M, tau, period, omega)[0]:
                continue
            nearest = nearest or (c, f)
            if sensitivity_peak(c, M, tau, omega, 0.5 * period) <= RETUNE_MS:
                out[name] = Retuned(c, f, True, f"the fair tuning is {why}; flown: its scale ×{f:.3g}, "
                                                f"the nearest stable one with M_s ≤ {RETUNE_MS:g}")
                break
        else:
            if nearest is not None:
                c, f = nearest
                out[name] = Retuned(c, f, True, f"the fair tuning is {why}; flown: its scale ×{f:.3g}, "
                                                f"the nearest stable one (none has M_s ≤ {RETUNE_MS:g})")
    return out
