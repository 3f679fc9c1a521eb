"""The thresholds of the design check, in one documented table.

Every number the design check (:func:`vdva_design.analysis.checks.check_design`) compares a
result against, and the one tuner constraint derived from the check, lives in
:class:`Thresholds`; :data:`THRESHOLDS` is the default every stage uses. The module
imports nothing of the package, so the check (:mod:`vdva_design.analysis.checks`) and the
tuners (:mod:`vdva_design.tuning.cascade`, :mod:`vdva_design.tuning.search`) read the same values
without importing each other.

======================== ======= ===== ===============================================
field                    value   kind  unit, meaning
======================== ======= ===== ===============================================
``rejection_min_db``     20      hard  dB: attenuation at every Ω_k (and band level)
``separation_min``       5       hard  –: min |pole| of φ, θ over max |pole| of x, y
``phase_margin_min_deg`` 30      soft  degrees: phase margin at every gain crossover
``stability_margin_min`` 0.5     soft  –: inf_ω |1 + L(jω)| = 1/‖S‖∞
``damping_min``          0.1     soft  –: smallest damping ratio −Re p/|p| of a pole
``decay_fraction_min``   0.1     soft  –: slowest decay rate over the proved ceiling
``tuner_decay_kept_min`` 0.25    tuner –: share of its decay rate a tuned loop keeps sampled
``motor_lag_factor_min`` 1.25    soft  –: largest tolerated τ_m over the vehicle's τ_m
``tuner_lag_factor``     1.3     tuner –: the motor lag the tuners hold, over τ_m
``lag_yaw_max``          0.5     model rad: the largest |ψ| the hover lag limit assumes
``hover_lag_factor``     0.93    model –: the share of the hover loop's lag limit allowed
``lock_time_max``        4       run   s: an estimator locked for good within it
``hold_drift_max``       0.02    run   –: drift after a loss (of Ω) still called holding
``rejection_lost_db``    6       run   dB: below it a moving absorber's rejection is lost
``comparison_margin_db`` 40      run   dB: vdva's lead over PID the comparison asks for
``estimator_separation`` 0.25    soft  –: least worst decay over the range, over Γ
======================== ======= ===== ===============================================

*Hard* thresholds fail the check (``DesignCheck.failures``); *soft* ones are quality
notes (``DesignCheck.warnings``); *run* ones judge flights, not the design: the
estimators' lock and hold (:mod:`vdva_design.report.moving_section`), rejection during a
frequency change (:mod:`vdva_design.sim.moving_metrics`) and the baselines' comparison
(:mod:`vdva_design.pipeline.comparison_section`). The hard checks that are definitions, not choices,
have no entry: both Hurwitz verdicts, phase and stability margin > 0 (Nyquist),
the sampled loop's spectral radius < 1, and — when the vehicle states its motor time
constant τ_m — every axis stable with that lag: τ_m below the axis' ``tau_limit``
(:class:`vdva_design.analysis.robustness.AxisRobustness`), with no safety factor, so the
verdict predicts the divergence of the flown loop, not a conservative guess of it.

Examples
--------
>>> THRESHOLDS.separation_min, THRESHOLDS.rejection_min_db
(5.0, 20.0)
>>> from dataclasses import replace
>>> replace(THRESHOLDS, phase_margin_min_deg=45.0).phase_margin_min_deg
45.0
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["THRESHOLDS", "Thresholds"]


@dataclass(frozen=True)
class Thresholds:
    """The thresholds of the design check and the tuners' sampled-loop bound.

    Attributes
    ----------
    rejection_min_db : float
        dB, hard. Required attenuation |G_PD(jΩ_k)|/|G(jΩ_k)| of disturbance-to-error
        at every absorber frequency, against the same loop without absorbers; also the
        level whose crossings are the edges of the reported band around Ω_k. 20 dB is a
        factor 10 in error amplitude: the least attenuation for which a virtual absorber
        is worth its two extra states and the phase lag it adds below Ω_k.
    separation_min : float
        Dimensionless, hard. Required time-scale separation of the attitude loops
        (φ, θ) over the position loops (x, y): min |pole| of φ, θ over max |pole| of
        x, y. Eqs. 15–16 assume θ = θ*, φ = φ*; the usual cascade rule puts the inner
        loop 3–10 times faster than the outer, and 5 sits inside that range. The tuners hold it
        as a constraint (:mod:`vdva_design.tuning.cascade`).
    phase_margin_min_deg : float
        Degrees, soft. Below 30° a loop is close to oscillatory and a small extra lag
        (the sample-and-hold delay T/2 costs ω_c·T/2 rad, an actuator lag more) takes
        the margin away; 30°–60° is the textbook design range.
    stability_margin_min : float
        Dimensionless, soft. s_m = inf_ω |1 + L(jω)| = 1/M_s. s_m ≥ 0.5 (M_s ≤ 2, the
        upper end of the usual range) guarantees a gain margin ≥ 1/(1 − s_m) = 2 and a
        phase margin ≥ 2 arcsin(s_m/2) ≈ 29° at once, whatever the loop's shape.
    damping_min : float
        Dimensionless, soft. Smallest damping ratio ζ = −Re p/|p| over the closed-loop
        poles. Below 0.1 a mode needs more than 1/(2πζ) ≈ 1.6 oscillation periods per
        e-fold of its envelope, and a second-order step overshoots by more than 73 %.
    decay_fraction_min : float
        Dimensionless, soft. Slowest decay rate α = −max Re p over the proved decay
        ceiling of the axis (Ω for one absorber): below a tenth the tuning leaves more
        than a factor 10 of convergence speed unused (the paper's x, y: 0.17 of 5 1/s).
    tuner_decay_kept_min : float
        Dimensionless, a constraint of the tuners (:mod:`vdva_design.tuning.cascade`), not a
        check. Sampled at the controller rate, with and without the motor lag the tuners hold
        (``tuner_lag_factor``·τ_m), a tuned loop must decay at −ln ρ/T ≥ this share of its
        continuous decay rate α (ρ the spectral radius, T the period). The check's hard limit
        is ρ < 1; a share of α, not an absolute radius, keeps the rule about the sampling and
        the lag and not the loop's speed (an absolute ρ ≤ 0.999 was a floor of ≈ 1 1/s at
        1 kHz, which clipped slow position loops to 0.01 1/s). 1/4: 1/2 slowed φ enough to
        drop a 1.2 kg vehicle's position loops below its cascade's target.
    motor_lag_factor_min : float
        Dimensionless, soft. When the vehicle states τ_m, an axis whose largest
        tolerated motor time constant (``tau_limit``, s) is below this factor times τ_m
        gets a quality note. The hard limit is ``tau_limit`` > τ_m (no factor: the
        number is a prediction of where the flown loop diverges, and the acceptance
        compares it with simulation). 1.25 leaves room for what the linear model
        omits — an ESC's lag is only roughly first order and grows as the battery
        sags, and τ_m is usually measured to ±20 %.
    tuner_lag_factor : float
        Dimensionless, a constraint of the tuners (:mod:`vdva_design.tuning.search`,
        :mod:`vdva_design.tuning.axis_methods`), not a check. The tuners require every
        loop to stay stable with a motor lag of this factor times τ_m (the sampled loop
        keeping ``tuner_decay_kept_min`` of its decay rate at that lag): a little above
        ``motor_lag_factor_min``, so a tuned design carries no note, the T/2 and exact
        sampled estimates (within 2 % on the designs tested) both clearing it.
    lag_yaw_max : float
        rad, an assumption of the model behind the motor-lag limit
        (:func:`vdva_design.analysis.hover_lag.hover_lag_limit`), not a limit. With
        ``controller.attitude_model = "paper"`` the rigid body mixes the φ and θ loops by
        the yaw ψ (a rotation by ψ: each loop loses up to ψ of phase), so the largest lag
        a vehicle tolerates depends on the yaw it flies at; the limit is the least over
        |ψ| ≤ ``lag_yaw_max``. 0.5 rad is the yaw of Scenario 1 (ψ* from 0.5 to 0, then
        0.5 cos 0.25t), the base of every vehicle's build scenario; the measured rigid-body
        onsets of ``tests/test_lag_onset.py`` are at that yaw. A vehicle that flies at
        larger yaws needs the limit at its own (``hover_lag_limit(design, yaw_max=...)``);
        ``attitude_model = "rigid-body"`` removes the dependence.
    hover_lag_factor : float
        Dimensionless, a stated margin of the motor-lag model. The hover loop's limit
        (``tau_max_vehicle``) is exact for small motions about level hover: on the rigid
        body the onset in a gentle flight is that limit within 1 %. A manoeuvre's tilt
        (up to 0.56 rad in the vehicles' build scenarios) lowers the onset further, which
        a level linearisation does not see; so the check allows this share of it. Measured
        (``tests/test_lag_onset.py``; hover limit at |ψ| ≤ 0.5 rad over the onset in the
        vehicle's own build scenario, sampled mode, rigid body): whoop-25g 0.91,
        quad-500g 0.97 (1.06 with an earlier tuning of the same vehicle: the largest cost
        of a manoeuvre seen, 6 %), heavy-5kg 1.00; with 0.93 the predicted limits are
        0.85, 0.90 and 0.93 of the onsets, all on the safe side within 20 %. Validated on
        those three; quad-1500g's build scenario is not covered: it diverges by rotor
        saturation (its yaw disturbance needs nearly all of the rotors' yaw authority
        c·u) and by its manoeuvre (0.48 rad of tilt), at 0.43 of the hover limit.
    lock_time_max : float
        s, run. The time every estimator must lock within, for good, from a ±30 % initial
        frequency error; the report and the tests hold every estimator to it.
    hold_drift_max : float
        Dimensionless, run. The largest drift of an estimate (a fraction of its frequency)
        after the tone is lost that the report still calls holding.
    rejection_lost_db : float
        dB, run. A moving absorber whose attenuation falls below this has lost its
        rejection: the error is more than half the absorbers-off error (6 dB).
    comparison_margin_db : float
        dB, run. How far below PID's error at Ω vdva's must be for the comparison to call
        it a win (a factor 100).
    estimator_separation : float
        Dimensionless, soft (a note of the moving absorbers' section). The least ratio of
        the loop's worst decay over an estimated absorber's range to its estimator's rate
        Γ: below it each change of the frequency excites absorber modes that outlast many
        estimator time constants (measurements: :mod:`vdva_design.report.moving_section`).
    """

    rejection_min_db: float = 20.0
    separation_min: float = 5.0
    phase_margin_min_deg: float = 30.0
    stability_margin_min: float = 0.5
    damping_min: float = 0.1
    decay_fraction_min: float = 0.1
    tuner_decay_kept_min: float = 0.25
    motor_lag_factor_min: float = 1.25
    tuner_lag_factor: float = 1.3
    lag_yaw_max: float = 0.5
    hover_lag_factor: float = 0.93
    lock_time_max: float = 4.0
    hold_drift_max: float = 0.02
    rejection_lost_db: float = 6.0
    comparison_margin_db: float = 40.0
    estimator_separation: float = 0.25


#: The thresholds every stage applies (the check, the cascade, the decay search).
THRESHOLDS = Thresholds()
