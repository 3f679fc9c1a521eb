"""A discrete linear axis law in place of vdva's PD + absorbers, in the same feedback-linearising step.

A baseline controller (PID, PID + notch, PR, ADRC, DOB:
:mod:`vdva_design.analysis.baseline_designs`) is, on every axis, a linear law v = −C(s) e on
the feedback-linearised axis M ë = v + f. In flight it is the step of
:mod:`vdva_design.model.discrete_controller` with that law in place of Eq. 14's PD +
absorbers, and everything else the same: the errors e = i − i_ref and ė of the six axes,
Eqs. 15–16 (with the same tilt limit and 0.1 m g floor), the command filter of φ*, θ*
(when the design uses it), Eq. 13 with the measured tilt limited before 1/(cos φ cos θ),
and the thrust and torque saturation. It is what the linear comparison assumes.

The per-axis law takes numbers (:class:`AxisStateSpace`), not a baseline:
:func:`discrete_axis_law` discretises any C(s) = n(s)/d(s), proper or improper by one, at
the controller period T, the same way for every controller: the part c₁ s of an improper C
acts on the measured rate ė (as vdva's β1 does), and the proper rest by the bilinear
(Tustin) map prewarped at the axis's disturbance frequency Ω, s = Ω/tan(ΩT/2)·(z − 1)/(z + 1),
which maps s = ±jΩ to z = e^{±jΩT} exactly: a notch's zeros and a resonant term's poles at
Ω stay at Ω (as vdva's absorber ZOH map keeps its poles at e^{±jΩT}). Per axis, with the
error held over the step:

    x_{k+1} = A x_k + b e_k,   v_k = −(c·x_k + d e_k + d_rate ė_k),

padded to :data:`ORDER` states with zeros, so every baseline has the same step structure and
its numbers are the step's parameters ``p``: one compiled closed loop flies them all.

Anti-windup (conditional integration, the same for every baseline): a pole of C at s = 0
(the PID's integral, ADRC's extended state, the DOB's observer) is split off as its own
state, k₀/s, discretised by the same map, and on a step where the axis's command saturates
that state is held (x and y: the tilt limit on θ*, φ*; z: the thrust limit or the 0.1 m g
floor; φ, θ, ψ: the torque limit of that axis); for ADRC and DOB this is the liftoff/windup
guard such observers need. The other states (filters, a resonant term) run on. It acts only
under saturation, so the linear analysis does not see it.

Guards: as the vdva step (non-finite measurement, setpoint or parameters: safe output
u = m g, τ = 0, state held; a non-finite state is reset to zero), with the status bits of
:data:`~vdva_design.model.status_word.STATUS_WORD`.

The step's parameters are the vdva step's vehicle, filter and limit fields
(:mod:`~vdva_design.model.layout`), then per axis the numbers of its law
(:func:`law_layout`, read from the axis → :class:`AxisStateSpace` map).

Examples
--------
>>> from vdva_design.design import paper_design
>>> law = discrete_axis_law([2.0, 3.0], [1.0, 0.0], 1e-3, 5.0)   # 3/s + 2 (PI)
>>> law.order, round(law.d, 6), law.d_rate
(1, 2.0015, 0.0)
>>> ctrl = baseline_controller(paper_design(), {a: law for a in ("x", "y", "z")})
>>> ctrl.signals.name_out()
['out', 'xi_next', 'status', 'v', 'attitude_star', 'attitude_ref']
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp
from scipy import signal

from vdva_design.design import AXES, POSITION_AXES, Design
from vdva_design.model.casadi_bridge import to_casadi
from vdva_design.model.controller_law import Law
from vdva_design.model.discrete_controller import guard_status
from vdva_design.model.layout import LIMITS, VEHICLE, Field, Layout, filter_fields
from vdva_design.model.linearising_frame import linearising_frame, model_mapping

__all__ = ["ORDER", "AxisStateSpace", "BaselineController", "baseline_controller",
           "baseline_law_step", "baseline_parameter_names", "baseline_parameters",
           "discrete_axis_law", "law_layout", "sampled_radius"]

#: States per axis of the baseline step (the largest order of a baseline: PID + notch).
ORDER = 4


@dataclass(frozen=True)
class AxisStateSpace:
    """One axis's discrete law x⁺ = A x + b e, v = −(c·x + d e + d_rate ė).

    Attributes
    ----------
    a : tuple of tuple of float
        A (n × n), dimensionless.
    b : tuple of float
        b (n), per unit of e (1/m or 1/rad).
    c : tuple of float
        c (n), N or N·m per state unit.
    d : float
        Feedthrough of e, N/m or N·m/rad.
    d_rate : float
        Gain on the measured rate ė, N·s/m or N·m·s/rad.
    hold : tuple of bool
        The states held on a saturated step (the integrator of a pole at s = 0).
    """

    a: tuple[tuple[float, ...], ...] = ()
    b: tuple[float, ...] = ()
    c: tuple[float, ...] = ()
    d: float = 0.0
    d_rate: float = 0.0
    hold: tuple[bool, ...] = ()

    @property
    def order(self) -> int:
        """Number of states n (≤ :data:`ORDER`)."""
        return len(self.b)

    def padded(self) -> list[float]:
        """A (row-major), b, c, hold (1/0) padded with zeros to :data:`ORDER`, then d, d_rate."""
        n = self.order
        if n > ORDER:
            raise ValueError(f"an axis law of order {n} exceeds ORDER = {ORDER}")
        A = np.zeros((ORDER, ORDER))
        A[:n, :n] = np.asarray(self.a, dtype=float).reshape(n, n)
        b, c, hold = np.zeros(ORDER), np.zeros(ORDER), np.zeros(ORDER)
        b[:n], c[:n] = self.b, self.c
        hold[:n] = [float(h) for h in (self.hold or (False,) * n)]
        return [*A.ravel(), *b, *c, *hold, self.d, self.d_rate]


def discrete_axis_law(num: Sequence[float], den: Sequence[float], period: float,
                      prewarp: float) -> AxisStateSpace:
    """The discrete law of v = −C(s) e, C = num/den (highest power first), at ``period`` s.

    C = c₁ s + C_p(s) with C_p proper (c₁ = 0 unless C is improper by one); c₁ s acts on ė,
    C_p is mapped by Tustin prewarped at ``prewarp`` rad/s (see the module notes); a pole of
    C_p at s = 0 is split off first, C_p = k₀/s + C_r, as the held state 0.
    """
    num, den = np.trim_zeros(np.asarray(num, float), "f"), np.trim_zeros(np.asarray(den, float), "f")
    excess = len(num) - len(den)
    if excess > 1:
        raise ValueError("C(s) may be improper by one at most (a PD's s)")
    rate = 0.0
    if excess == 1:
        q, num = np.polydiv(num, den)
        rate = float(q[0])
        if abs(q[1]) > 0:
            num = np.polyadd(num, q[1] * den)
    w = float(prewarp)
    fs = 1.0 / period if w <= 0 else w / (2.0 * math.tan(w * period / 2.0))
    parts = []
    if len(den) > 1 and den[-1] == 0.0:          # C_p = k0/s + C_r: the integrator apart
        den1 = den[:-1]
        k0 = float(num[-1] / den1[-1])
        rest = np.polysub(num, k0 * den1)            # = s·(numerator of C_r)
        parts.append(_tustin([k0], [1.0, 0.0], fs, True))
        num, den = (rest[:-1] if len(rest) > 1 else np.zeros(1)), den1
    parts.append(_tustin(num, den, fs, False))
    A = _block_diag([p[0] for p in parts])
    return AxisStateSpace(a=tuple(tuple(map(float, row)) for row in A),
                          b=tuple(float(x) for p in parts for x in p[1]),
                          c=tuple(float(x) for p in parts for x in p[2]),
                          d=float(sum(p[3] for p in parts)), d_rate=rate,
                          hold=tuple(h for p in parts for h in [p[4]] * len(p[1])))


def _tustin(num, den, fs: float, hold: bool):
    """(A, b, c, d, hold) of num/den (proper) by the bilinear map at the sample rate ``fs``."""
    num, den = np.atleast_1d(np.asarray(num, float)), np.asarray(den, float)
    if len(den) == 1:
        return np.zeros((0, 0)), [], [], float(np.sum(num) / den[0]), hold
    bz, az = signal.bilinear(num, den, fs=fs)
    A, B, C, D = signal.tf2ss(bz, az)
    return A, B.ravel(), C.ravel(), float(D.ravel()[0]), hold


def _block_diag(blocks) -> np.ndarray:
    n = sum(b.shape[0] for b in blocks)
    out, k = np.zeros((n, n)), 0
    for b in blocks:
        out[k:k + b.shape[0], k:k + b.shape[0]] = b
        k += b.shape[0]
    return out


def _padded(a: str, i: int):
    """Entry ``i`` of :meth:`AxisStateSpace.padded` of axis ``a``'s law (v = 0 when it has none)."""
    return lambda laws: laws.get(a, AxisStateSpace()).padded()[i]


