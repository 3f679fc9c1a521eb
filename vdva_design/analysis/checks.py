"""The design check: is a design stable, robust and implementable? Used by every later stage.

Per axis (the linear error loop M ë = v + f of Eq. 14, polynomial Eq. 17):

* closed-loop poles (eigenvalues of the loop's state matrix), their damping
  ratios and the slowest decay rate, against the proved ceiling (Ω for N = 1,
  :func:`vdva_design.proofs.decay_ceiling.prove_decay_ceiling` on the axis' own polynomial; N = 2,
  :func:`vdva_design.proofs.two_absorber_ceiling.two_absorber_ceiling`);
* the Hurwitz verdict twice (:mod:`vdva_design.analysis.hurwitz_verdicts`): from the symbolic
  Routh–Hurwitz determinants of the model's characteristic polynomial evaluated in
  exact rationals, and from the numeric poles — they must agree;
* gain, phase, stability and disk margins of the loop the vehicle has, broken at the plant
  input: the model's C(s)/(M s²) with the stated motor lag 1/(τ_m s + 1) and the
  sample-and-hold's exact delay T/2 (:func:`vdva_design.analysis.vehicle_loop.lagged_margins`,
  the computation of ``vdva compare`` too), over every crossover, for any N;
* rejection depth at each Ω_k — the attenuation |G_PD(jΩ)|/|G(jΩ)| of
  disturbance-to-error against the same loop without absorbers — and the band
  around Ω_k where that attenuation is ≥ 20 dB (the mistuning a design tolerates);
* the sampled loop at the controller rate: plant (double integrator) with
  zero-order hold, absorbers stepped exactly (e^{AT}, poles at e^{±jΩT}).

And across axes, the time-scale separation of the attitude loops (φ, θ) over
the position loops (x, y) that Eqs. 15–16 rely on: the smallest pole magnitude of
φ, θ over the largest of x, y.

Hard checks (``failures``): Hurwitz (both verdicts), verdict agreement, positive
phase and stability margins (of the vehicle's loop), rejection ≥ 20 dB at every Ω_k,
sampled-loop stability, separation ≥ 5. Quality notes (``warnings``): phase margin < 30°,
stability margin < 0.5 (the vehicle's loop), damping < 0.1, decay < 10 % of the ceiling.

And per axis the robustness to the actuators (:mod:`vdva_design.analysis.robustness`): the
delay margin with τ_m (``vehicle.motor_time_constant``), what the hold's T/2 leaves of it,
and the largest τ_m the loop tolerates (``tau_limit``), with absorbers and for the PD
baseline. A stated τ_m (> 0) ≥ ``tau_limit`` fails; with τ_m = 0 a note names the weakest
axis' limit. The limits are :class:`vdva_design.analysis.thresholds.Thresholds` (units and
reasons there); :func:`check_design` applies :data:`~vdva_design.analysis.thresholds.THRESHOLDS`.

Examples
--------
>>> from vdva_design.design import paper_design
>>> chk = check_design(paper_design())
>>> chk.passed, round(chk.axes["x"].decay_rate, 4)
(True, 0.1677)
>>> round(chk.separation, 1)
11.2
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from vdva_design.analysis.adaptive_range import moving_failures, moving_ranges
from vdva_design.analysis.baseline_compare import VdvaAxis
from vdva_design.analysis.disk_margins import NO_DISK, DiskMargins
from vdva_design.analysis.hurwitz_verdicts import axis_verdicts
from vdva_design.analysis.linear_loop import axis_transfer, loop_matrices
from vdva_design.analysis.margins import Margins
from vdva_design.analysis.peak_effort import peak_effort
from vdva_design.analysis.robustness import MODEL, axis_robustness, lag_failure, lag_note, ms
from vdva_design.analysis.thresholds import THRESHOLDS, Thresholds
from vdva_design.analysis.vehicle_loop import VehicleLoop, lagged_disk_margins, lagged_margins, vehicle_loop
from vdva_design.design import AXES, Design
from vdva_design.model.absorber_zoh import absorber_zoh_matrix
from vdva_design.proofs.two_absorber_ceiling import ceiling_proved, decay_ceiling

__all__ = [
    "NOTCH_CAP_DB",
    "AxisCheck",
    "DesignCheck",
    "attenuation_db",
    "check_design",
    "sampled_radius",
]

#: Rejection depths are reported up to this value, dB (an exact notch is infinite).
NOTCH_CAP_DB = 300.0


@dataclass(frozen=True)
class AxisCheck:
    """Check results of one axis (see the module notes for each item).

    Attributes
    ----------
    axis : str
        One of :data:`~vdva_design.design.AXES`.
    poles : ndarray of complex
        Closed-loop poles of the axis' error loop (eigenvalues of its state matrix),
        1/s, sorted by real then imaginary part; 2 + 2N of them for N absorbers.
    decay_rate, damping : float
        Slowest decay rate −max Re p, 1/s (negative if unstable); smallest damping ratio
        −Re p/|p| over the poles, dimensionless.
    natural_frequencies : ndarray of float
        |p| of each pole, rad/s, in the order of ``poles``.
    ceiling : float or None
        Proved ceiling on ``decay_rate``, 1/s (Ω for N = 1, the N = 2 bound of
        :mod:`vdva_design.proofs.two_absorber_ceiling`); None for N = 0 (no ceiling) and N ≥ 3 (none proved).
    ceiling_proved : bool or None
        Whether the SymPy proof behind ``ceiling`` verified; None when there is no ceiling.
    omegas : tuple of float
        The absorber frequencies Ω_k of the axis, rad/s.
    hurwitz_symbolic, hurwitz_numeric : bool
        Every symbolic Routh–Hurwitz determinant, in exact rationals at the design's
        numbers, is positive; every pole in ``poles`` has Re p < 0.
    hurwitz_determinants : tuple of float
        Those determinants Δ_1 … Δ_n, evaluated (units: products of the coefficients).
    margins : Margins
        Gain (dimensionless factor), phase (degrees) and stability (dimensionless)
        margins of the vehicle's loop broken at the plant input (the motor lag τ_m and the
        hold's delay T/2: :attr:`DesignCheck.loop`), crossovers in rad/s.
    rejection_db : tuple of float
        Attenuation of disturbance-to-error at each Ω_k against the same loop without
        absorbers, dB, capped at :data:`NOTCH_CAP_DB` (an exact notch is infinite).
    band_20db : tuple of (float, float)
        Per Ω_k, the interval (lo, hi), rad/s, where the attenuation is at least
        ``Thresholds.rejection_min_db`` (20 dB); (Ω_k, Ω_k) when Ω_k itself falls short.
    sampled_stable, sampled_radius : bool, float
        The loop sampled at the controller rate is stable: its spectral radius
        (:func:`sampled_radius`, dimensionless) is below 1.
    effort : float
        Peak |v| in the paper's disturbed hover, N on x, y, z and N·m on φ, θ, ψ
        (:func:`vdva_design.analysis.peak_effort.peak_effort`); ``inf`` when the loop is unstable.
    disk : DiskMargins
        Symmetric disk margin α and its gain (factors) and phase (degrees) margins of the
        same loop as ``margins`` (:mod:`vdva_design.analysis.disk_margins`);
        :data:`~vdva_design.analysis.disk_margins.NO_DISK` (α = 0) when it is unstable.
    """

    axis: str
    poles: np.ndarray
    decay_rate: float
    damping: float
    natural_frequencies: np.ndarray
    ceiling: float | None
    ceiling_proved: bool | None
    omegas: tuple[float, ...]
    hurwitz_symbolic: bool
    hurwitz_numeric: bool
    hurwitz_determinants: tuple[float, ...]
    margins: Margins
    rejection_db: tuple[float, ...]
    band_20db: tuple[tuple[float, float], ...]
    sampled_stable: bool
    sampled_radius: float
    effort: float
    motor_time_constant: float = 0.0
    delay_margin: float = math.nan
    delay_margin_left: float = math.nan
    delay_margin_pd: float = math.nan
    tau_limit: float = math.nan
    tau_limit_pd: float = math.nan
    disk: DiskMargins = NO_DISK

    @property
    def lag_covered(self) -> bool:
        """True iff the loop is stable with the vehicle's motor lag: τ_m < ``tau_limit``
        (:meth:`vdva_design.analysis.robustness.AxisRobustness.covers`); True when τ_m = 0."""
        return not self.motor_time_constant > 0 or bool(self.motor_time_constant < self.tau_limit)

    @property
    def hurwitz_agree(self) -> bool:
        """True iff the symbolic and numeric Hurwitz verdicts agree."""
        return self.hurwitz_symbolic == self.hurwitz_numeric

    def failures(self, thresholds: Thresholds = THRESHOLDS) -> list[str]:
        """Human-readable failed hard checks of this axis, against ``thresholds``."""
        a, out, rejection_min_db = self.axis, [], thresholds.rejection_min_db
        if not self.hurwitz_symbolic:
            out.append(f"{a}: not Hurwitz (Routh–Hurwitz determinants "
                       f"{', '.join(f'{d:.3g}' for d in self.hurwitz_determinants)})")
        if not self.hurwitz_numeric:
            out.append(f"{a}: unstable pole, max Re = {-self.decay_rate:.4g} 1/s")
        if not self.hurwitz_agree:
            out.append(f"{a}: symbolic and numeric Hurwitz verdicts disagree "
                       "(a pole within rounding of the imaginary axis)")
        m = self.margins
        if not (m.phase_margin > 0 and m.stability_margin > 0):
            out.append(f"{a}: no stability margin with the motor lag τ_m = {ms(self.motor_time_constant)} "
                       f"and the hold's T/2 = {ms(m.delay)} (phase margin {m.phase_margin:.3g}°, "
                       f"|1 + L| ≥ {m.stability_margin:.3g})")
        for w, depth in zip(self.omegas, self.rejection_db, strict=True):
            if not depth >= rejection_min_db:
                out.append(f"{a}: rejection at Ω = {w:g} rad/s only {depth:.3g} dB "
                           f"(< {rejection_min_db:g} dB)")
        if self.ceiling_proved is False:
            out.append(f"{a}: the SymPy proof of the decay-rate ceiling did not verify")
        if not self.sampled_stable:
            out.append(f"{a}: sampled loop unstable at the controller rate "
                       f"(spectral radius {self.sampled_radius:.6g})")
        line = lag_failure(a, self.motor_time_constant, self.tau_limit, self.tau_limit_pd)
        if line:
            out.append(line)
        return out

    def warnings(self, thresholds: Thresholds = THRESHOLDS) -> list[str]:
        """Quality notes that do not fail the check (the soft ``thresholds``)."""
        a, out, t, m = self.axis, [], thresholds, self.margins
        loop = f" (with τ_m = {ms(self.motor_time_constant)} and the hold's T/2 = {ms(m.delay)})"
        if self.hurwitz_numeric:
            if m.phase_margin < t.phase_margin_min_deg:
                out.append(f"{a}: phase margin {m.phase_margin:.3g}° < {t.phase_margin_min_deg:g}°{loop}")
            if m.stability_margin < t.stability_margin_min:
                out.append(f"{a}: stability margin |1 + L| ≥ {m.stability_margin:.3g} "
                           f"< {t.stability_margin_min:g}{loop}")
            if self.damping < t.damping_min:
                out.append(f"{a}: damping ratio {self.damping:.3g} < {t.damping_min:g}")
            if self.ceiling and self.decay_rate < t.decay_fraction_min * self.ceiling:
                out.append(f"{a}: slowest decay rate {self.decay_rate:.3g} 1/s (e-fold "
                           f"{1 / self.decay_rate:.3g} s) is {100 * self.decay_rate / self.ceiling:.2g} %"
                           f" of the ceiling {self.ceiling:g} 1/s")
        line = lag_note(a, self.motor_time_constant, self.tau_limit, t.motor_lag_factor_min)
        if line:
            out.append(line)
        return out


@dataclass(frozen=True)
class DesignCheck:
    """All checks of a design: per-axis results and the cross-axis separation.

    Attributes
    ----------
    design : Design
    axes : dict of AxisCheck
        Per axis name.
    separation : float
        min |pole| of φ, θ divided by max |pole| of x, y, dimensionless.
    thresholds : Thresholds
        The table the results were judged against (units and reasons there).
    rate : float
        Controller rate used for the sampled loop, Hz.
    moving : tuple of MovingRange
        The declared ranges of the absorbers that follow the rotor speed
        (:mod:`~vdva_design.analysis.adaptive_range`); empty without them.
    """

    design: Design
    axes: dict[str, AxisCheck]
    separation: float
    thresholds: Thresholds = THRESHOLDS
    rate: float = 1000.0
    moving: tuple = ()

    @property
    def loop(self) -> VehicleLoop:
        """What the margins include beside the model: the motor lag and the hold's T/2."""
        return vehicle_loop(self.design)

    @property
    def separation_min(self) -> float:
        """Required :attr:`separation` (``thresholds.separation_min``), dimensionless."""
        return self.thresholds.separation_min

    @property
    def rejection_min_db(self) -> float:
        """Required attenuation at each Ω_k (``thresholds.rejection_min_db``), dB."""
        return self.thresholds.rejection_min_db

    def failures(self) -> list[str]:
        """Every failed hard check, one line each; empty iff :attr:`passed`."""
        out = [f for a in AXES for f in self.axes[a].failures(self.thresholds)] + moving_failures(self.moving)
        if not self.separation >= self.separation_min:
            out.append(f"time-scale separation of attitude over position loops is "
                       f"{self.separation:.3g} (< {self.separation_min:g})")
        return out

    def warnings(self) -> list[str]:
        """Quality notes, one line each; with τ_m not stated (0) the last names the weakest
        axis' largest tolerated τ_m, so a user sees what the actuators must do."""
        out = [w for a in AXES for w in self.axes[a].warnings(self.thresholds)]
        if not self.design.vehicle.motor_time_constant > 0:
            weak, c = self.weakest_axis, self.axes[self.weakest_axis]
            out.append(f"vehicle.motor_time_constant is not stated (0: ideal actuators); the "
                       f"weakest axis, {weak}, stays stable only for a motor time constant below "
                       f"{ms(c.tau_limit)} (PD baseline {ms(c.tau_limit_pd)}; {MODEL})")
        return out

    @property
    def weakest_axis(self) -> str:
        """The axis with the smallest ``tau_limit`` (the first in AXES order on a tie)."""
        return min(AXES, key=lambda a: (self.axes[a].tau_limit, AXES.index(a)))

    @property
    def passed(self) -> bool:
        """True iff no hard check fails."""
        return not self.failures()


