"""The linear comparison of vdva's axis loop with the baselines of :mod:`baseline_designs`.

Every controller C(s) (v = −C e) closes the same loop on the linearised axis M ë = v + f,
optionally through the actuator lag 1/(τ_m s + 1). With C = n_C/d_C and q = d_C·(τ_m s + 1):

    L(s) = n_C / (M s² q),   E/F(s) = q / (M s² q + n_C)   (m/N or rad/(N·m)),

and the closed-loop poles are the roots of M s² q + n_C. The margins are those of the
loop the vehicle has, L(s) e^{−sT/2} with the controller's sample-and-hold (T = 1/rate):
:func:`vdva_design.analysis.vehicle_loop.lagged_margins`, the one function behind the design
check's margins too, so vdva's row and the check agree exactly. The delay margin is the
further delay that loop tolerates, min_i ((PM_i + ω_i T/2) mod 360°)/ω_i − T/2 over the
gain crossovers ω_i (:attr:`~vdva_design.analysis.margins.Margins.delay_left`; 0 if the
loop is unstable with the lag, or with the hold's delay). The poles, ``stable`` and the
attenuations are of the continuous loop with the lag (no hold).
The attenuation at ω is 20 log10(|E/F(jω)| / |E/F_PD(jω)|), dB, against vdva's
absorbers-off PD on the same lag; below −200 dB (the residue of rounding at a
transmission zero, e.g. the internal model of an absorber) it is reported as −∞.

Examples
--------
>>> from vdva_design.design import paper_design
>>> rows = linear_comparison(paper_design(), "x", controllers=["pid"])
>>> [r.name for r in rows]
['vdva', 'vdva-pd', 'pid']
>>> rows[0].attenuation_db, all(r.stable for r in rows)
(-inf, True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from vdva_design.analysis.baseline_designs import (
    BAND_SPAN,
    BASELINES,
    FAIRNESS,
    Pid,
    fair_crossover,
    loop_crossover,
)
from vdva_design.analysis.baseline_retune import (
    RETUNE_MS,
    RETUNE_RULE,
    closed_polynomials,
    stable_baselines,
)
from vdva_design.analysis.linear_loop import open_loop_transfer
from vdva_design.analysis.resonant_designs import ProportionalResonant
from vdva_design.analysis.vehicle_loop import VehicleLoop, lagged_margins, vehicle_loop
from vdva_design.design import POSITION_AXES, Design

__all__ = ["BAND", "BAND_POINTS", "LinearResult", "VdvaAxis", "comparison_table",
           "error_responses", "linear_comparison"]

#: The band around Ω where the worst attenuation is taken: [0.9 Ω, 1.1 Ω].
BAND = BAND_SPAN
#: Points of the uniform grid over :data:`BAND` (odd: Ω itself is on it).
BAND_POINTS = 2001
_SUPERSCRIPT = "¹²³⁴⁵⁶⁷⁸⁹"
#: Ratios below this (−200 dB) are the rounding residue of a zero on the jω axis.
_ZERO_RATIO = 1e-10


@dataclass(frozen=True)
class VdvaAxis:
    """vdva's own C(s) = β0 + β1 s + Σ k_a s²/(s² + Ω²) on one axis (``pd``: absorbers off)."""

    design: Design
    axis: str
    pd: bool = False

    @property
    def name(self) -> str:
        """``vdva`` or ``vdva-pd``."""
        return "vdva-pd" if self.pd else "vdva"

    @property
    def jw_frequencies(self) -> tuple[float, ...]:
        """The absorber frequencies Ω_k (C's poles on the jω axis), rad/s."""
        return () if self.pd else tuple(float(a.omega) for a in self.design.axes[self.axis].absorbers)

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """(n_C, d_C) of C(s), highest power first, from L = C/(M s²) of the linear loop."""
        design = self.design.without_absorbers() if self.pd else self.design
        L = open_loop_transfer(design, self.axis)
        num, den = (np.asarray(c, dtype=float) for c in (L.num[0][0], L.den[0][0]))
        M = design.vehicle.axis_inertia(self.axis)
        return num, den[:-2] / M                       # den = M s² Π(s² + Ω_k²)