def _law_fields(a: str) -> list[Field]:
    """The entries of axis ``a``'s law, in the order of :meth:`AxisStateSpace.padded`."""
    per = "1/m" if a in POSITION_AXES else "1/rad"
    force = "N" if a in POSITION_AXES else "N m"
    kinds = [(f"A_{a}_{i}{j}", "-", f"A[{i}][{j}]", f"axis {a} law state matrix A[{i}][{j}]")
             for i in range(ORDER) for j in range(ORDER)]
    kinds += [(f"b_{a}_{i}", per, f"b[{i}]", f"axis {a} law input gain b[{i}]") for i in range(ORDER)]
    kinds += [(f"c_{a}_{i}", f"{force} per state unit", f"c[{i}]", f"axis {a} law output gain c[{i}]")
              for i in range(ORDER)]
    kinds += [(f"hold_{a}_{i}", "-", f"hold[{i}]", f"axis {a} law state {i} held on saturation (1/0)")
              for i in range(ORDER)]
    kinds += [(f"d_{a}", f"{force}/{per[2:]}", "d", f"axis {a} law feedthrough of e"),
              (f"drate_{a}", f"{force} s/{per[2:]}", "d_rate", f"axis {a} law gain on the rate")]
    return [Field(n, unit, sym, meaning, _padded(a, i)) for i, (n, unit, sym, meaning) in enumerate(kinds)]


