"""The defaults of an absorber's frequency estimator: its rate Γ, its SOGI's width, its loss ratio and freeze.

An absorber with ``source = "estimate"`` declares its
:class:`~vdva_design.design.EstimatorSettings`; what it leaves unset is resolved here, on its
declared range and the controller period, into the
:class:`~vdva_design.model.frequency_estimator.SogiFll` the step runs
(:func:`absorber_estimator`). The defaults are set for ramps of :data:`RAMP_RATE`, the moving
scenarios': Γ = :data:`FLL_RATE` within the bound k·ω_min/2 below the SOGI's bandwidth, the
narrowest SOGI that rate allows, a loss ratio twice the residual such a ramp leaves, and a
freeze at least twice the SOGI's ring-down.
"""

from __future__ import annotations

import math

from vdva_design.design import Absorber, EstimatorSettings
from vdva_design.model.frequency_estimator import SogiFll

__all__ = ["FLL_RATE", "RAMP_RATE", "absorber_estimator", "estimator_damping", "estimator_rate"]

#: The relative rate of frequency change (1/s) an absorber's estimator defaults are set for:
#: 20 %/s, the ramps of the moving scenarios (issue 13).
RAMP_RATE = 0.2
#: An absorber estimator's default FLL rate Γ, 1/s (RAMP_RATE followed 2 % behind). On
#: paper-1-moving (`optimal` tuning) the least of φ, θ over the model plant and the rigid
#: body: 20.9 dB at Γ = 6.7, 23.8 at 10; 11.9 (rigid body) at the bound k = √2 (Γ = 50 on φ).
FLL_RATE = 10.0


def estimator_rate(s: EstimatorSettings, omega_min: float) -> float:
    """Γ (1/s) of settings ``s`` on a range from ``omega_min`` (rad/s): ``gain``, or
    :data:`FLL_RATE` capped at the bound k·ω_min/2 (k = √2 when ``k`` is None).

    >>> estimator_rate(EstimatorSettings(), 3.5), estimator_rate(EstimatorSettings(), 70.0)
    (2.4748737341529163, 10.0)
    """
    if s.gain is not None:
        return s.gain
    return min(FLL_RATE, 0.5 * (math.sqrt(2.0) if s.k is None else s.k) * omega_min)


def estimator_damping(s: EstimatorSettings, omega_min: float) -> float:
    """k of settings ``s``: ``k``, or the narrowest SOGI the rate Γ allows, 2Γ/ω_min, yet at
    least 8·RAMP_RATE/Γ (a RAMP_RATE ramp followed RAMP_RATE/Γ behind leaves a residual of
    about 2·RAMP_RATE/(kΓ), at most a quarter of the amplitude), and at most √2.

    >>> [round(estimator_damping(EstimatorSettings(), w), 4) for w in (3.5, 70.0, 1000.0)]
    [1.4142, 0.2857, 0.16]
    """
    if s.k is not None:
        return s.k
    rate = estimator_rate(s, omega_min)
    return min(math.sqrt(2.0), max(2.0 * rate / omega_min, 8.0 * RAMP_RATE / rate))


def absorber_estimator(ab: Absorber, period: float) -> SogiFll:
    """The :class:`SogiFll` of a ``source = "estimate"`` absorber ``ab`` at period T (s): its
    :class:`~vdva_design.design.EstimatorSettings` on its declared range, the defaults
    resolved. Γ and k: :func:`estimator_rate`, :func:`estimator_damping`. The loss ratio:
    ``loss_ratio``, or twice the residual 2·RAMP_RATE/(kΓ) of a RAMP_RATE ramp and at least
    0.1. The freeze: ``hold_periods``, and at least ln 4/(π k) periods, twice the time
    ln 4/(k ω') the SOGI's amplitude² takes to fall to a quarter once its input has gone.

    >>> est = absorber_estimator(Absorber(5.0, 1.0, "estimate", omega_min=3.5, omega_max=6.5), 1e-3)
    >>> round(est.gain, 3), round(est.k, 3), round(est.loss_ratio, 3), est.hold_periods
    (2.475, 1.414, 0.229, 2.0)
    """
    s = ab.estimator_settings()
    gain, k = estimator_rate(s, ab.omega_min), estimator_damping(s, ab.omega_min)
    loss = s.loss_ratio if s.loss_ratio is not None else max(0.1, 4.0 * RAMP_RATE / (k * gain))
    return SogiFll(period=period, gain=gain, omega_min=ab.omega_min, omega_max=ab.omega_max, k=k,
                   amplitude_min=s.amplitude_min, lock_threshold=s.lock_threshold,
                   lock_time=s.lock_time, loss_ratio=loss,
                   hold_periods=max(s.hold_periods, math.log(4.0) / (math.pi * k)))
