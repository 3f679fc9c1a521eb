"""The vehicle-level plan of the tuners: attitude loops first, then position loops inside them.

Eqs. 15–16 turn the virtual controls of the x and y loops into attitude references
φ*, θ* that the attitude loops must follow much faster than the position loops move;
the design check requires the time-scale separation

    s = min |pole| of φ, θ  /  max |pole| of x, y   ≥   s_min = 5

(:data:`SEPARATION_MIN`, from the check's table :data:`vdva_design.analysis.thresholds.THRESHOLDS`).
A vehicle is therefore tuned in the cascade's order, with the separation a constraint of
the search and not a check after it:

1. the attitude axes φ, θ, ψ and z that carry absorbers, each at its own optimum
   (the decay ceiling where the bounds allow);
2. the attitude bandwidth ω_att: the smallest pole magnitude of the tuned φ, θ loops
   (:func:`attitude_bandwidth`); without attitude absorbers it is set from the
   position side, ``CASCADE_MARGIN``·s_min times the position loops' largest pole
   magnitude, inside the sampled-loop bound;
3. x and y with absorbers, under max |pole| ≤ ω_att/s_min (for one absorber this
   is feasible iff Ω ≤ ω_att/s_min: every N = 1 loop has a pole of magnitude ≥ Ω,
   since b1(c2 − Ω²) + b2(c1 − Ω²) = 0 forces one factor's c_i ≥ Ω², see
   :mod:`vdva_design.proofs.decay_ceiling`);
4. every axis without absorbers: a critically damped double pole (ζ = 1,
   β0 = Mω², β1 = 2Mω, :func:`pd_loop`) at its bandwidth — ω_att on φ, θ, ψ and
   ω_pos = ω_att/(``CASCADE_MARGIN``·s_min) on x, y, z — clipped to the user's bounds.

Every tuned loop, sampled at the controller rate, must keep a fraction of the decay rate
it is designed for (the *kept-decay rule*, :func:`keeps_decay`): with α the slowest decay
rate of the continuous loop and ρ the spectral radius of the sampled loop,

    −ln ρ / T  ≥  ``DECAY_KEPT_MIN``·α,  i.e.  ρ ≤ exp(−``DECAY_KEPT_MIN``·α·T),

T = 1/rate: sampled, the loop still decays at least a quarter as fast as designed (bound
``sampled_stability``). With a stated motor time constant τ_m
(``vehicle.motor_time_constant`` > 0) the same rule holds for the sampled loop with the
first-order motor lag ``tuner_lag_factor``·τ_m (:func:`motor_lag`; the check fails at τ_m;
bound ``motor_lag``). The rule is relative: a slow loop is not failed for being slow
(ρ = e^{−αT} → 1 as α → 0 whatever the lag), a fast one not passed for being fast. It is a
constraint of the absorber axes' search, a bandwidth cap of the PD axes
(:func:`lag_bandwidth`), and with the lag on φ, θ a floor on the pole magnitudes
(:func:`attitude_pole_floor`) so the slowed attitude loops still leave the x, y absorbers
their separation. Each tuned axis is verified afterwards against every constraint it was tuned under, and
with :func:`vdva_design.analysis.robustness.axis_robustness` against τ_m itself; one that
breaks a constraint says so in its note ("FAILS …") and in
:meth:`vdva_design.tuning.result.TuningResult.failures` (one line per axis, the numbers
and the binding constraint), and one that does not cover τ_m also fails the design check.

A PD axis is not pushed to its β1 ceiling: maximising its decay rate has no finite
optimum (α = β1/(2M) grows with β1), and a position loop that fast breaks the cascade.

Examples
--------
>>> loop = pd_loop(0.5, 10.0)
>>> loop.beta0, loop.beta1                       # (s + 10)² · M, M = 0.5 kg
(50.0, 10.0)
>>> position_bandwidth(100.0)                    # ω_att / (2 · 5)
10.0
"""

from __future__ import annotations

import math

import numpy as np

from vdva_design.analysis.checks import sampled_radius
from vdva_design.analysis.sampled_lag import sampled_lag_radius
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import AxisLoop