def law_layout() -> Layout:
    """The baseline step's per-axis parameters: per axis A (ORDER², row-major), b, c, hold
    (ORDER each), d, d_rate, read from an axis → :class:`AxisStateSpace` map."""
    return Layout(tuple(f for a in AXES for f in _law_fields(a)))


def _frame_layout(design: Design) -> Layout:
    """The vehicle, filter (if used) and limit fields, read from ``design``."""
    return VEHICLE + filter_fields(design) + LIMITS


def baseline_parameter_names(design: Design) -> list[str]:
    """Names of the step's parameters ``p``: vehicle, filter map (if used), limits, then per
    axis A (ORDER², row-major), b, c, hold (ORDER each), d, d_rate."""
    return list((_frame_layout(design) + law_layout()).names)


def baseline_parameters(design: Design, laws: Mapping[str, AxisStateSpace]) -> np.ndarray:
    """``p`` of the step for ``laws`` (axis → law; an axis left out has v = 0)."""
    return np.concatenate([_frame_layout(design).values(design), law_layout().values(laws)])


@dataclass(frozen=True)
class BaselineController:
    """A baseline's discrete step, in the form the simulator takes a controller.

    Attributes
    ----------
    design : Design
        The vehicle, the limits, the command filter and the rate.
    laws : dict
        Axis → :class:`AxisStateSpace`.
    step, signals : casadi.Function
        (y, r, xi, p) → (out, xi_next, status) and the same with v, attitude_star,
        attitude_ref, as :class:`~vdva_design.model.discrete_controller.DiscreteController`.
    parameters : ndarray
        ``p`` of the laws (:func:`baseline_parameters`).
    initial_state : ndarray
        ``xi`` at rest: ORDER zeros per axis, then the command filter's four.
    structure : tuple
        What the step builds in (everything else is in ``p``): the closed loop's memo key
        (the name, :data:`ORDER`, the filter and attitude-model choices, and the design's
        numbers the guard falls back to when ``p`` is not finite).
    """

    design: Design
    laws: dict
    step: ca.Function
    signals: ca.Function
    parameters: np.ndarray
    initial_state: np.ndarray
    structure: tuple


