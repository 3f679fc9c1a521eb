"""Absorbers whose frequency follows the rotor speed: Ω_k, cos Ω_kT, sin Ω_kT and k_a in the step.

A ``source = "rotor"`` absorber (:class:`~vdva_design.design.Absorber`) is tuned, at every
step, to a harmonic of the measured rotor speed w (the step's input ``rotor_speed``):

    Ω_k = clamp(harmonic · w, omega_min, omega_max)                 (rad/s)

and its exact ZOH map (:func:`~vdva_design.model.absorber_zoh.absorber_zoh_map`) takes
cos Ω_kT and sin Ω_kT computed in the step, not the parameters a fixed absorber's map takes:
by their Taylor polynomials over the declared range Ω_kT ≤ ω_max·T, truncated below half an
ulp of the step's precision (:mod:`vdva_design.model.small_angle`, :func:`absorber_span`; no
libm call). Its stiffness follows the design's
``stiffness_law``: ``"constant-ma"`` (the paper's m_a = M/2 at every frequency) gives
k_a = k_a,nominal · (Ω_k/Ω)², ``"constant-ka"`` keeps k_a,nominal. The absorber's state
carries over from step to step, so a change of Ω_k changes the resonator it is advanced
by, not its position: the slowly-varying analysis
(:mod:`vdva_design.analysis.frequency_range`) bounds how fast that may happen.

**The state of a moving absorber is (η, χ = η̇/Ω_k)**, not (η, η̇): the normalised
oscillator of an adaptive notch or a SOGI. Its exact ZOH map is the rotation
(η − e, χ) ↦ R(Ω_kT)(η − e, χ) (:func:`~vdva_design.model.absorber_zoh.absorber_zoh_map`
with Ω = 1), so at a frozen Ω it is the fixed absorber's map in other coordinates (the
same eigenvalues, the same proofs), and when Ω moves the oscillator keeps its amplitude:
a disturbance A·sin θ(t) of constant A and moving ω = θ̇ is modelled exactly up to its
term A ω̇ cos θ (relative size ω̇/ω²: 0.04 at 5 rad/s and 20 %/s). With (η, η̇) every
change of Ω would leave η̇ at the old frequency's amplitude and the loop would have to
absorb the mismatch (on the paper's ψ axis, whose absorber mode decays slowly, that cost
the rejection on ``paper-1-moving``: 4 dB instead of above 20).

**The stiffness law and the disturbance's amplitude.** The absorber's force k_a(η − e)
cancels the disturbance, so the amplitude of η − e is A/k_a. With ``"constant-ka"`` it stays
the same when Ω moves: the matched law for a disturbance of constant amplitude (the
scenarios' ramps). With ``"constant-ma"`` (k_a ∝ Ω_k²) it is matched to a force ∝ ω², a
rotor imbalance m_u r ω², and keeps the loop's absorber-to-vehicle mass ratio (its frozen
poles scale with Ω): the paper's tuning, the default.

**What w is.** The mean rotor speed, rad/s, ≥ 0: the mean of the four rotors' speed
magnitudes, as ESC telemetry or an RPM sensor gives it (eRPM·2π/60 divided by the motor's
pole pairs). A negative w clamps every Ω_k to its omega_min. The Eq. 3 plant has no rotor
speeds, so the simulator prescribes w (:mod:`vdva_design.sim.loop_functions`).

**The guard (status bit 11).** A non-finite w (NaN, ±Inf) puts every moving absorber at
its nominal Ω, with the nominal cos ΩT, sin ΩT and k_a of the parameters (the step a fixed
absorber would take), and sets bit 11 of the status word
(:data:`~vdva_design.model.status_word.ADAPTIVE_STATUS_BIT`); the step is otherwise normal
(the measurement and the state are good, so the output is the law's). A finite w is never
refused: the clamp keeps Ω_k in the declared range that the frozen-frequency proofs cover.

Parameters of the step per moving absorber (after its k_a, Ω, cos ΩT, sin ΩT):
``harmonic_A_K`` (k), ``omega_min_A_K``, ``omega_max_A_K`` (rad/s); once per design, after
the limits: ``period`` (T = 1/rate, s). The omega_min, omega_max entries are divisors of the
guarded step's parameter check (they must be > 0, as every Ω).
"""

from __future__ import annotations

import math

import casadi as ca

from vdva_design.design import Absorber, Design
from vdva_design.model.small_angle import ANY_RANGE, AngleSpan, cos_sin

__all__ = [
    "ROTOR_SPEED_INPUT",
    "absorber_frequency",
    "absorber_parameter_names",
    "absorber_span",
    "frequency_numbers",
    "has_rotor_input",
    "moving_numbers",
    "rotor_speed_guard",
]

#: Name of the step's frequency input: the measured mean rotor speed w, rad/s (1 entry).
ROTOR_SPEED_INPUT = "rotor_speed"


def has_rotor_input(design: Design) -> bool:
    """True when the step of ``design`` takes the rotor speed input (it has a ``"rotor"`` absorber)."""
    return bool(design.rotor_absorbers())


