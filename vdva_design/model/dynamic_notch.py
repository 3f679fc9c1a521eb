r"""A sensor-side dynamic notch (issue 13): PX4/Betaflight's RPM notch in front of vdva's PD.

The flight stacks' answer to a vibration that follows the rotor speed is a notch on the
*measurement*: PX4's dynamic notch from ESC RPM, Betaflight's RPM filter, both biquads whose
coefficients are recomputed every step from the measured rotor speed. This module is that
filter and the controller built with it, for the report's comparison with vdva's absorbers
(:mod:`vdva_design.pipeline.adaptive_comparison`).

**The biquad** (Robert Bristow-Johnson's "Audio EQ Cookbook" notch, the form of
Betaflight's ``biquadFilterUpdate(FILTER_NOTCH)`` and PX4's ``NotchFilter``): at the centre
Ω (rad/s), the period T (s) and the quality factor Q, with w0 = ΩT and α = sin w0 / (2Q),

.. math:: H(z) = \frac{1 − 2\cos w_0\, z^{-1} + z^{-2}}{(1 + α) − 2\cos w_0\, z^{-1} + (1 − α) z^{-2}},

normalised by a0 = 1 + α. It is exactly the bilinear map, prewarped at Ω, of the analog
notch N(s) = (s² + Ω²)/(s² + (Ω/Q) s + Ω²) (:func:`analog_notch`): its zeros are e^{±jΩT}
(|H| = 0 at Ω exactly), its DC and Nyquist gains are 1, and its −3 dB width is Ω/Q in the
analog prototype. It runs in transposed direct form II, two states per filtered signal,
carried from step to step while the coefficients change (Betaflight's and PX4's practice).

**The controller** (:func:`notch_controller`): vdva's feedback-linearising step with every
absorber removed (Eq. 14's PD per axis:
:func:`~vdva_design.model.discrete_controller.discrete_controller` of
``design.without_absorbers()``), fed a measurement whose position/angle *and* rate of every
axis with an absorber pass through a notch at that absorber's instantaneous frequency
Ω_a = clamp(harmonic_a · w, omega_min, omega_max), w the step's ``rotor_speed`` input (the
same harmonic and clamp as the rotor-driven absorber: :mod:`~vdva_design.model.adaptive_absorbers`;
a fixed absorber's notch stays at its Ω). Filtering both signals of an axis with the same
notch makes the axis law, linearly, v = −(β0 + β1 s)·N(s)·e: the PD behind the notch. Q is
:data:`NOTCH_Q`.

Guards: the PD step's own (a non-finite measurement or setpoint: safe output); the notch
states are held on a non-finite measurement and reset when not finite; a non-finite rotor
speed puts every notch at its nominal Ω and sets status bit 11 (as the moving absorbers do).
The notch states start at zero.

Examples
--------
>>> b0, b1, b2, a1, a2 = notch_coefficients(5.0, 1e-3)
>>> abs(notch_response(5.0, 1e-3, [5.0, 0.05, 500.0])).round(4).tolist()
[0.0, 1.0, 1.0]
>>> from vdva_design.design import paper_design
>>> ctrl = notch_controller(paper_design())           # fixed absorbers: fixed notches
>>> ctrl.axes, ctrl.rotor_input, ctrl.signals.name_in()[-1]
(('x', 'y', 'z', 'phi', 'theta', 'psi'), False, 'p')
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from vdva_design.design import AXES, Design
from vdva_design.model.adaptive_absorbers import ROTOR_SPEED_INPUT, rotor_speed_guard
from vdva_design.model.discrete_controller import discrete_controller
from vdva_design.model.layout import Field, Layout
from vdva_design.model.status_word import ADAPTIVE_STATUS_BIT

__all__ = ["NOTCH_Q", "NotchController", "analog_notch", "biquad_step", "notch_coefficients",
           "notch_controller", "notch_layout", "notch_response"]

#: Quality factor of the dynamic notch (dimensionless): Betaflight's RPM filter default
#: (``rpm_filter_q = 500``, i.e. Q = 5.00), the same Q as the ``pid-notch`` baseline's fixed notch.
NOTCH_Q = 5.0


def notch_coefficients(omega, period: float, q: float = NOTCH_Q):
    """(b0, b1, b2, a1, a2) of the RBJ notch at ``omega`` rad/s, period ``period`` s (a0 = 1).

    ``omega`` may be a float or a CasADi expression (the coefficients are then computed in
    the step, as Betaflight and PX4 do each loop).
    """
    w0 = omega * period
    alpha = ca.sin(w0) / (2.0 * q)
    c = -2.0 * ca.cos(w0)
    a0 = 1.0 + alpha
    return 1.0 / a0, c / a0, 1.0 / a0, c / a0, (1.0 - alpha) / a0


def biquad_step(coefficients, state, x):
    """(y, state⁺) of one transposed-direct-form-II step of the biquad on input ``x``.

    ``state`` = (s1, s2); y = b0 x + s1, s1⁺ = b1 x − a1 y + s2, s2⁺ = b2 x − a2 y
    (floats or CasADi expressions alike).
    """
    b0, b1, b2, a1, a2 = coefficients
    s1, s2 = state
    y = b0 * x + s1
    return y, (b1 * x - a1 * y + s2, b2 * x - a2 * y)


def notch_response(omega: float, period: float, w, q: float = NOTCH_Q) -> np.ndarray:
    """H(e^{jωT}) of the discrete notch at ``omega`` on the frequencies ``w`` (rad/s), complex."""
    b0, b1, b2, a1, a2 = (float(c) for c in notch_coefficients(float(omega), period, q))
    z1 = np.exp(-1j * np.asarray(w, dtype=float) * period)
    return (b0 + b1 * z1 + b2 * z1**2) / (1.0 + a1 * z1 + a2 * z1**2)


def analog_notch(omega: float, q: float = NOTCH_Q) -> tuple[np.ndarray, np.ndarray]:
    """(numerator, denominator) of N(s) = (s² + Ω²)/(s² + (Ω/Q) s + Ω²), highest power first."""
    return np.array([1.0, 0.0, omega**2]), np.array([1.0, omega / q, omega**2])


@dataclass(frozen=True)
class NotchController:
    """The PD + dynamic-notch step, in the form the simulator takes a controller.

    Attributes
    ----------
    design : Design
        The design it was built from (its absorbers name the notches' axes, frequencies,
        harmonics and ranges; the simulator prescribes the rotor speed from it).
    axes : tuple of str
        The notched axes (those with an absorber), :data:`AXES` order.
    step, signals : casadi.Function
        (y, r, xi, p, rotor_speed) → (out, xi_next, status) and the same with v,
        attitude_star, attitude_ref (without ``rotor_speed`` when :attr:`rotor_input` is False).
    parameters : ndarray
        ``p``: the PD step's parameters, then :func:`notch_layout`'s: per notched axis (Ω,
        harmonic, omega_min, omega_max) in rad/s (harmonic dimensionless; 0 for a fixed
        absorber), then T (s), Q.
    initial_state : ndarray
        ``xi`` at rest: the PD step's, then four notch states per notched axis.
    structure : tuple
        The closed loop's memo key of what the step builds in.
    rotor_input : bool
        True (``design`` has a moving absorber): the step takes ``rotor_speed`` and the loop
        feeds it the one ``design`` prescribes; False: every notch is fixed, four inputs.
    """

    design: Design
    axes: tuple[str, ...]
    step: ca.Function
    signals: ca.Function
    parameters: np.ndarray
    initial_state: np.ndarray
    structure: tuple
    rotor_input: bool = True


def _absorber(design: Design, a: str):
    return design.axes[a].absorbers[0]


def _notch_fields(a: str) -> list[Field]:
    """The entries of axis ``a``'s notch: its absorber's Ω, harmonic and range (a fixed
    absorber: harmonic 0 and the range [Ω, Ω], a notch that does not move)."""
    def moving(attr, fixed):
        return lambda d: getattr(_absorber(d, a), attr) if _absorber(d, a).adaptive else fixed(d)
    return [
        Field(f"notch_omega_{a}", "rad/s", "Ω", f"axis {a} notch nominal centre",
              lambda d: _absorber(d, a).omega),
        Field(f"notch_harmonic_{a}", "-", "k", f"axis {a} notch harmonic of the rotor speed (0: fixed)",
              moving("harmonic", lambda d: 0.0)),
        Field(f"notch_omega_min_{a}", "rad/s", "Ω_min", f"axis {a} notch lowest centre",
              moving("omega_min", lambda d: _absorber(d, a).omega)),
        Field(f"notch_omega_max_{a}", "rad/s", "Ω_max", f"axis {a} notch highest centre",
              moving("omega_max", lambda d: _absorber(d, a).omega)),
    ]


def notch_layout(axes) -> Layout:
    """The notch's parameters after the PD step's: per notched axis (:func:`_notch_fields`),
    then the period T (s) and Q (dimensionless)."""
    return Layout((*(f for a in axes for f in _notch_fields(a)),
                   Field("notch_period", "s", "T", "controller period", lambda d: 1.0 / d.controller.rate),
                   Field("notch_q", "-", "Q", "notch quality factor", lambda d: NOTCH_Q)))


def notch_controller(design: Design, *, name: str = "vdva_pd_notch") -> NotchController:
    """The PD + dynamic notch step of ``design`` (see the module notes)."""
    pd = discrete_controller(design.without_absorbers(), name=f"{name}_pd")
    axes = tuple(a for a in AXES if design.axes[a].absorbers)
    notches = notch_layout(axes)
    n_pd, n_ppd = int(np.size(pd.initial_state)), int(np.size(pd.parameters))
    n_xi, n_p = n_pd + 4 * len(axes), n_ppd + len(notches)
    Y, R = ca.SX.sym("y", 12), ca.SX.sym("r", 12)
    XI, P, W = ca.SX.sym("xi", n_xi), ca.SX.sym("p", n_p), ca.SX.sym(ROTOR_SPEED_INPUT)
    rotor = bool(design.adaptive_absorbers())     # else every notch is fixed: no rotor speed
    ok_y = ca.fabs(ca.sum1(Y)) < ca.inf
    ok_xi = ca.fabs(ca.sum1(XI[n_pd:])) < ca.inf if axes else 1
    notch = ca.if_else(ok_xi, XI[n_pd:], ca.SX.zeros(n_xi - n_pd)) if axes else XI[n_pd:]
    w, ok_w = rotor_speed_guard(W) if rotor else (ca.SX(0.0), ca.SX(1.0))
    par = notches.entries(P[n_ppd:])
    period, q = par["notch_period"], par["notch_q"]
    y_f = [Y[i] for i in range(12)]
    y_s = ca.if_else(ok_y, Y, ca.SX.zeros(12))
    nxt = []
    for j, a in enumerate(axes):
        omega, harmonic, low, high = (par[f.name] for f in _notch_fields(a))
        moving = ca.fmin(ca.fmax(harmonic * w, low), high)
        coeffs = notch_coefficients(ca.if_else(ok_w, moving, omega), period, q)
        k = AXES.index(a)
        for c, i in enumerate((k, 6 + k)):        # the position/angle, then its rate
            s = notch[4 * j + 2 * c:4 * j + 2 * c + 2]
            y_f[i], s_next = biquad_step(coeffs, (s[0], s[1]), y_s[i])
            nxt += [ca.if_else(ok_y, s_next[0], s[0]), ca.if_else(ok_y, s_next[1], s[1])]
    y_pd = ca.if_else(ok_y, ca.vertcat(*y_f), Y)   # a bad measurement reaches the PD's guard
    out, xi_pd, status, v, star, att = pd.signals(y_pd, R, XI[:n_pd], P[:n_ppd])
    status = status + ca.logic_not(ok_w) * (1 << ADAPTIVE_STATUS_BIT)
    xi_next = ca.vertcat(xi_pd, *nxt)
    ins, names = [Y, R, XI, P, *([W] if rotor else [])], \
        ["y", "r", "xi", "p", *([ROTOR_SPEED_INPUT] if rotor else [])]
    step = ca.Function(name, ins, [out, xi_next, status], names, ["out", "xi_next", "status"])
    signals = ca.Function(f"{name}_signals", ins, [out, xi_next, status, v, star, att], names,
                          ["out", "xi_next", "status", "v", "attitude_star", "attitude_ref"])
    params = np.concatenate([pd.parameters, notches.values(design)])
    return NotchController(design=design, axes=axes, step=step, signals=signals,
                           parameters=params,
                           initial_state=np.concatenate([pd.initial_state, np.zeros(4 * len(axes))]),
                           structure=(name, axes, repr(design.without_absorbers()), rotor),
                           rotor_input=rotor)