@dataclass(frozen=True)
class LinearResult:
    """The linear metrics of one controller on one axis at one frequency Ω.

    Attributes
    ----------
    name : str
        ``vdva``, ``vdva-pd`` or a baseline of :data:`BASELINES`.
    axis : str
    omega : float
        The disturbance frequency Ω, rad/s.
    tau_m : float
        Actuator lag in the loop, s (0: none).
    delay : float
        The pure delay in the loop the margins are of, s: the sample-and-hold's T/2
        (0: a continuous controller, ``hold=False``).
    poles : tuple of complex
        Closed-loop poles, 1/s.
    max_real : float
        Largest real part of :attr:`poles`, 1/s.
    stable : bool
        ``max_real < 0``.
    gain : float
        |E/F(jΩ)|, m/N or rad/(N·m).
    attenuation_db : float
        20 log10(|E/F(jΩ)| / |E/F_PD(jΩ)|), dB (−∞ at a transmission zero).
    band_attenuation_db : float
        The largest (worst) attenuation over :data:`BAND` × Ω, dB.
    sensitivity_peak : float
        M_s = max_ω |1/(1 + L(jω))| (dimensionless).
    phase_margin : float
        Degrees, smallest over the gain crossovers.
    crossover : float
        The gain crossover of that phase margin, rad/s.
    crossovers : tuple of float
        Every gain crossover, rad/s.
    gain_margin : float
        Upper gain margin (factor, ``inf`` if none).
    gain_margin_lower : float
        Lower gain margin (factor, 0 if none: a conditionally stable loop has one).
    delay_margin : float
        The further delay the loop tolerates beyond :attr:`delay`, s (0 if unstable).
    retune : str
        Why the fairness rule's tuning was not flown and which one was
        (:func:`~vdva_design.analysis.baseline_retune.stable_baselines`; '' when it was).
    base_crossover : float
        Gain crossover of the base loop (no frequency-selective term, no lag), rad/s: the
        fairness rule's ωc when the row keeps equal bandwidth.
    rule : str
        The parts of the one rule the row breaks ('' within it): unstable, M_s above
        :data:`~vdva_design.analysis.baseline_retune.RETUNE_MS`, a base crossover other than ωc.
    """

    name: str
    axis: str
    omega: float
    tau_m: float
    poles: tuple[complex, ...]
    max_real: float
    stable: bool
    gain: float
    attenuation_db: float
    band_attenuation_db: float
    sensitivity_peak: float
    phase_margin: float
    crossover: float
    crossovers: tuple[float, ...]
    gain_margin: float
    gain_margin_lower: float
    delay_margin: float
    retune: str = ""
    delay: float = 0.0
    base_crossover: float = math.nan
    rule: str = ""

    @property
    def within_rule(self) -> bool:
        """True iff the row meets the one fairness rule (:attr:`rule` empty)."""
        return not self.rule


def linear_comparison(design: Design, axis: str, *, controllers: Sequence | None = None,
                      omega: float | None = None, tau_m: float | None = None,
                      hold: bool = True) -> tuple[LinearResult, ...]:
    """vdva (PD + absorbers), vdva absorbers-off (PD) and the baselines on ``axis``.

    Parameters
    ----------
    design : Design
    axis : str
    controllers : sequence, optional
        Names of :data:`BASELINES` or controller objects (with ``name``,
        ``polynomials()`` and ``jw_frequencies``); default (None) every baseline; empty:
        vdva's two rows only.
    omega : float, optional
        The disturbance frequency Ω, rad/s; default every absorber of the axis (the
        baselines' notch and resonant term are placed at each in turn).
    tau_m : float, optional
        Actuator lag, s; default the vehicle's ``motor_time_constant`` (0: none).
    hold : bool
        Whether the margins include the sample-and-hold's T/2 delay at ``controller.rate``
        (:func:`~vdva_design.analysis.vehicle_loop.vehicle_loop`; default: yes).

    Returns
    -------
    tuple of LinearResult
        For each Ω: ``vdva``, ``vdva-pd``, then the controllers in the order given.
    """
    omegas = [float(omega)] if omega is not None else \
        [float(a.omega) for a in design.axes[axis].absorbers]
    if not omegas:
        raise ValueError(f"axis {axis} has no absorber: give omega")
    loop = vehicle_loop(design, motor_time_constant=tau_m, hold=hold)
    M = design.vehicle.axis_inertia(axis)
    wc = fair_crossover(design, axis)
    out = []
    for w in omegas:
        names = BASELINES if controllers is None else controllers
        retuned = stable_baselines(design, axis, w) if any(isinstance(c, str) for c in names) else {}
        chosen = [retuned[c].controller if isinstance(c, str) else c for c in names]
        pd = VdvaAxis(design, axis, True)
        for c in (VdvaAxis(design, axis), pd, *chosen):
            note = retuned[c.name].reason if c.name in retuned else ""
            r = _result(c, pd, axis, M, w, loop)
            base = loop_crossover(_base(c, design, axis), M, wc)
            sampled = retuned[c.name].stable if c.name in retuned else True   # checked by the retune
            out.append(replace(r, retune=note, base_crossover=base, rule=_rule(r, base, wc, sampled)))
    return tuple(out)