def baseline_law_step(design: Design, *, name: str = "vdva_baseline_law") -> ca.Function:
    """The unguarded baseline law (y, r, xi, p) → (out, xi_next, flags): what the guarded step
    computes on a good step, its status bits 3–6 and 8 in ``flags`` (as
    :func:`vdva_design.model.discrete_controller.law_step` is vdva's); ``p`` the numbers of
    :func:`baseline_parameters`."""
    layout = _frame_layout(design) + law_layout()
    nxi = ORDER * len(AXES) + (4 if design.controller.attitude_reference == "filter" else 0)
    Y, R, XI, P = ca.SX.sym("y", 12), ca.SX.sym("r", 12), ca.SX.sym("xi", nxi), ca.SX.sym("p", len(layout))
    law = _law(design, Y, R, XI, layout.entries(P))
    return ca.Function(name, [Y, R, XI, P], [law.out, ca.vertcat(*law.xi_next), law.flags],
                       ["y", "r", "xi", "p"], ["out", "xi_next", "flags"], {"cse": True})


def baseline_controller(design: Design, laws: Mapping[str, AxisStateSpace], *,
                        name: str = "vdva_baseline") -> BaselineController:
    """The guarded baseline step of ``design`` with the per-axis ``laws`` (see the module notes)."""
    layout = _frame_layout(design) + law_layout()
    nxi = ORDER * len(AXES) + (4 if design.controller.attitude_reference == "filter" else 0)
    Y, R, XI, P = ca.SX.sym("y", 12), ca.SX.sym("r", 12), ca.SX.sym("xi", nxi), ca.SX.sym("p", len(layout))
    ok_y, ok_r, ok_xi = (ca.fabs(ca.sum1(s)) < ca.inf for s in (Y, R, XI))
    ok_p = ca.logic_and(ca.fabs(ca.sum1(P)) < ca.inf,
                        ca.fmin(P[layout.index("m")], P[layout.index("g")]) > 0)
    safe_p = baseline_parameters(design, {})
    p_s = ca.vertcat(*[ca.if_else(ok_p, P[i], safe_p[i]) for i in range(len(layout))])
    par = layout.entries(p_s)
    law = _law(design, ca.if_else(ok_y, Y, ca.SX.zeros(12)), ca.if_else(ok_r, R, ca.SX.zeros(12)),
               ca.if_else(ok_xi, XI, ca.SX.zeros(nxi)), par)
    xi_s = ca.if_else(ok_xi, XI, ca.SX.zeros(nxi))
    good = ca.logic_and(ca.logic_and(ok_y, ok_r), ok_p)
    out = ca.if_else(good, law.out, ca.vertcat(par["m"] * par["g"], 0.0, 0.0, 0.0))
    xi_next = ca.if_else(good, ca.vertcat(*law.xi_next), xi_s)
    status = guard_status(ok_y, ok_r, ok_xi, ok_p) + good * law.flags
    ins, names_in = [Y, R, XI, P], ["y", "r", "xi", "p"]
    step = ca.Function(name, ins, [out, xi_next, status], names_in, ["out", "xi_next", "status"])
    signals = ca.Function(f"{name}_signals", ins, [out, xi_next, status, law.v, law.star,
                                                   law.attitude_ref], names_in,
                          ["out", "xi_next", "status", "v", "attitude_star", "attitude_ref"])
    c = design.controller
    return BaselineController(design=design, laws=dict(laws), step=step, signals=signals,
                              parameters=baseline_parameters(design, laws),
                              initial_state=np.zeros(nxi),
                              structure=(name, ORDER, c.attitude_reference, c.attitude_model,
                                         tuple(safe_p)))