# --------------------------------------------------------------------------- public

def check_design(design: Design, *, thresholds: Thresholds = THRESHOLDS) -> DesignCheck:
    """Run every check on ``design``.

    Parameters
    ----------
    design : Design
    thresholds : Thresholds
        The hard and soft limits (:class:`vdva_design.analysis.thresholds.Thresholds`: required
        separation, rejection depth in dB — also the level of the band edges — and
        the quality-note levels).

    Returns
    -------
    DesignCheck
    """
    axes = {a: _check_axis(design, a, thresholds.rejection_min_db) for a in AXES}
    att = min(float(np.min(np.abs(axes[a].poles))) for a in ("phi", "theta"))
    pos = max(float(np.max(np.abs(axes[a].poles))) for a in ("x", "y"))
    return DesignCheck(design=design, axes=axes, separation=att / pos, thresholds=thresholds,
                       rate=design.controller.rate, moving=moving_ranges(design))


# --------------------------------------------------------------------------- per axis

def _check_axis(design: Design, axis: str, rejection_min_db: float) -> AxisCheck:
    loop = design.axes[axis]
    A, _B, _C = loop_matrices(design, axis)
    poles = np.linalg.eigvals(A)
    poles = poles[np.lexsort((poles.imag, poles.real))]
    mags = np.abs(poles)
    decay = float(-np.max(poles.real))
    damping = float(np.min(-poles.real / np.where(mags > 0, mags, 1.0)))
    symbolic, numeric, dets = axis_verdicts(design, axis, poles)
    omegas = tuple(a.omega for a in loop.absorbers)
    depth, bands = _rejection(design, axis, omegas, rejection_min_db)
    radius = sampled_radius(design, axis)
    ceiling = decay_ceiling(design, axis)
    tau_m = float(design.vehicle.motor_time_constant)
    rob = axis_robustness(design, axis, motor_time_constant=tau_m)
    vdva, M, loop_v = VdvaAxis(design, axis), design.vehicle.axis_inertia(axis), vehicle_loop(design)
    stable = numeric and tau_m < rob.tau_max          # with τ_m and the exact T/2 (robustness)
    return AxisCheck(
        axis=axis, poles=poles, decay_rate=decay, damping=damping, natural_frequencies=mags,
        ceiling=ceiling, ceiling_proved=ceiling_proved(design, axis), omegas=omegas,
        hurwitz_symbolic=symbolic, hurwitz_numeric=numeric, hurwitz_determinants=dets,
        margins=lagged_margins(vdva, M, loop_v),
        rejection_db=depth, band_20db=bands, sampled_stable=bool(radius < 1.0),
        sampled_radius=radius, effort=peak_effort(design, axis) if numeric else math.inf,
        motor_time_constant=tau_m, delay_margin=rob.delay_margin,
        delay_margin_left=rob.delay_margin_left, delay_margin_pd=rob.delay_margin_pd,
        tau_limit=rob.tau_limit, tau_limit_pd=rob.tau_limit_pd,
        disk=lagged_disk_margins(vdva, M, loop_v) if stable else NO_DISK)


