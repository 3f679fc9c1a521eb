r"""The loop the vehicle has around an axis law: its margins are the ones every verdict reports.

The model's loop of one axis is L(s) = C(s)/(M s²) (:mod:`vdva_design.analysis.margins`):
thrust that follows the command at once and continuously. The vehicle adds, in series,

* the rotors' speed loop, the first-order lag 1/(τ_m s + 1) of the stated motor time
  constant τ_m (``vehicle.motor_time_constant``; 0: not stated, ideal actuators);
* the controller's sample-and-hold at rate 1/T: the zero-order hold (1 − e^{−sT})/(sT) has
  the phase −ωT/2 exactly, so it enters as the pure delay T/2 (``controller.rate``);
* a measurement delay, when the design states one. The design states none: a ``Design``
  carries no sensor latency (a scenario's plant may delay the measurement by whole periods,
  ``PlantSpec.delay_samples``, but that is a test condition, not part of the design), so
  :attr:`VehicleLoop.measurement_delay` is 0 and the texts say so.

Hence, with C = n_C/d_C and q = d_C·(τ_m s + 1),

    L_v(s) = n_C(s) e^{−s T_d} / (M s² q(s)),   T_d = T/2 + measurement delay.

The rational part is written N(s) D(−s) / (D(s) D(−s)), whose denominator is even, as
:func:`~vdva_design.analysis.margins.polynomial_margins` requires (:func:`lagged_polynomials`);
the delay is evaluated exactly there (L(jω) rotated by −ωT_d on the margin grid, no Padé
approximation), and so in the disk margins (:mod:`vdva_design.analysis.disk_margins`).

:func:`lagged_margins` is the one function behind the design check's margins
(:func:`vdva_design.analysis.checks.check_design`, ``AxisCheck.margins``) and the linear
comparison's (:func:`vdva_design.analysis.baseline_compare.linear_comparison`), so the two
agree to the last digit on the same loop.

Examples
--------
>>> from vdva_design.design import paper_design
>>> from vdva_design.analysis.baseline_compare import VdvaAxis
>>> d = paper_design()
>>> loop = vehicle_loop(d)
>>> loop.describe()
'the 0.5 ms sample-and-hold (no motor lag stated; the design states no measurement delay)'
>>> m = lagged_margins(VdvaAxis(d, "x"), d.vehicle.axis_inertia("x"), loop)
>>> round(m.phase_margin, 2), round(m.crossover, 2)     # 8.24° of the model's loop, less ω_c T/2
(8.04, 7.12)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vdva_design.analysis.disk_margins import DiskMargins, polynomial_disk_margins
from vdva_design.analysis.margins import LoopPolynomials, Margins, polynomial_margins
from vdva_design.analysis.robustness import ms
from vdva_design.design import Design

__all__ = ["VehicleLoop", "lagged_disk_margins", "lagged_margins", "lagged_polynomials",
           "vehicle_loop"]


@dataclass(frozen=True)
class VehicleLoop:
    """What the vehicle puts in series with an axis law (see the module notes).

    Attributes
    ----------
    motor_time_constant : float
        τ_m, s (0: none).
    hold_delay : float
        T/2, s: the sample-and-hold's delay (0: a continuous controller).
    measurement_delay : float
        s: the measurement delay the design states (a ``Design`` states none: 0).
    """

    motor_time_constant: float
    hold_delay: float
    measurement_delay: float = 0.0

    @property
    def delay(self) -> float:
        """T_d = ``hold_delay`` + ``measurement_delay``, s: the pure delay in the loop."""
        return self.hold_delay + self.measurement_delay

    def describe(self) -> str:
        """The loop in words, e.g. 'the 30 ms motor lag and the 0.5 ms sample-and-hold (…)'."""
        parts = []
        if self.motor_time_constant > 0:
            parts.append(f"the {ms(self.motor_time_constant)} motor lag")
        if self.hold_delay > 0:
            parts.append(f"the {ms(self.hold_delay)} sample-and-hold")
        if self.measurement_delay > 0:
            parts.append(f"the {ms(self.measurement_delay)} measurement delay")
        text = " and ".join(parts) if parts else "no lag or delay"
        notes = [] if self.motor_time_constant > 0 else ["no motor lag stated"]
        if not self.measurement_delay > 0:
            notes.append("the design states no measurement delay")
        return f"{text} ({'; '.join(notes)})"


def vehicle_loop(design: Design, *, motor_time_constant: float | None = None,
                 hold: bool = True) -> VehicleLoop:
    """The :class:`VehicleLoop` of ``design``: its τ_m (or ``motor_time_constant``, s) and,
    with ``hold``, T/2 of ``controller.rate``."""
    tau = design.vehicle.motor_time_constant if motor_time_constant is None else motor_time_constant
    if isinstance(tau, bool) or not (math.isfinite(float(tau)) and float(tau) >= 0.0):
        raise ValueError(f"motor_time_constant must be a finite number ≥ 0 s, got {tau!r}")
    half = 0.5 / float(design.controller.rate) if hold else 0.0
    return VehicleLoop(motor_time_constant=float(tau), hold_delay=half)


def lagged_polynomials(c, M: float, tau: float) -> LoopPolynomials:
    """L = n_C/(M s² d_C (τ s + 1)) of controller ``c`` as :class:`LoopPolynomials`.

    Parameters
    ----------
    c
        A controller: ``polynomials()`` → (n_C, d_C), highest power first, v = −C e; and
        ``jw_frequencies``, the poles of C on the jω axis, rad/s.
    M : float
        The axis' mass or inertia, kg or kg·m².
    tau : float
        The first-order lag in series, s (0: none).

    Returns
    -------
    LoopPolynomials
        In ζ = s/ω0, ω0 the geometric mean of the loop's smallest and largest pole, zero
        and jω-pole magnitudes; made even by D(−ζ) (module notes).
    """
    num, den_c = (np.asarray(p, dtype=float) for p in c.polynomials())
    q = np.trim_zeros(np.polymul(den_c, [tau, 1.0]) if tau > 0 else den_c, "f")
    den = np.polymul([M, 0.0, 0.0], q)
    roots = np.concatenate([np.roots(num), np.roots(den)]) if len(num) > 1 else np.roots(den)
    feats = {float(abs(r)) for r in roots if abs(r) > 0} | set(c.jw_frequencies)
    feats = {f for f in feats if math.isfinite(f) and f > 0} or {1.0}
    w0 = math.sqrt(min(feats) * max(feats))
    low_n = num[::-1] * w0 ** np.arange(len(num))                   # ζ, lowest first
    low_d = den[::-1] * w0 ** np.arange(len(den))
    mirror = low_d * (-1.0) ** np.arange(len(low_d))                 # D(−ζ)
    n_e = np.polynomial.polynomial.polymul(low_n, mirror)
    d_e = np.polynomial.polynomial.polymul(low_d, mirror)
    n_e = np.concatenate([n_e, np.zeros(len(d_e) - len(n_e))])
    d_e[1::2] = 0.0                                    # exactly even (odd terms cancel)
    norm = float(np.max(np.abs(d_e)))
    return LoopPolynomials(num=n_e / norm, den=d_e / norm, scale=w0,
                           omegas=tuple(c.jw_frequencies),
                           features=tuple(sorted(feats | {w0})))


def lagged_margins(c, M: float, loop: VehicleLoop) -> Margins:
    """The margins of controller ``c`` (see :func:`lagged_polynomials`) in ``loop``:
    L_v = n_C e^{−sT_d}/(M s² d_C (τ_m s + 1)), the delay exact (module notes).

    Returns
    -------
    Margins
        ``delay`` is ``loop.delay``; :attr:`~vdva_design.analysis.margins.Margins.delay_left`
        the further delay the loop tolerates.
    """
    lp = lagged_polynomials(c, M, loop.motor_time_constant)
    return polynomial_margins(lp, loop.delay)


def lagged_disk_margins(c, M: float, loop: VehicleLoop) -> DiskMargins:
    """The symmetric disk margins of the same loop as :func:`lagged_margins` (exact delay);
    valid for a closed-loop-stable loop (the caller knows: :data:`~vdva_design.analysis.
    disk_margins.NO_DISK` otherwise)."""
    lp = lagged_polynomials(c, M, loop.motor_time_constant)
    return polynomial_disk_margins(lp, loop.delay)