def _base(c, design: Design, axis: str):
    """``c`` without its frequency-selective term: the loop the fairness rule's ωc is of."""
    if isinstance(c, VdvaAxis):
        return VdvaAxis(design, axis, True)
    if hasattr(c, "pid"):                               # pid-notch, pid-peak
        return c.pid
    if isinstance(c, ProportionalResonant):
        return Pid(kp=c.kp, ki=0.0, kd=c.kd, n=c.n, omega_c=c.omega_c)
    return c


def _rule(r: LinearResult, base: float, wc: float, sampled: bool = True) -> str:
    """The parts of the one rule ``r`` breaks, '' when none (see :attr:`LinearResult.rule`);
    ``sampled``: the retune found the flown law stable when sampled (vdva's own sampled loop is
    the design check's)."""
    broken = [] if r.stable else ["unstable"]
    if r.stable and not sampled:
        broken.append("unstable when sampled")
    if r.stable and not r.sensitivity_peak <= RETUNE_MS:
        broken.append(f"M_s {r.sensitivity_peak:.3g} > {RETUNE_MS:g}")
    if not abs(base / wc - 1.0) <= 1e-6:
        broken.append(f"base crossover ×{base / wc:.3g} of ωc")
    return "; ".join(broken)


def error_responses(design: Design, axis: str, w, *, controllers: Sequence | None = None,
                    omega: float | None = None, tau_m: float | None = None) -> dict:
    """|E/F(jω)| on ``w`` (rad/s) of vdva, vdva-pd and the baselines of ``axis``, tuned as in
    :func:`linear_comparison` at ``omega`` (default: the axis's first absorber Ω).

    Returns
    -------
    dict
        Controller name → array like ``w``, m/N or rad/(N·m).
    """
    if omega is None:
        if not design.axes[axis].absorbers:
            raise ValueError(f"axis {axis} has no absorber: give omega")
        omega = design.axes[axis].absorbers[0].omega
    tau = float(design.vehicle.motor_time_constant if tau_m is None else tau_m)
    M = design.vehicle.axis_inertia(axis)
    pool = {n: r.controller for n, r in stable_baselines(design, axis, float(omega)).items()}
    chosen = [pool[c] if isinstance(c, str) else c for c in (controllers or BASELINES)]
    return {c.name: _error_gain(c, M, tau, w)
            for c in (VdvaAxis(design, axis), VdvaAxis(design, axis, True), *chosen)}