def attenuation_db(design: Design, axis: str, *, cap: float | None = NOTCH_CAP_DB):
    """20 log10 |G_PD(jω) / G(jω)| (dB) as a function of ω (rad/s), at most ``cap`` dB.

    The attenuation of disturbance-to-error by the absorbers against the same gains
    without them (the PD baseline); ``cap=None`` leaves an exact notch infinite.
    """
    G = axis_transfer(design, axis)
    G_pd = axis_transfer(design.without_absorbers(), axis)
    ceiling = math.inf if cap is None else cap

    def att(w):
        g = np.abs(G(1j * np.asarray(w, dtype=float)))
        g_pd = np.abs(G_pd(1j * np.asarray(w, dtype=float)))
        with np.errstate(divide="ignore"):
            return np.minimum(20.0 * np.log10(g_pd / g), ceiling)

    return att


def _rejection(design: Design, axis: str, omegas: tuple[float, ...], level: float):
    if not omegas:
        return (), ()
    att = attenuation_db(design, axis)
    depth = tuple(float(att(w)) for w in omegas)
    bands = []
    for w0 in omegas:
        if att(w0) < level:
            bands.append((w0, w0))
            continue
        edges = []
        for direction in (-1.0, 1.0):
            grid = w0 * np.geomspace(1.0, 1e3, 3000) ** direction
            vals = att(grid) - level
            below = np.flatnonzero(vals < 0)
            if not below.size:
                edges.append(float(grid[-1]))
                continue
            k = int(below[0])
            edges.append(float(brentq(lambda x: float(att(x)) - level, grid[k - 1], grid[k],
                                      xtol=1e-12 * w0)))
        bands.append((min(edges), max(edges)))
    return depth, tuple(bands)


