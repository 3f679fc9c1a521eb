r"""Absorbers tuned by an online frequency estimator (``source = "estimate"``): the SOGI-FLL in the step.

Each such absorber carries a SOGI-FLL (:mod:`vdva_design.model.frequency_estimator`, whose
notes give the algorithm and its lock and hold logic, and whose
:func:`~vdva_design.model.frequency_estimator.sogi_fll_step` is its one definition, built
here on the step's parameters) in the controller state. At every step:

1. the absorber's frequency is the estimate at the step's start,
   Ω_k = clamp(Ω + δω, omega_min, omega_max), with cos Ω_kT, sin Ω_kT and its stiffness
   law's k_a computed in the step, exactly as a ``"rotor"`` absorber's
   (:mod:`vdva_design.model.adaptive_absorbers`: the state (η, η̇/Ω_k), the same proofs);
2. the estimator is advanced by one period on the disturbance force the axis's observer
   sees (N, or N·m).

**The observer.** With M the axis's mass or inertia and a_k the acceleration Eq. 3
(:func:`~vdva_design.model.equations.plant_accelerations`) gives the axis at the measured
state under the step's saturated (u, τ) and no disturbance, a disturbance force d over the
period changes the measured rate by T d/M beyond the model's prediction:

.. math:: \hat d_k = \frac{M \dot q_k - M(\dot q_{k-1} + T a_{k-1})}{T},

low-passed at :data:`OBSERVER_BANDWIDTH` × omega_max (first order, exact for a held input:
α = 1 − e^{−ω_q T}), which takes the noise of the difference and leaves the range's phase
within about 15°. On the model plant d̂ is the disturbance, delayed by about T/2 + 1/ω_q
and independent of the loop: the estimator sees neither the loop's own modes nor the
absorber's. The measured tilt is limited before Eq. 3 as in the law.

**Why the observer, and not the axis error or the absorber's force.** At lock the error has
*no* component at the disturbance's frequency (that is the rejection), so an estimator on e
would lose its signal exactly when it is right. The absorber's force k_a(η − e) (the input
of an earlier version) is the disturbance's at lock, but when the disturbance vanishes it
rings down with the closed loop's own modes, at their frequencies: a slow estimator (x, y
of the paper's vehicle, Γ = 2.5 1/s) followed that ring-down by up to 46 % before it
faded. d̂ drops to zero within a few samples, so the residual |d̂ − v'| jumps to the
amplitude, the estimate freezes in one step and the hold is flagged once the SOGI has rung
down (measured: every axis holds within 0.5 %, flagged within 0.4 s,
:mod:`vdva_design.sim.estimator_lock`). What d̂ also holds: on a plant other than Eq. 3 the
model's mismatch, and the motor lag (a_k takes the commanded inputs, after saturation, as
applied at once). On the rigid body the tilt the x and y loops command to reject their
disturbances (5 rad/s) puts tones of 5–25 rad/s into φ and θ (about 5 % of their
disturbance) and products of φ and θ at 10 and 20 rad/s into ψ (13 % of its disturbance,
scaled within the rotors' yaw authority): a wide SOGI (k = √2 at the rate bound) lets the
FLL wander with them, hence the defaults' narrow SOGI at a moderate rate
(:class:`~vdva_design.design.EstimatorSettings`). Measured on ``paper-1-moving``
(:mod:`vdva_design.pipeline.adaptive_comparison`, `optimal` tuning): at least 24 dB on z, φ,
θ, ψ on the model plant and on φ, θ of the rigid body, but 16.5 dB on the rigid body's ψ,
whose coupled tones at 2/3 and 1/3 of its frequency one SOGI-FLL cannot tell from it at the
ramp's speed (a multiresonant FLL, one SOGI per known tone, would). With a 10 ms motor lag on
the rigid body the estimators still lock and hold (``tests/test_estimated_absorbers.py``):
the lag's error is at the frequency of the force the step commands. The observer's model
is Eq. 3 also under ``attitude_model = "rigid-body"``.

**The state** of each estimated absorber, after its (η, χ): ten reals, chosen so that
the zero state is the estimator at rest at the nominal Ω and the observer at rest (the
guards reset a non-finite state to zero, :mod:`vdva_design.model.discrete_controller`):

=========== ===================================================== ============
sogiv       SOGI output v'                                        N or N·m
sogiqv      SOGI quadrature output q v'                           N or N·m
flldomega   δω = ω' − Ω, the estimate's offset from nominal       rad/s
fllfit      1 − the filtered normalised error (locked: > 1 − thr) —
fllpower    low-passed amplitude² of (v', qv')                    (N or N·m)²
sogilast    the previous input sample (the SOGI's extrapolation): N or N·m
            the observer's low-passed d̂, also its filter's state
fllfrozen   steps left with ω' frozen after a sudden residual     steps
            (real: frozen while > 0)
flltrack    1 while tracking, 0 while holding (no signal)         —
fllevidence periods a force above amplitude_min has lasted (the gate) periods
obsmomentum M(q̇ + T a): the momentum Eq. 3 predicts next step    N·s or N·m·s
=========== ===================================================== ============

**Status bits** (set by the law on a good step; declared, with their meanings, in
:mod:`vdva_design.model.status_word`): 12, ``HELD_STATUS_BIT`` — an estimated absorber
holds its frequency (no evidence of a tone: the observed force below ``amplitude_min``, or
above it for less than the gate's periods; or fading since a sudden loss: the disturbance
vanished, or is not yet there); 13, ``UNLOCKED_STATUS_BIT`` — an
estimated absorber is not locked.

Parameters per estimated absorber, after its k_a, Ω, cos ΩT, sin ΩT: omega_min, omega_max
(rad/s), then :data:`ESTIMATOR_PARAMETERS` (suffixed ``_<axis>_<k>``); the design's
``period`` T (s) follows the limits.
"""

