"""Planned references as data: piecewise segments whose derivatives SymPy derives.

A reference of one axis (x*, y*, z* in m, ψ* in rad) is a sequence of segments,
each active from its ``start`` time: :class:`Constant`, :class:`Bezier` (Eqs.
19–20 with the corrected polynomial of DESIGN.md), :class:`Cosine` (Eq. 21) and
:class:`Lissajous` (Table 2). :meth:`AxisReference.derivatives` gives the
reference and its time derivatives as SymPy expressions of :data:`TIME`; the
derivatives are SymPy's, never typed by hand (Table 2's printed ones have sign
slips).

Examples
--------
>>> ref = AxisReference("psi", (Bezier(0.5, 0.0, 7.0, 6 * math.pi),
...                              Cosine(0.5, 0.25, start=6 * math.pi)))
>>> p, dp, ddp = ref.derivatives()
>>> float(dp.subs(TIME, 30.0)) == -0.125 * math.sin(0.25 * 30.0)      # Eq. 21
True
>>> bezier_polynomial(1), bezier_polynomial(sp.Rational(1, 2))      # not symmetric
(1, 319/512)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

__all__ = [
    "SEGMENT_KINDS",
    "TIME",
    "AxisReference",
    "Bezier",
    "Constant",
    "Cosine",
    "Lissajous",
    "bezier_polynomial",
    "segment_text",
]

#: The time symbol of every reference expression, s.
TIME = sp.Symbol("t", real=True)


def bezier_polynomial(tau):
    """The Bézier step of Eq. 20 as corrected in DESIGN.md.

    B(τ) = τ⁵(252 − 1050τ + 1800τ² − 1575τ³ + 700τ⁴ − 126τ⁵): B(0) = 0, B(1) = 1
    and derivatives 1–4 vanish at both ends.

    Examples
    --------
    >>> tau = sp.Symbol("tau")
    >>> [sp.diff(bezier_polynomial(tau), tau, k).subs(tau, 1) for k in range(5)]
    [1, 0, 0, 0, 0]
    """
    return tau**5 * (252 - 1050 * tau + 1800 * tau**2 - 1575 * tau**3 + 700 * tau**4
                     - 126 * tau**5)


# --------------------------------------------------------------------------- segments

@dataclass(frozen=True)
class Constant:
    """A constant reference ``value`` (m or rad) from ``start`` (s) on."""

    value: float = 0.0
    start: float = 0.0

    def expression(self, t):
        """The reference as a SymPy expression of ``t``."""
        return sp.Float(self.value)


@dataclass(frozen=True)
class Bezier:
    """Eq. 19: ``initial`` before ``t1``, a Bézier step (Eq. 20) on [t1, t2], ``final`` after.

    Attributes
    ----------
    initial, final : float
        Γ_0 and Γ_f, m or rad.
    t1, t2 : float
        Start and end of the transition, s.
    start : float
        When this segment takes over from the previous one, s.
    """

    initial: float
    final: float
    t1: float
    t2: float
    start: float = 0.0

    def expression(self, t):
        """The reference as a SymPy expression of ``t``."""
        tau = (t - self.t1) / (self.t2 - self.t1)
        step = self.initial + (self.final - self.initial) * bezier_polynomial(tau)
        return sp.Piecewise((sp.Float(self.initial), t < self.t1), (step, t <= self.t2),
                            (sp.Float(self.final), True))

    def derivatives(self, t, order: int = 2) -> list:
        """[Γ*, Γ̇*, Γ̈*, …] up to ``order``: SymPy derivatives in τ, in Horner form.

        d/dt = (1/(t2 − t1))·d/dτ. Each derivative in τ is put in factored form
        (B' = 1260 τ⁴(1 − τ)⁵, …; the step itself in Horner's form): short
        compiled code whose powers of τ and 1 − τ are shared, free of the
        cancellation of an expansion in t.
        """
        tau = sp.Symbol("tau", real=True)
        scale = 1.0 / (self.t2 - self.t1)
        poly = self.initial + (self.final - self.initial) * bezier_polynomial(tau)
        out = []
        for k in range(order + 1):
            dk = sp.expand(sp.diff(poly, tau, k))
            dk = sp.horner(dk) if k == 0 else sp.factor(dk)
            inner = (scale**k * dk).subs(tau, (t - self.t1) * scale)
            before, after = (self.initial, self.final) if k == 0 else (0.0, 0.0)
            out.append(sp.Piecewise((sp.Float(before), t < self.t1), (inner, t <= self.t2),
                                    (sp.Float(after), True)))
        return out


@dataclass(frozen=True)
class Cosine:
    """Eq. 21: ``amplitude``·cos(``omega``·t + ``phase``) + ``offset``, t absolute (s).

    Attributes
    ----------
    amplitude : float
        m or rad.
    omega : float
        rad/s.
    phase : float
        rad.
    offset : float
        m or rad.
    start : float
        When this segment takes over, s.
    """

    amplitude: float
    omega: float
    phase: float = 0.0
    offset: float = 0.0
    start: float = 0.0

    def expression(self, t):
        """The reference as a SymPy expression of ``t``."""
        return self.amplitude * sp.cos(self.omega * t + self.phase) + self.offset


@dataclass(frozen=True)
class Lissajous:
    """Table 2: x* = A cos(kT) cos(T), y* = A cos(kT) sin(T), T = ``time_scale``·t.

    The paper writes "dT = t/2" (``time_scale`` = 0.5) and switches at 9.4 s,
    where cos(kT) ≈ 0; the presets start at 3π s, where x* = y* = 0 exactly
    (the velocity ẏ* still jumps there, by A·k·time_scale).

    Attributes
    ----------
    amplitude : float
        A, m.
    k : float
        Frequency ratio (1/3 in the paper).
    time_scale : float
        T/t, 1/s.
    component : {"cos", "sin"}
        ``"cos"`` is the x* curve, ``"sin"`` the y* curve.
    start : float
        Switch time, s.
    """

    amplitude: float = 10.0
    k: float = 1.0 / 3.0
    time_scale: float = 0.5
    component: str = "cos"
    start: float = 3.0 * math.pi

    def expression(self, t):
        """The reference as a SymPy expression of ``t``."""
        big_t = self.time_scale * t
        trig = sp.cos if self.component == "cos" else sp.sin
        return self.amplitude * sp.cos(self.k * big_t) * trig(big_t)


#: Segment classes by their TOML ``kind``.
SEGMENT_KINDS = {"constant": Constant, "bezier": Bezier, "cosine": Cosine,
                  "lissajous": Lissajous}


@dataclass(frozen=True)
class AxisReference:
    """The planned reference of one axis: segments, each active from its ``start``.

    Before the first segment's start the first segment applies.
    """

    axis: str
    segments: tuple = (Constant(),)

    def expression(self, t=TIME):
        """The reference i*(t) as one SymPy expression (Piecewise over segments)."""
        return self.derivatives(t, 0)[0]

    def derivatives(self, t=TIME, order: int = 2) -> list:
        """[i*, di*/dt, …] up to ``order``, derived by SymPy segment by segment."""
        per_segment = [_segment_derivatives(seg, t, order) for seg in self.segments]
        if len(per_segment) == 1:
            return per_segment[0]
        out = []
        for k in range(order + 1):
            pieces = [(ders[k], t < nxt.start)
                      for ders, nxt in zip(per_segment, self.segments[1:], strict=False)]
            pieces.append((per_segment[-1][k], True))
            out.append(sp.Piecewise(*pieces))
        return out


def _segment_derivatives(seg, t, order: int) -> list:
    if hasattr(seg, "derivatives"):
        return seg.derivatives(t, order)
    out = [seg.expression(t)]
    for _ in range(order):
        out.append(sp.diff(out[-1], t))
    return out


def segment_text(seg) -> str:
    """A one-line human description of a segment (for reports)."""
    if isinstance(seg, Constant):
        return f"{seg.value:g}"
    if isinstance(seg, Bezier):
        return (f"Bézier step (Eqs. 19–20) {seg.initial:g} → {seg.final:g} on "
                f"[{seg.t1:.4g}, {seg.t2:.4g}] s")
    if isinstance(seg, Cosine):
        text = f"{seg.amplitude:g}·cos({seg.omega:g} t"
        text += f" + {seg.phase:g})" if seg.phase else ")"
        return text + (f" + {seg.offset:g}" if seg.offset else "") + " (Eq. 21)"
    trig = "cos" if seg.component == "cos" else "sin"
    return (f"Lissajous (Table 2) {seg.amplitude:g}·cos({seg.k:.4g}·T)·{trig}(T), "
            f"T = {seg.time_scale:g}·t")