def sampled_radius(design: Design, axis: str) -> float:
    """Spectral radius of the loop of ``axis`` sampled at the controller rate (< 1: stable).

    Plant (e, ė) with v held over T: exact ZOH of the double integrator. Each
    absorber with e held: :func:`vdva_design.model.absorber_zoh.absorber_zoh_matrix` (exact
    e^{AT}); v_k = K z_k with K the v row of the model's loop.
    """
    A, _B, C = loop_matrices(design, axis)
    T = 1.0 / design.controller.rate
    n = A.shape[0]
    M = design.vehicle.axis_inertia(axis)
    plant = np.zeros((3, 3))
    plant[0, 1] = 1.0
    plant[1, 2] = 1.0 / M
    E = expm(plant * T)
    Ad, Bd = E[:2, :2], E[:2, 2]
    K = C[1]
    Phi = np.zeros((n, n))
    Phi[:2, :2] = Ad
    Phi[:2, :] += np.outer(Bd, K)
    for k, ab in enumerate(design.axes[axis].absorbers):
        i = 2 + 2 * k
        Z = absorber_zoh_matrix(ab.omega, T)           # columns (η, η̇, e)
        Phi[i:i + 2, i:i + 2] += Z[:, :2]
        Phi[i:i + 2, 0] += Z[:, 2]
    return float(np.max(np.abs(np.linalg.eigvals(Phi))))