from __future__ import annotations

import math

import numpy as np

from vdva_design.design import POSITION_AXES, Absorber
from vdva_design.model.estimator_defaults import absorber_estimator
from vdva_design.model.frequency_estimator import (
    ESTIMATOR_STATE,
    FLL_PARAMETERS,
    fll_numbers,
    sogi_fll_estimate,
    sogi_fll_step,
)
from vdva_design.model.small_angle import ANY_RANGE, AngleSpan

__all__ = [
    "AXIS_INERTIA",
    "ESTIMATOR_PARAMETERS",
    "OBSERVER_BANDWIDTH",
    "OBSERVER_STATE",
    "POSITIVE_PARAMETERS",
    "describe_estimator_name",
    "estimate_omega",
    "estimator_cases",
    "estimator_numbers",
    "estimator_parameter_names",
    "estimator_state_names",
    "estimator_update",
    "observer_update",
]

#: The disturbance observer's state entries (module notes), after the estimator's
#: (:data:`~vdva_design.model.frequency_estimator.ESTIMATOR_STATE`).
OBSERVER_STATE = ("obsmomentum",)
#: The step's parameter of each axis's mass or inertia M (Eq. 14's loop M ë = v + d).
AXIS_INERTIA = {"x": "m", "y": "m", "z": "m", "phi": "Jx", "theta": "Jy", "psi": "Jz"}
#: The observer's low-pass bandwidth over the absorber's omega_max (module notes).
OBSERVER_BANDWIDTH = 4.0
#: The estimator's parameters beyond the range, in order, with their meaning and unit: the
#: SOGI-FLL's, then the observer's.
ESTIMATOR_PARAMETERS = {
    **FLL_PARAMETERS,
    "obsalpha": "1 - exp(-OBSERVER_BANDWIDTH omega_max period) of the observer's low-pass, -",
}
#: Parameters that must be > 0 (the step divides by them).
POSITIVE_PARAMETERS = ("fllampmin", "fllgate")

_STATE_TEXT = {
    "sogiv": ("SOGI output v'", "force"), "sogiqv": ("SOGI quadrature output qv'", "force"),
    "flldomega": ("estimate offset omega' - Omega", "rad/s"),
    "fllfit": ("1 - filtered normalised error", "-"),
    "fllpower": ("low-passed amplitude^2", "force^2"),
    "sogilast": ("previous estimator input", "force"),
    "fllfrozen": ("steps left with the estimate frozen (frozen while > 0)", "steps"),
    "flltrack": ("1 tracking, 0 holding", "-"),
    "fllevidence": ("periods a force above amplitude_min has lasted (the tone gate)", "-"),
    "obsmomentum": ("observer: M (dq + T a), the momentum Eq. 3 predicts", "momentum"),
}