__all__ = [
    "CASCADE_MARGIN",
    "DECAY_KEPT_MIN",
    "LAG_FLOOR_MARGIN",
    "SEPARATION_MIN",
    "attitude_bandwidth",
    "attitude_pole_floor",
    "cluster_centroids",
    "default_attitude_bandwidth",
    "keeps_decay",
    "lag_bandwidth",
    "motor_lag",
    "pd_loop",
    "position_bandwidth",
    "position_pole_max",
    "sampled_decay",
]

#: Required ratio of attitude to position pole magnitudes: the design check's threshold
#: :attr:`vdva_design.analysis.thresholds.Thresholds.separation_min` (reason and units there).
SEPARATION_MIN = THRESHOLDS.separation_min
#: PD-only axes are placed this factor inside the separation, so the check holds with room.
CASCADE_MARGIN = 2.0
#: With a motor lag the attitude loops are held this factor above the slowest pole the
#: position absorbers force (:func:`attitude_pole_floor`).
LAG_FLOOR_MARGIN = 1.2
#: Least fraction of its continuous decay rate α a tuned loop keeps when sampled at the
#: controller rate, with and without the motor lag the tuners hold (:func:`keeps_decay`):
#: :attr:`vdva_design.analysis.thresholds.Thresholds.tuner_decay_kept_min` (reason there).
DECAY_KEPT_MIN = THRESHOLDS.tuner_decay_kept_min
#: The search keeps position poles this fraction inside ω_att/s_min (the check is "≥ s_min").
_POLE_MAX_SLACK = 0.99


def pd_loop(inertia: float, omega: float) -> AxisLoop:
    """The PD loop with a critically damped double pole at −ω: M s² + 2Mω s + Mω² = M(s + ω)².

    Parameters
    ----------
    inertia : float
        M: kg on x, y, z; kg·m² on φ, θ, ψ.
    omega : float
        Bandwidth (the pole magnitude), rad/s.
    """
    return AxisLoop(beta0=inertia * omega**2, beta1=2.0 * inertia * omega)


def attitude_bandwidth(poles_by_axis) -> float | None:
    """Smallest pole magnitude (rad/s) over the φ and θ loops given, or None if none is given.

    ``poles_by_axis`` maps an axis name to its closed-loop poles; only ``phi`` and
    ``theta`` count (Eqs. 15–16 feed only those).
    """
    mags = [float(np.min(np.abs(cluster_centroids(p)))) for a, p in poles_by_axis.items()
            if a in ("phi", "theta")]
    return min(mags) if mags else None


def cluster_centroids(poles, rel: float = 1e-3) -> np.ndarray:
    """``poles`` with every cluster of nearly equal poles replaced by the cluster's centroid.

    A root of multiplicity k is computed with an error ~ε^(1/k) (1e-4 for the quadruple
    pole of the N = 1 ceiling design), which depends on the last bits of the arithmetic;
    the centroid of the k computed roots is accurate to ~ε. Clusters join poles closer
    than ``rel``·|p|.

    >>> p = np.array([-5 + 1e-4, -5 - 1e-4, -5 + 1e-4j, -5 - 1e-4j, -20.0])
    >>> np.round(np.abs(cluster_centroids(p)), 12).tolist()
    [5.0, 5.0, 5.0, 5.0, 20.0]
    """
    poles = np.asarray(poles, dtype=complex)
    out = poles.copy()
    label = np.arange(len(poles))
    for i in range(len(poles)):            # single linkage, O(n²) on a handful of poles
        for j in range(i):
            if abs(poles[i] - poles[j]) <= rel * max(abs(poles[i]), abs(poles[j])):
                label[label == label[i]] = label[j]
    for k in np.unique(label):
        members = label == k
        out[members] = poles[members].mean()
    return out


def position_pole_max(omega_att: float) -> float:
    """Largest position-loop pole magnitude (rad/s) the separation allows, with 1 % slack."""
    return _POLE_MAX_SLACK * omega_att / SEPARATION_MIN


def position_bandwidth(omega_att: float) -> float:
    """Bandwidth (rad/s) of a position axis without absorbers: ω_att/(CASCADE_MARGIN·s_min)."""
    return omega_att / (CASCADE_MARGIN * SEPARATION_MIN)


