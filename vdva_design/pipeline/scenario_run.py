"""One scenario run — the run, its absorbers-off baseline, metrics, verdict — and its files.

:func:`run_scenario` is the one service behind ``vdva simulate`` and the simulate
stage of ``vdva build``: it simulates a resolved design on a scenario, adds the
baseline when the scenario asks for one (:func:`needs_baseline`), computes the
metrics (:func:`vdva_design.sim.metrics.compute_metrics`), decodes the controller
status bits (:data:`vdva_design.model.status_word.STATUS_WORD`) and keeps a divergence
as data. :func:`write_run` is the one writer of a run's ``trajectory.csv``
(columns :data:`vdva_design.sim.simulate.TRAJECTORY_COLUMNS`) and ``metrics.json``
(:func:`metrics_json`).

``metrics.json``
----------------
One JSON object, keys sorted, the same from ``vdva simulate`` and ``vdva build``
(``simulations/<scenario>/metrics.json``). Keys marked *ok* are present only when
the run completed (``status`` is ``"ok"``); *baseline* only when an absorbers-off
baseline was run.

====================================== =====================================================
``status``                             ``"ok"``, or ``"diverged"`` (the run stopped early)
``scenario``                           scenario name
``mode``                               ``"continuous"``, ``"sampled"`` or ``"c"``
``error``                              null, or why the run stopped (diverged)
``time_s``                             null, or when the run stopped, s (diverged)
``window_s``                           [t0, t1] of the metrics window, s (*ok*)
``axes.<a>.unit``                      ``"m"`` (x, y, z) or ``"rad"`` (phi, theta, psi) (*ok*)
``axes.<a>.rms``, ``axes.<a>.peak``    RMS and max abs of the tracking error over the
                                       window, in ``unit`` (*ok*)
``axes.<a>.amplitude_at_rad_s``        {"Ω": amplitude of the error at Ω rad/s, in
                                       ``unit``} for every disturbance frequency (*ok*)
``axes.<a>.disturbance_rad_s``         frequencies of the disturbances acting on axis
                                       ``a``, rad/s (*ok*)
``axes.<a>.attenuation_db_at_rad_s``   {"Ω": 20·log10(baseline amplitude / amplitude), dB,
                                       null if undefined} at the frequencies of the
                                       disturbances acting over the whole window (started
                                       by t0) (*ok*, *baseline*)
``axes.<a>.attenuation_db``            the smallest of those at the axis's own
                                       frequencies, dB, or null (*ok*, *baseline*)
``peak_inputs``                        max abs over the run: ``u_N`` (N), ``tau_phi_Nm``,
                                       ``tau_theta_Nm``, ``tau_psi_Nm`` (N·m) (*ok*)
``peak_tilt_rad``                      max of arccos(cos φ cos θ) over the run, rad (*ok*)
``peak_phi_rad``, ``peak_theta_rad``   max abs φ, θ over the run, rad (*ok*)
``baseline``                           ``"same scenario, absorbers removed"`` or null (*ok*)
``baseline_error``                     null, or why the absorbers-off baseline diverged
                                       (then no attenuation is given)
``controller_status``                  the status bits the controller raised at any step,
                                       decoded (continuous mode too: its law raises the
                                       limit bits 3-6 and 8, at any RK4 stage of a step)
``limits``                             the controller's limits in this run
                                       (:func:`vdva_design.sim.metrics.limit_summary`):
                                       ``applied`` and ``not_applied`` (the names
                                       ``attitude_reference_tilt``, ``measured_tilt``,
                                       ``thrust``, ``torque``, ``vertical_force_floor``; every
                                       mode applies all five to the inputs that reach the
                                       plant, so ``not_applied`` is ``[]``), the values
                                       ``tilt_limit_rad``, ``thrust_N`` [0, max],
                                       ``max_torque_Nm`` (φ, θ, ψ), ``vertical_force_floor_N``
                                       (0.1 m g); ``reached`` (the limits that acted at some
                                       step), ``fraction`` (of the recorded steps where each
                                       acted), ``first_s`` (when each first acted, s, or
                                       null). The inputs in ``trajectory.csv`` and
                                       ``peak_inputs`` are the applied, saturated ones. Also
                                       for a run that diverged (its steps until the stop)
``status_bits``                        every status bit the controller raised, by its name
                                       (:func:`vdva_design.sim.metrics.status_summary`):
                                       ``bit``, ``meaning``, ``fault``, ``fraction`` (of the
                                       recorded steps), ``window_fraction`` (of the metrics
                                       window's), ``first_s``, ``last_s``, ``at_end`` (*ok*)
``moving``                             present only for a scenario with a moving frequency
                                       (:mod:`vdva_design.scenarios.moving`): one object per
                                       moving disturbance, its error demodulated against its
                                       own phase (:mod:`vdva_design.sim.moving_metrics`):
                                       ``axis``, ``disturbance`` (index), ``omega_range_rad_s``,
                                       ``window_s``, ``window_periods``, ``amplitude_max``,
                                       ``amplitude_median`` (unit of the axis), with a baseline
                                       ``attenuation_db_min``, ``attenuation_db_median``,
                                       ``attenuation_db_max`` (dB),
                                       ``fraction_above_20_db``, ``fraction_below_6_db``, and
                                       ``series`` (``t_s``, ``omega_rad_s``, ``amplitude``,
                                       ``attenuation_db`` every 0.25 s) (*ok*). The ``axes``
                                       entries of such a disturbance are at its *nominal* Ω,
                                       where its error no longer is: read ``moving``
``plant``                              the plant flown (:mod:`vdva_design.scenarios.plant`):
                                       ``model`` (``"ideal"`` or ``"rigid-body"``) and every
                                       :class:`~vdva_design.scenarios.plant.PlantSpec` field
                                       in its units (``motor_time_constant`` null: the
                                       vehicle's; ``rotor_speed_max`` null: no own limit)
``run.design``                         name of the design simulated
``run.backend``                        ``"c"`` (compiled) or ``"vm"`` (CasADi's VM)
``run.duration_s``, ``run.step_s``     scenario duration and integration step, s
``run.samples``                        rows of ``trajectory.csv``
``absorbers_removed``                  true when the scenario removes every absorber
``design_fingerprint``                 :func:`vdva_design.tuning.resolve.design_fingerprint` of the
                                       design that ran
``design.name``, ``design.method``     its name and tuning method (paper, place, optimal)
``design.axes.<a>``                    ``beta0`` (N/m or N·m/rad), ``beta1`` (N·s/m or
                                       N·m·s/rad), ``absorbers``: [{``omega`` rad/s,
                                       ``mass`` kg or kg·m², ``stiffness`` N/m or N·m/rad}]
``design_passed``                      true iff it passes every check
``design_failures``                    its failed checks (see
                                       :func:`vdva_design.report.design_files.design_summary`)
====================================== =====================================================

The file holds nothing that depends on a cache or a clock: two runs of the same
inputs on one machine write the same bytes.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from vdva_design.analysis.adaptive_range import moving_ranges
from vdva_design.analysis.checks import check_design
from vdva_design.analysis.rate_bound import rate_findings
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import Design
from vdva_design.model.status_word import FAULT_BITS, STATUS_MEANINGS, UNLOCKED_STATUS_BIT
from vdva_design.report.design_files import design_summary
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.metrics import Metrics, compute_metrics, limit_summary, status_window_findings
from vdva_design.sim.moving_metrics import MovingMetrics, moving_metrics, moving_metrics_json
from vdva_design.sim.simulate import SimulationError, SimulationResult, simulate
from vdva_design.sim.speed_sensor import sensor_findings
from vdva_design.sim.ulog_run import write_run_ulog
from vdva_design.tuning.resolve import ResolvedDesign

__all__ = ["ScenarioOutcome", "decode_status", "metrics_json",
           "needs_baseline", "plant_json", "run_findings", "run_scenario", "status_findings", "write_run"]


@dataclass
class ScenarioOutcome:
    """One scenario run on one resolved design.

    Attributes
    ----------
    scenario : Scenario
    mode : str
        ``"continuous"``, ``"sampled"`` or ``"c"`` (see :func:`vdva_design.sim.simulate.simulate`).
    resolved : ResolvedDesign
        The design that ran, as resolved (fingerprint, tuning method).
    design_failures : list of str
        Its failed checks (:meth:`vdva_design.analysis.checks.DesignCheck.failures`); empty if it passes.
    result : SimulationResult
        The run; after a divergence, the trajectory up to the stop.
    baseline : SimulationResult or None
        The same scenario with every absorber removed, when it was run and completed.
    metrics : Metrics or None
        Metrics of ``result`` (attenuation against ``baseline`` when there is one);
        None when the run diverged.
    error : SimulationError or None
        Why the run stopped early.
    baseline_error : SimulationError or None
        Why the baseline stopped early (no attenuation then).
    controller_status : list of str
        Messages of the status bits (:data:`~vdva_design.model.status_word.STATUS_WORD`)
        raised at any step.
    moving : list of MovingMetrics or None
        The attenuation during the change of every moving disturbance
        (:func:`~vdva_design.sim.moving_metrics.moving_metrics`); None for a scenario without
        one or a run that diverged.
    """

    scenario: Scenario
    mode: str
    resolved: ResolvedDesign
    design_failures: list[str]
    result: SimulationResult
    baseline: SimulationResult | None = None
    metrics: Metrics | None = None
    error: SimulationError | None = None
    baseline_error: SimulationError | None = None
    controller_status: list[str] = field(default_factory=list)
    moving: list[MovingMetrics] | None = None

    @property
    def design_passed(self) -> bool:
        """True iff the design that ran passes every check."""
        return not self.design_failures

    @property
    def completed(self) -> bool:
        """True iff the run reached the end of the scenario."""
        return self.error is None


def needs_baseline(design: Design, scenario: Scenario) -> bool:
    """Whether a run of ``design`` on ``scenario`` has an absorbers-off baseline.

    It has one when the scenario is disturbed, keeps the absorbers and the design has some:
    the attenuation of an axis is then against the same run with every absorber removed.
    """
    return bool(scenario.disturbances) and scenario.absorbers and any(design.absorber_counts())


def status_findings(status: np.ndarray) -> list[str]:
    """The verdict's lines of a run's status words: each fault bit
    (:data:`~vdva_design.model.status_word.FAULT_BITS`: the controller could not do its job
    at that step) raised at any step, and an estimator still not locked at the run's last step.

    >>> status_findings(np.array([1 << 13, 0]))
    []
    >>> status_findings(np.array([0, 1 << 13 | 1 << 5]))
    ["the controller status at the run's end: an estimated absorber's frequency estimator is not locked"]
    """
    if not status.size:
        return []
    seen = int(np.bitwise_or.reduce(status))
    out = [f"the controller status at some step: {STATUS_MEANINGS[b]}" for b in FAULT_BITS
           if seen >> b & 1]
    if int(status[-1]) >> UNLOCKED_STATUS_BIT & 1:
        out.append(f"the controller status at the run's end: {STATUS_MEANINGS[UNLOCKED_STATUS_BIT]}")
    return out


def run_findings(outcome: ScenarioOutcome) -> list[str]:
    """The verdict's lines of a completed run: :func:`status_findings`, an estimator unlocked
    over the metrics window (:func:`~vdva_design.sim.metrics.status_window_findings`), a
    frequency that moves faster than its moving absorbers' proved rate
    (:func:`~vdva_design.analysis.rate_bound.rate_findings`) and, behind a rotor speed
    sensor, an attenuation during the change below the rejection threshold with the
    sensor's reason (:func:`~vdva_design.sim.speed_sensor.sensor_findings`)."""
    result, design, scenario = outcome.result, outcome.result.design, outcome.scenario
    out = status_findings(result.status)
    if outcome.metrics is not None:
        out += status_window_findings(outcome.metrics.status_bits)
    if design.adaptive_absorbers() and any(d.frequency is not None for d in scenario.disturbances):
        out += rate_findings(scenario, moving_ranges(design))
    if outcome.moving and design.rotor_absorbers():
        out += sensor_findings(result.plant.speed_sensor(), 1.0 / design.controller.rate,
                               outcome.moving, THRESHOLDS.rejection_min_db)
    return out