def estimator_state_names(axis: str, k: int) -> list[str]:
    """The state entries of the estimator of absorber ``k`` of ``axis`` (after its η, χ)."""
    return [f"{n}_{axis}_{k}" for n in (*ESTIMATOR_STATE, *OBSERVER_STATE)]


def estimator_parameter_names(axis: str, k: int) -> list[str]:
    """The parameters of estimated absorber ``k`` of ``axis`` (after its k_a, Ω, cos, sin)."""
    return [f"omega_min_{axis}_{k}", f"omega_max_{axis}_{k}",
            *(f"{n}_{axis}_{k}" for n in ESTIMATOR_PARAMETERS)]


def describe_estimator_name(name: str) -> str | None:
    """A one-line meaning and unit of an estimator state or parameter ``name`` (C comments),
    None when ``name`` is neither.

    >>> describe_estimator_name("sogiv_z_0")
    "axis z absorber 1 estimator: SOGI output v', N"
    >>> describe_estimator_name("beta0_z") is None
    True
    """
    parts = name.split("_")
    kind = parts[0]
    if len(parts) != 3 or (kind not in _STATE_TEXT and kind not in ESTIMATOR_PARAMETERS):
        return None
    axis, k = parts[1:]
    force = "N" if axis in POSITION_AXES else "N m"
    if kind in _STATE_TEXT:
        what, unit = _STATE_TEXT[kind]
    elif kind in ESTIMATOR_PARAMETERS:
        what, unit = ESTIMATOR_PARAMETERS[kind].rsplit(", ", 1)
        unit = force if unit == "N or N m" else unit
    unit = unit.replace("momentum", f"{force} s").replace("force", force)
    return f"axis {axis} absorber {int(k) + 1} estimator: {what}, {unit}"


def estimator_numbers(ab: Absorber, period: float) -> list[float]:
    """The parameter values of :func:`estimator_parameter_names` for ``ab`` at period T (s),
    in that order (the FLL's by :func:`fll_numbers`, in :data:`ESTIMATOR_PARAMETERS`'s)."""
    fll = dict(zip(FLL_PARAMETERS, fll_numbers(absorber_estimator(ab, period)), strict=True))
    value = {**fll, "obsalpha": -math.expm1(-OBSERVER_BANDWIDTH * ab.omega_max * period)}
    return [ab.omega_min, ab.omega_max, *(value[n] for n in ESTIMATOR_PARAMETERS)]


def _fll_inputs(par: dict, axis: str, k: int) -> dict:
    """The :data:`~vdva_design.model.frequency_estimator.FLL_INPUTS` of absorber ``k`` of
    ``axis`` from the step's parameters ``par`` (by name)."""
    p = {"omega": par[f"omega_{axis}_{k}"], "omega_min": par[f"omega_min_{axis}_{k}"],
         "omega_max": par[f"omega_max_{axis}_{k}"], "period": par["period"]}
    return {**p, **{n: par[f"{n}_{axis}_{k}"] for n in FLL_PARAMETERS}}


def estimate_omega(par: dict, axis: str, k: int, state):
    """Ω_k = clamp(Ω + δω, omega_min, omega_max): the estimate at the step's start (CasADi;
    ``state``: the estimator's entries)."""
    return sogi_fll_estimate(_fll_inputs(par, axis, k), state)


def estimator_update(par: dict, axis: str, k: int, state, v, span: AngleSpan = ANY_RANGE):
    """One period of the estimator of absorber ``k`` of ``axis`` in the step (CasADi):
    :func:`~vdva_design.model.frequency_estimator.sogi_fll_step` on the step's parameters.

    ``par``: the step's parameters by name; ``state``: its nine entries
    (:data:`~vdva_design.model.frequency_estimator.ESTIMATOR_STATE`); ``v``: the observer's
    raw disturbance force (N or N·m, :func:`observer_update`), low-passed here into the
    estimator's input d̂ = last + obsalpha (v − last) (the filter's state is the estimator's
    previous input ``sogilast``: one entry, not two equal ones); ``span``: the range of ω'T
    its SOGI's series are built for
    (:func:`~vdva_design.model.adaptive_absorbers.absorber_span`). Returns (Ω_k the absorber
    uses this step, the next nine entries, held, unlocked) — the last two 0/1, for status
    bits 12 and 13.
    """
    last = state[ESTIMATOR_STATE.index("sogilast")]
    force = last + par[f"obsalpha_{axis}_{k}"] * (v - last)
    return sogi_fll_step(_fll_inputs(par, axis, k), state, force, span)