def absorber_parameter_names(axis: str, k: int) -> list[str]:
    """The step's extra parameters of moving absorber ``k`` of ``axis`` (after its four)."""
    return [f"harmonic_{axis}_{k}", f"omega_min_{axis}_{k}", f"omega_max_{axis}_{k}"]


def rotor_speed_guard(w):
    """(w or 0, 1 when w is finite) for a CasADi scalar ``w``: NaN fails |w| < ∞."""
    ok = ca.fabs(w) < ca.inf
    return ca.if_else(ok, w, 0.0), ok


def absorber_span(ab: Absorber, design: Design) -> AngleSpan:
    """The range of Ω_kT of moving absorber ``ab`` of ``design`` and its precision: the
    :class:`~vdva_design.model.small_angle.AngleSpan` its series are built for
    (τ_max = omega_max / rate, rad); a fixed absorber's: the default (it has none).

    >>> ab = Absorber(5.0, 0.49, source="rotor", harmonic=2.0, omega_min=3.5, omega_max=6.5)
    >>> absorber_span(ab, Design())
    AngleSpan(tau_max=0.0065, precision='double')
    """
    if not ab.adaptive:
        return AngleSpan()
    return AngleSpan(tau_max=ab.omega_max / design.controller.rate,
                     precision=design.controller.precision)


def absorber_frequency(ab: Absorber, par: dict, axis: str, k: int, w, ok,
                       span: AngleSpan = ANY_RANGE):
    """(Ω_k, cos Ω_kT, sin Ω_kT, k_a) of absorber ``k`` of ``axis`` in the step (CasADi).

    ``par``: the step's parameters by name; ``w``, ``ok``: :func:`rotor_speed_guard` of the
    rotor speed input. A fixed absorber gets its parameters; a ``"rotor"`` one its clamped
    harmonic of ``w`` (the nominal parameters when ``ok`` is 0); an ``"estimate"`` one
    takes its estimate as ``w`` (:mod:`vdva_design.model.estimating_absorbers`). ``span``:
    the range of Ω_kT the cos and sin polynomials are built for (:func:`absorber_span`; the
    default covers any valid range, at more terms).
    """
    omega, ka = par[f"omega_{axis}_{k}"], par[f"ka_{axis}_{k}"]
    cos_n, sin_n = par[f"cos_{axis}_{k}"], par[f"sin_{axis}_{k}"]
    if not ab.adaptive:
        return omega, cos_n, sin_n, ka
    if ab.estimated:        # w is the estimate Ω_k itself, already in the range
        return moving_numbers(ab, par, axis, k, w, span)
    harmonic, low, high = (par[n] for n in absorber_parameter_names(axis, k))
    moving, cos_m, sin_m, ka_m = moving_numbers(ab, par, axis, k,
                                                ca.fmin(ca.fmax(harmonic * w, low), high), span)
    return (ca.if_else(ok, moving, omega), ca.if_else(ok, cos_m, cos_n),
            ca.if_else(ok, sin_m, sin_n), ca.if_else(ok, ka_m, ka))


def moving_numbers(ab: Absorber, par: dict, axis: str, k: int, moving, span: AngleSpan = ANY_RANGE):
    """(Ω_k, cos Ω_kT, sin Ω_kT, k_a) of moving absorber ``k`` of ``axis`` at frequency
    ``moving`` (rad/s, CasADi), its stiffness law applied to the nominal k_a of ``par``; cos
    and sin by :func:`~vdva_design.model.small_angle.cos_sin` over ``span``."""
    omega, ka = par[f"omega_{axis}_{k}"], par[f"ka_{axis}_{k}"]
    cos_m, sin_m = cos_sin(moving * par["period"], span)
    ka_moving = ka * (moving / omega) ** 2 if ab.stiffness_law == "constant-ma" else ka
    return moving, cos_m, sin_m, ka_moving


def frequency_numbers(ab: Absorber, stiffness: float, w: float, period: float
                      ) -> tuple[float, float, float, float]:
    """:func:`absorber_frequency` in floats: (Ω_k rad/s, cos Ω_kT, sin Ω_kT, k_a) at rotor
    speed ``w`` (rad/s), nominal stiffness ``stiffness`` (k_a at Ω) and period ``period`` (s).

    Examples
    --------
    >>> ab = Absorber(5.0, 0.49, source="rotor", harmonic=2.0, omega_min=3.5, omega_max=6.5)
    >>> [round(v, 6) for v in frequency_numbers(ab, 12.25, 3.0, 1e-3)]      # 2·3 = 6 rad/s
    [6.0, 0.999982, 0.006, 17.64]
    >>> frequency_numbers(ab, 12.25, 10.0, 1e-3)[0]                        # clamped
    6.5
    >>> frequency_numbers(ab, 12.25, math.nan, 1e-3)[0]                    # the guard: Ω
    5.0
    """
    if not ab.adaptive or not math.isfinite(w):
        return ab.omega, math.cos(ab.omega * period), math.sin(ab.omega * period), stiffness
    omega = min(max(ab.harmonic * w, ab.omega_min), ab.omega_max)
    ka = stiffness * (omega / ab.omega) ** 2 if ab.stiffness_law == "constant-ma" else stiffness
    return omega, math.cos(omega * period), math.sin(omega * period), ka