def decode_status(status: np.ndarray) -> list[str]:
    """The messages of the status bits set in any word of ``status``.

    The bits are those of :data:`~vdva_design.model.status_word.STATUS_WORD` (the discrete
    step's, the rotors', the rotor speed input's and the estimators').

    Examples
    --------
    >>> decode_status(np.zeros(4, dtype=np.int64))
    []
    >>> [STATUS_MEANINGS[5], STATUS_MEANINGS[3]] == decode_status(np.array([0, 1 << 5, 1 << 3, 1 << 5]))[::-1]
    True
    """
    seen = int(np.bitwise_or.reduce(status)) if status.size else 0
    return [msg for bit, msg in STATUS_MEANINGS.items() if seen >> bit & 1]


def run_scenario(resolved: ResolvedDesign, scenario: Scenario, mode: str = "continuous", *,
                 baseline: bool = True, backend: str = "auto",
                 failures: list[str] | None = None) -> ScenarioOutcome:
    """Run ``resolved.design`` on ``scenario``, with its baseline, metrics and verdict.

    Parameters
    ----------
    resolved : ResolvedDesign
        The design the scenario runs on (:func:`vdva_design.tuning.resolve.resolve_scenario`).
    scenario : Scenario
    mode : {"continuous", "sampled", "c"}
        Passed to :func:`vdva_design.sim.simulate.simulate` unchanged.
    baseline : bool
        Also run the absorbers-off baseline when :func:`needs_baseline` says there is one.
    backend : {"auto", "c", "vm"}
        See :func:`vdva_design.sim.closed_loop.closed_loop`.
    failures : list of str, optional
        The design's failed checks when the caller has them; else it is checked here.

    Returns
    -------
    ScenarioOutcome
        A divergence of the run or of its baseline is recorded, never raised.

    Raises
    ------
    ConfigError
        Invalid mode, backend or scenario.
    """
    design = resolved.design
    if failures is None:
        failures = check_design(design).failures()
    try:
        result, error = simulate(design, scenario, mode, backend=backend), None
    except SimulationError as exc:
        result, error = exc.result, exc
    outcome = ScenarioOutcome(scenario=scenario, mode=mode, resolved=resolved,
                              design_failures=list(failures), result=result, error=error,
                              controller_status=decode_status(result.status))
    if error is not None:
        return outcome
    if baseline and needs_baseline(design, scenario):
        try:
            outcome.baseline = simulate(design, replace(scenario, absorbers=False), mode,
                                        backend=backend)
        except SimulationError as exc:
            outcome.baseline_error = exc
    outcome.metrics = compute_metrics(result, baseline=outcome.baseline)
    if any(d.frequency is not None for d in scenario.disturbances):
        outcome.moving = moving_metrics(result, outcome.baseline)
    return outcome