def observer_update(par: dict, axis: str, k: int, state, rate, accel):
    """One period of the disturbance observer of estimated absorber ``k`` of ``axis`` (CasADi).

    ``state``: its one entry (:data:`OBSERVER_STATE`); ``rate``: the axis's measured rate
    q̇_k this step (m/s or rad/s); ``accel``: the acceleration a_k Eq. 3 gives the axis at the
    measured state under this step's (u, τ) without disturbance (m/s² or rad/s²). Returns
    (the raw estimate of the disturbance force, N or N·m, which :func:`estimator_update`
    low-passes; the next entry). With M the axis's mass or inertia, over one period
    d̂ = (M q̇_k − M (q̇_{k−1} + T a_{k−1}))/T (module notes).
    """
    (momentum,) = state
    period = par["period"]
    inertia = par[AXIS_INERTIA[axis]]
    return (inertia * rate - momentum) / period, [inertia * (rate + period * accel)]


def estimator_cases(names, xi: np.ndarray, forces: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Test states (rows of ``xi``, entries ``names``) whose estimators are where a flying
    one is: the SOGI outputs and the last input (the observer's low-passed d̂) at the scale of the
    observed force of that row (``forces``: the next state of the same inputs, whose
    ``sogilast`` entries are the forces, N or N·m), the observer's momentum near the one
    predicted for the row, the power about its square, the estimate across the range, the
    lock quality on either side of its threshold, frozen counts, tracking and holding.
    The law is checked where its branches are taken and its float rounding is that of a
    flight (a force of 400 N beside a SOGI state of 0.5 would test only the cancellation of
    numbers no estimator holds)."""
    xi = np.array(xi, dtype=float)
    n = len(xi)
    index = {name: j for j, name in enumerate(names)}
    # the observers' entries from a generator of their own (seeded by n): ``rng``'s stream,
    # and so every other case a caller draws after, is that of the estimator alone
    obs_rng = np.random.default_rng(n)
    for j, name in enumerate(names):
        kind, axis, k = [*name.split("_"), "", ""][:3]
        if kind != "sogiv":
            continue
        v = forces[:, index[f"sogilast_{axis}_{k}"]]
        # at the force's scale (at least 1), or far below amplitude_min (holding): between
        # the two the FLL's 1/amplitude² makes it a test of the force's own rounding
        amp = np.maximum(np.abs(v), 1.0) * rng.uniform(0.5, 1.5, n) * rng.choice([1.0, 1.0, 1e-5], n)
        phase = rng.uniform(-math.pi, math.pi, n)
        xi[:, j], xi[:, index[f"sogiqv_{axis}_{k}"]] = amp * np.cos(phase), amp * np.sin(phase)
        xi[:, index[f"sogilast_{axis}_{k}"]] = v * rng.uniform(0.9, 1.1, n)
        xi[:, index[f"fllpower_{axis}_{k}"]] = amp * amp * rng.choice([0.5, 0.9, 1.2, 3.0, 8.0], n)
        xi[:, index[f"flldomega_{axis}_{k}"]] = rng.uniform(-0.4, 0.4, n) * 20.0
        xi[:, index[f"fllfit_{axis}_{k}"]] = rng.uniform(0.8, 1.0, n)
        xi[:, index[f"fllfrozen_{axis}_{k}"]] = rng.choice([0.0, 1.0, 2.0, 50.0], n)
        xi[:, index[f"flltrack_{axis}_{k}"]] = rng.choice([0.0, 1.0], n)
        # the observer's momentum within about a period (1e-3 s) of force of the one this
        # step predicts: d̂ at the scale of the row's forces, not a random state over T
        momentum = forces[:, index[f"obsmomentum_{axis}_{k}"]]
        jitter = 1e-3 * np.maximum(np.abs(v), 1.0) * obs_rng.normal(size=n)
        xi[:, index[f"obsmomentum_{axis}_{k}"]] = momentum + jitter
        # the gate's count: none, part of it, the full count (:class:`SogiFll`'s gate_periods)
        xi[:, index[f"fllevidence_{axis}_{k}"]] = obs_rng.choice([0.0, 2.5, 5.0], n)
    return xi