def comparison_table(results: Sequence[LinearResult]) -> str:
    """A Markdown table (one per axis and Ω) of ``results``, the fairness rule under it."""
    blocks = []
    keys = list(dict.fromkeys((r.axis, r.omega, r.tau_m, r.delay) for r in results))
    for axis, w, tau, delay in keys:
        rows = [r for r in results if (r.axis, r.omega, r.tau_m, r.delay) == (axis, w, tau, delay)]
        unit = "m/N" if axis in POSITION_AXES else "rad/(N·m)"
        lines = [f"Axis {axis}, Ω = {_num(w)} rad/s, actuator lag τ_m = {_num(tau)} s, "
                 f"sample-and-hold T/2 = {_num(1e3 * delay)} ms in the margins",
                 "",
                 f"| controller | stable | max Re(pole) (1/s) | \\|E/F(jΩ)\\| ({unit}) | "
                 "attenuation at Ω vs PD (dB) | worst over Ω ± 10 % (dB) | M_s (–) | "
                 "phase margin (°) | crossover (rad/s) | gain margin (–) | delay margin (ms) | "
                 "within the rule |",
                 "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        marks = {}
        for r in rows:
            gm = _num(r.gain_margin) if r.gain_margin_lower == 0.0 else \
                f"{_num(r.gain_margin_lower)}–{_num(r.gain_margin)}"
            if r.retune:
                marks[r.name] = (_SUPERSCRIPT[len(marks) % len(_SUPERSCRIPT)], r.retune)
            name = f"{r.name} {marks[r.name][0]}" if r.retune else r.name
            lines.append(
                f"| {name} | {'yes' if r.stable else 'no'} | {_num(r.max_real)} | "
                f"{_num(r.gain)} | {_num(r.attenuation_db, 1)} | "
                f"{_num(r.band_attenuation_db, 1)} | {_num(r.sensitivity_peak)} | "
                f"{_num(r.phase_margin, 1)} | {_num(r.crossover)} | {gm} | "
                f"{_num(1e3 * r.delay_margin)} | {'yes' if r.within_rule else 'no: ' + r.rule} |")
        lines += ["", *(f"{m} {n}: {why}." for n, (m, why) in marks.items())] if marks else []
        blocks.append("\n".join(lines))
    notes = (f"Attenuation: 20 log10 |E/F| against vdva's absorbers-off PD (vdva-pd) at the "
             f"same frequency; the worst is the largest over {BAND_POINTS} uniform points in "
             f"[{BAND[0]} Ω, {BAND[1]} Ω]; −∞: a transmission zero at Ω. Gain margin a–b: "
             "the loop tolerates gains between a and b times its own. Phase margin: the "
             "smallest (∠L mod 360°) − 180° over the gain crossovers (python-control's "
             "convention; with several crossovers a negative one need not mean instability: "
             "see the stable column). The margins (M_s, phase, gain, delay) are of the loop "
             "the vehicle has: the actuator lag and the controller's sample-and-hold, its "
             "zero-order hold as the exact delay T/2 (the design states no measurement delay), "
             "the same computation as the design check's verdict; the delay margin is the "
             "further delay it tolerates, min ((PM + ωT/2) mod 360°)/ω − T/2 over the "
             "crossovers. Poles, stable and the attenuations: the continuous loop with the lag.")
    return "\n\n".join(blocks) + f"\n\n{notes}\n\nFairness rule: {FAIRNESS} {RETUNE_RULE}\n"


# --------------------------------------------------------------------------- internals

def _error_gain(c, M: float, tau: float, w: np.ndarray) -> np.ndarray:
    """|E/F(jω)| = |q/(M s² q + n_C)| at ω (rad/s)."""
    _num, q, char = closed_polynomials(c, M, tau)
    s = 1j * np.asarray(w, dtype=float)
    return np.abs(np.polyval(q, s) / np.polyval(char, s))


def _db(ratio: float) -> float:
    """20 log10(ratio), dB; −∞ below :data:`_ZERO_RATIO`."""
    return -math.inf if ratio < _ZERO_RATIO else 20.0 * math.log10(ratio)


def _result(c, pd, axis: str, M: float, w: float, loop: VehicleLoop) -> LinearResult:
    """The metrics of controller ``c`` (see :class:`LinearResult`)."""
    tau = loop.motor_time_constant
    _num, _q, char = closed_polynomials(c, M, tau)
    poles = np.roots(char)
    poles = tuple(sorted((complex(p) for p in poles), key=lambda p: (p.real, p.imag)))
    max_real = max(p.real for p in poles)
    band = w * np.linspace(BAND[0], BAND[1], BAND_POINTS)
    ratio = _error_gain(c, M, tau, band) / _error_gain(pd, M, tau, band)
    gain = float(_error_gain(c, M, tau, np.array([w]))[0])
    ratio_w = gain / float(_error_gain(pd, M, tau, np.array([w]))[0])
    gain = 0.0 if ratio_w < _ZERO_RATIO else gain      # a transmission zero: report it exact
    m = lagged_margins(c, M, loop)
    stable = max_real < 0.0
    delay = max(m.delay_left, 0.0) if stable else 0.0
    return LinearResult(name=c.name, axis=axis, omega=w, tau_m=tau, delay=loop.delay, poles=poles,
                        max_real=float(max_real), stable=bool(stable), gain=gain,
                        attenuation_db=_db(ratio_w), band_attenuation_db=_db(float(ratio.max())),
                        sensitivity_peak=m.sensitivity_peak, phase_margin=m.phase_margin,
                        crossover=m.crossover, crossovers=m.crossovers, gain_margin=m.gain_margin,
                        gain_margin_lower=m.gain_margin_lower, delay_margin=float(delay))


def _num(x: float, decimals: int | None = None) -> str:
    """Deterministic text of a number: 4 significant digits (or ``decimals``), ∞ signs."""
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    text = f"{x:.{decimals}f}" if decimals is not None else f"{x:.4g}"
    return text.replace("-", "−")