def _axis(par: dict, a: str, x, e, de):
    """(v, x⁺) of axis ``a``'s law at state ``x`` (ORDER), error ``e`` and rate ``de``."""
    A = ca.reshape(ca.vertcat(*[par[f"A_{a}_{i}{j}"] for i in range(ORDER) for j in range(ORDER)]),
                   ORDER, ORDER).T
    b = ca.vertcat(*[par[f"b_{a}_{i}"] for i in range(ORDER)])
    c = ca.vertcat(*[par[f"c_{a}_{i}"] for i in range(ORDER)])
    v = -(ca.dot(c, x) + par[f"d_{a}"] * e + par[f"drate_{a}"] * de)
    return v, ca.mtimes(A, x) + b * e


def _law(design: Design, y, r, xi, par: dict) -> Law:
    """The step on sanitised inputs: vdva's frame (errors, Eqs. 15–16, filter, Eq. 13,
    limits: :func:`~vdva_design.model.linearising_frame.linearising_frame`) around the axis
    laws, with the held states of the axes whose command is limited."""
    mapping = model_mapping(y, r, par)

    def cas(expr, extra):
        return to_casadi(sp.sympify(expr), {**mapping, **extra}, _memo={})

    x_ax = {a: xi[ORDER * k:ORDER * (k + 1)] for k, a in enumerate(AXES)}
    x_next = {}

    def axis_v(a, e, de):
        v, x_next[a] = _axis(par, a, x_ax[a], e, de)
        return v

    frame = linearising_frame(design, y, r, xi[ORDER * len(AXES):], par, cas, axis_v)
    held = []                                      # conditional integration of the held states
    for a in AXES:
        keep = [ca.logic_and(frame.limited[a], par[f"hold_{a}_{i}"] > 0) for i in range(ORDER)]
        held += [ca.if_else(keep[i], x_ax[a][i], x_next[a][i]) for i in range(ORDER)]
    return Law(out=frame.out, xi_next=[*held, *frame.filter_next], flags=frame.flags,
               v=ca.vertcat(*[frame.v[a] for a in AXES]), star=frame.star,
               attitude_ref=frame.attitude_ref)


def sampled_radius(law: AxisStateSpace, inertia: float, period: float) -> float:
    """Spectral radius of the sampled linear loop of one axis (< 1: stable), dimensionless.

    The axis M ë = v (``inertia`` M, kg or kg·m²) under the zero-order hold of ``period`` s,
    e⁺ = e + T ė + T² v/(2M), ė⁺ = ė + T v/M, closed by ``law`` on the sampled e and ė: the
    discrete counterpart of the linear comparison's loop (no actuator lag), where a baseline
    tuned in continuous time can lose its stability to the sampling.
    """
    n, T = law.order, float(period)
    hold = np.array([[T * T / 2.0], [T]]) / inertia
    loop = np.zeros((2 + n, 2 + n))
    loop[:2, :2] = np.array([[1.0, T], [0.0, 1.0]]) - hold @ np.array([[law.d, law.d_rate]])
    if n:
        loop[:2, 2:] = -hold @ np.array([law.c])
        loop[2:, 0] = law.b
        loop[2:, 2:] = np.asarray(law.a, dtype=float)
    return float(np.max(np.abs(np.linalg.eigvals(loop))))