def plant_json(plant: PlantSpec) -> dict:
    """The ``plant`` entry of ``metrics.json``: every field, tuples as lists, ``inf`` as null.

    Examples
    --------
    >>> p = plant_json(PlantSpec())
    >>> p["model"], p["delay_samples"], p["rotor_speed_max"], p["bias"][:2]
    ('ideal', 0, None, [0.0, 0.0])
    """
    out = {}
    for f in fields(PlantSpec):
        value = getattr(plant, f.name)
        if isinstance(value, tuple):
            value = [float(v) for v in value]
        elif isinstance(value, float) and math.isinf(value):
            value = None
        out[f.name] = value
    return out


def metrics_json(outcome: ScenarioOutcome) -> dict:
    """The ``metrics.json`` object of ``outcome`` (schema in the module notes)."""
    result, scenario, error = outcome.result, outcome.scenario, outcome.error
    data = {"status": "ok" if error is None else "diverged", "scenario": scenario.name,
            "mode": outcome.mode,
            "error": None if error is None else str(error),
            "time_s": None if error is None else error.time}
    if outcome.metrics is not None:
        data.update(outcome.metrics.to_dict())
    if outcome.moving is not None:
        data["moving"] = moving_metrics_json(outcome.moving)
    data.update({
        "baseline_error": None if outcome.baseline_error is None else str(outcome.baseline_error),
        "controller_status": list(outcome.controller_status),
        "limits": outcome.metrics.limits if outcome.metrics is not None else limit_summary(result),
        "plant": plant_json(result.plant),
        "run": {"design": result.design.name, "backend": result.backend,
                "duration_s": scenario.duration, "step_s": scenario.step,
                "samples": int(result.t.size)},
        "absorbers_removed": not scenario.absorbers,
        **design_summary(outcome.resolved, outcome.design_failures)})
    return data


def write_run(outcome: ScenarioOutcome, folder: str | Path, *, ulog_rate: float = 0.0,
              rotor_design: Design | None = None) -> list[Path]:
    """Write ``trajectory.csv`` and ``metrics.json`` of ``outcome`` into ``folder`` (created).

    ``ulog_rate`` > 0 (Hz): also ``run.ulg``, the run as a PX4 ULog at that rate
    (:func:`~vdva_design.sim.ulog_run.write_run_ulog`; ``rotor_design``: the design whose
    rotor-driven absorbers name the rotor speed logged, as ``vdva simulate --ulog`` passes it).

    Returns
    -------
    list of Path
        The files written.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = folder / "trajectory.csv", folder / "metrics.json"
    csv_path.write_text(outcome.result.to_csv(), encoding="utf-8", newline="\n")
    text = json.dumps(metrics_json(outcome), indent=2, sort_keys=True, allow_nan=False)
    json_path.write_text(text + "\n", encoding="utf-8", newline="\n")
    if ulog_rate > 0 and outcome.result.t.size:
        return [csv_path, json_path, write_run_ulog(outcome.result, folder / "run.ulg", rate=ulog_rate,
                                                    rotor_design=rotor_design)]
    return [csv_path, json_path]