def default_attitude_bandwidth(rate: float, position_max: float | None) -> float:
    """ω_att (rad/s) when no attitude loop carries an absorber.

    ``CASCADE_MARGIN``·s_min times the largest position pole magnitude when the
    position loops are already tuned (they carry absorbers), else a hundredth of the
    sampling frequency 2π·rate (62.8 rad/s at 1 kHz), a bandwidth the sampled loop
    holds with a wide margin (the default β1 bound allows up to 2π·rate/20).

    >>> round(default_attitude_bandwidth(1000.0, None), 2)
    62.83
    >>> default_attitude_bandwidth(1000.0, 5.0)
    50.0
    """
    if position_max is not None:
        return CASCADE_MARGIN * SEPARATION_MIN * position_max
    return 2.0 * math.pi * rate / 100.0


def motor_lag(design) -> float | None:
    """The motor lag the tuners hold, s: ``tuner_lag_factor``·τ_m, None when τ_m = 0.

    (:attr:`vdva_design.analysis.thresholds.Thresholds.tuner_lag_factor`, reason there.)
    """
    tau_m = float(design.vehicle.motor_time_constant)
    return THRESHOLDS.tuner_lag_factor * tau_m if tau_m > 0 else None


def attitude_pole_floor(design) -> float | None:
    """Least pole magnitude (rad/s) of φ, θ that leaves the x, y absorbers room, or None.

    Every N = 1 loop has a pole of magnitude ≥ Ω (module notes), so x, y with
    absorbers need ω_att ≥ s_min·max Ω_k/0.99; the attitude loops are held
    ``LAG_FLOOR_MARGIN`` above that. Used only with a motor lag, which otherwise pulls
    the attitude poles down towards the position loops (the decay-optimal lag-tolerant
    loop has a real pole at its decay rate). None when x, y carry no absorber.
    """
    omegas = [ab.omega for a in ("x", "y") for ab in design.axes[a].absorbers]
    if not omegas:
        return None
    return LAG_FLOOR_MARGIN * SEPARATION_MIN * max(omegas) / _POLE_MAX_SLACK


def sampled_decay(design, axis: str, lag: float | None = None) -> float:
    """Decay rate of ``axis``'s loop sampled at the controller rate, −ln ρ · rate, 1/s.

    ρ is the spectral radius of the one-period map: without ``lag``
    :func:`vdva_design.analysis.checks.sampled_radius`, with a first-order motor lag
    ``lag`` (s) :func:`vdva_design.analysis.sampled_lag.sampled_lag_radius`. ≤ 0: unstable;
    ``inf`` when ρ = 0.
    """
    rho = sampled_radius(design, axis) if lag is None else sampled_lag_radius(design, axis, lag)
    return math.inf if rho <= 0.0 else -math.log(rho) * float(design.controller.rate)


def keeps_decay(design, axis: str, alpha: float, lag: float | None = None, *,
                slack: float = 1e-6) -> bool:
    """The kept-decay rule (module notes): sampled (with ``lag``, s, if given), ``axis``'s
    loop decays at least at ``DECAY_KEPT_MIN``·``alpha`` (α in 1/s, the continuous loop's),
    to ``slack`` relative (the search's own tolerance, so what it accepts is not failed)."""
    return bool(sampled_decay(design, axis, lag) >= DECAY_KEPT_MIN * alpha * (1.0 - slack))


def lag_bandwidth(design, axis: str, omega: float, lag: float | None) -> float:
    """The largest ω ≤ ``omega`` (rad/s) whose PD double pole (:func:`pd_loop`) keeps its decay.

    The kept-decay rule (:func:`keeps_decay`, α = ω) sampled at the controller rate, and
    with the motor ``lag`` (s) when given. The kept fraction falls as ω grows (ωT and ωλ
    grow) and tends to 1 as ω → 0, so the answer is the rule's boundary, found by halving
    ω until the rule holds and bisecting (relative width 1e-6); ``omega`` itself when it
    holds there. No speed floor: a slow loop keeps its decay whatever the lag.
    """
    M = design.vehicle.axis_inertia(axis)

    def ok(w: float) -> bool:
        trial = design.with_axes({**design.axes, axis: pd_loop(M, w)})
        return keeps_decay(trial, axis, w) and (lag is None or keeps_decay(trial, axis, w, lag))

    if ok(omega):
        return omega
    lo, hi = omega / 2.0, omega
    while not ok(lo):
        lo, hi = lo / 2.0, lo
    while hi - lo > 1e-6 * hi:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo
