"""vdva against the baselines in the nonlinear closed loop: one scenario, every controller, both plants.

Every controller flies the same scenario in the same simulator (:func:`vdva_design.sim.simulate.
simulate`, mode ``sampled``: the discrete step at the design's rate, zero-order hold, the plant
sub-stepped by RK4): vdva (its own step, the one the C runs), vdva with its absorbers removed
(``vdva-pd``) and each baseline of :data:`~vdva_design.analysis.baseline_designs.BASELINES`
(:func:`vdva_design.sim.baseline_flight.flight_controller`: the same feedback-linearising
step with the baseline's per-axis linear law in place of the PD + absorbers, discretised the
same way for every baseline). Plants: ``ideal`` (Eq. 3 with the design's parameters) and
``rigid-body`` (the 6-DoF plant with the design's parameters and the vehicle's motors,
:class:`~vdva_design.scenarios.plant.PlantSpec` defaults).

Per run: the metrics of :func:`vdva_design.sim.metrics.compute_metrics` over the scenario's
window (RMS and peak error, error amplitude at every disturbance frequency, peak inputs),
the settling after each Bézier step of the references (:func:`settling_times`), or, for a run
that left the model's domain, when and why (``diverged``); an unstable controller is reported,
never raised. The attenuation of a controller against vdva at an axis's own disturbance
frequency Ω is 20 log10(A_controller / A_vdva), dB (> 0: vdva's error is smaller).

Examples
--------
>>> from dataclasses import replace
>>> from vdva_design.design import paper_design
>>> from vdva_design.scenarios.parse import get_scenario
>>> s = replace(get_scenario("paper-1-disturbed"), duration=6.0, metrics_window=(5.0, 6.0))
>>> c = simulated_comparison(paper_design(), s, controllers=("pid",), plants=("ideal",))
>>> [(r.controller, r.completed) for r in c.runs]
[('vdva', True), ('vdva-pd', True), ('pid', True)]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from vdva_design.analysis.authority import yaw_authority
from vdva_design.analysis.baseline_compare import linear_comparison
from vdva_design.analysis.baseline_designs import BASELINES
from vdva_design.codegen.law_cost import law_instructions, tools_present
from vdva_design.design import AXES, Design
from vdva_design.model.baseline_law import baseline_law_step, baseline_parameters, sampled_radius
from vdva_design.model.discrete_controller import discrete_controller, law_step
from vdva_design.model.rotors import embedded_parameters
from vdva_design.model.status_word import LIMIT_BITS
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.references import Bezier
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.baseline_flight import flight_controller, step_operations
from vdva_design.sim.metrics import Metrics, compute_metrics
from vdva_design.sim.simulate import SimulationError, SimulationResult, simulate

__all__ = ["LATE_SHIFT", "PLANTS", "SETTLING_BAND", "YAW_FRACTION", "SimulatedComparison", "SimulatedRun",
           "late_window", "settling_times", "simulated_comparison", "within_yaw_authority"]

#: The plants every comparison flies.
PLANTS = ("ideal", "rigid-body")
#: Settling band: |e| within this fraction of the step's size.
SETTLING_BAND = 0.02
#: How much later :func:`late_window` puts the window, s.
LATE_SHIFT = 80.0
#: Status bits of a limit acting: attitude reference tilt-limited (3), thrust (5), torque (6).
_LIMIT_BITS = sum(1 << LIMIT_BITS[n] for n in ("attitude_reference_tilt", "thrust", "torque"))
#: A yaw disturbance beyond the rotors' authority is scaled to this fraction of it
#: (:func:`within_yaw_authority`).
YAW_FRACTION = 1.0 / 3.0


@dataclass(frozen=True)
class SimulatedRun:
    """One controller on one plant.

    Attributes
    ----------
    controller : str
        ``vdva``, ``vdva-pd`` or a baseline name.
    plant : str
    completed : bool
        False: the run left the model's domain (non-finite, or |φ| or |θ| ≥ π/2).
    error : str
        Why it stopped ("" if it completed).
    stop_time : float or None
        When, s.
    metrics : Metrics or None
        Over the scenario's window (None if it stopped).
    settling : dict
        Axis → settling time after its Bézier step, s (``inf``: not settled before the next
        event); only axes with such a step.
    saturated : float
        Fraction of the window's steps on which a limit acted (status bits 3, 5, 6: the
        tilt limit on θ*, φ*, thrust or torque saturation), dimensionless.
    """

    controller: str
    plant: str
    completed: bool
    error: str = ""
    stop_time: float | None = None
    metrics: Metrics | None = None
    settling: dict[str, float] = field(default_factory=dict)
    saturated: float = 0.0

    def amplitude(self, axis: str) -> float | None:
        """Error amplitude at the axis's own (first) disturbance frequency, m or rad."""
        if self.metrics is None or not self.metrics.own_frequencies[axis]:
            return None
        return self.metrics.axes[axis].amplitudes[self.metrics.own_frequencies[axis][0]]


@dataclass(frozen=True)
class SimulatedComparison:
    """Every controller on every plant, one scenario (see the module notes).

    Attributes
    ----------
    scenario : Scenario
    design : Design
        The design the scenario runs (vdva's) and the baselines are tuned on.
    runs : tuple of SimulatedRun
    linear_stable : dict
        (controller, axis) → the linear loop's stability at the axis's Ω (with the motor lag).
    slowest_pole : dict
        Axis → the largest real part of vdva's linear closed-loop poles, 1/s.
    sampled_radius : dict
        (baseline, axis) → spectral radius of its sampled linear loop
        (:func:`~vdva_design.model.baseline_law.sampled_radius`; ≥ 1: unstable).
    operations : dict
        Controller → SX operations of one step with its numbers folded in
        (:func:`~vdva_design.sim.baseline_flight.step_operations`).
    instructions : dict
        Controller → host instructions of one step of its law generated as C
        (:func:`vdva_design.codegen.law_cost.law_instructions`); empty without gcc/valgrind.
    """

    scenario: Scenario
    design: Design
    runs: tuple[SimulatedRun, ...]
    linear_stable: dict = field(default_factory=dict)
    slowest_pole: dict = field(default_factory=dict)
    sampled_radius: dict = field(default_factory=dict)
    operations: dict = field(default_factory=dict)
    instructions: dict = field(default_factory=dict)

    @property
    def controllers(self) -> list[str]:
        """Controller names in run order."""
        return list(dict.fromkeys(r.controller for r in self.runs))

    @property
    def plants(self) -> list[str]:
        """Plant names in run order."""
        return list(dict.fromkeys(r.plant for r in self.runs))

    def run(self, controller: str, plant: str) -> SimulatedRun:
        """The run of ``controller`` on ``plant``."""
        return next(r for r in self.runs if (r.controller, r.plant) == (controller, plant))

    def omega(self, axis: str) -> float | None:
        """The axis's own (first) disturbance frequency in the scenario, rad/s."""
        ws = sorted({float(d.omega) for d in self.scenario.disturbances if d.axis == axis})
        return ws[0] if ws else None

    def against_vdva_db(self, controller: str, plant: str, axis: str) -> float | None:
        """20 log10(A_controller / A_vdva) at the axis's Ω, dB (None if either is missing)."""
        a, b = self.run(controller, plant).amplitude(axis), self.run("vdva", plant).amplitude(axis)
        if a is None or b is None or not (a > 0 and b > 0):
            return None
        return 20.0 * math.log10(a / b)


def simulated_comparison(design: Design, scenario: Scenario, *,
                         controllers: Sequence[str] = BASELINES,
                         plants: Sequence[str] = PLANTS) -> SimulatedComparison:
    """Fly vdva, vdva-pd and ``controllers`` on ``scenario`` on each of ``plants``.

    Parameters
    ----------
    design : Design
        vdva's design (the scenario's); the baselines are tuned on it.
    scenario : Scenario
    controllers : sequence of str
        Names of :data:`~vdva_design.analysis.baseline_designs.BASELINES`.
    plants : sequence of str
        Of :data:`PLANTS`.
    """
    unknown = [c for c in controllers if c not in BASELINES]
    if unknown:
        raise ValueError(f"unknown baselines {unknown}; allowed: {', '.join(BASELINES)}")
    steps = {name: flight_controller(design, name) for name in controllers}
    period = 1.0 / design.controller.rate
    radius = {(name, a): sampled_radius(law, design.vehicle.axis_inertia(a), period)
              for name, step in steps.items() for a, law in step.laws.items()}
    runs = []
    for plant in plants:
        spec = PlantSpec(plant)
        for name in ("vdva", "vdva-pd", *controllers):
            flown = design.without_absorbers() if name == "vdva-pd" else design
            runs.append(_fly(name, plant, flown, scenario, spec, steps.get(name)))
    ops = {name: _operations(design, name, steps.get(name)) for name in ("vdva", *controllers)}
    instructions = _instructions(design, tuple(controllers), steps)
    stable, slowest = _linear_verdicts(design, tuple(controllers))
    return SimulatedComparison(scenario=scenario, design=design, runs=tuple(runs),
                               linear_stable=stable, slowest_pole=slowest, sampled_radius=radius,
                               operations=ops, instructions=instructions)


_OPS: dict = {}      # (repr of the design, controller) → SX operations of its folded step
_LINEAR: dict = {}   # (repr of the design, controllers) → (stable, slowest)


def _linear_verdicts(design: Design, controllers: tuple) -> tuple[dict, dict]:
    """((controller, axis) → linear stability, axis → vdva's largest pole real part), memoised."""
    key = (repr(design), controllers)
    if key not in _LINEAR:
        stable, slowest = {}, {}
        for axis in AXES:
            if not design.axes[axis].absorbers:
                continue
            rows = linear_comparison(design, axis, controllers=list(controllers),
                                     omega=design.axes[axis].absorbers[0].omega)
            stable.update({(r.name, axis): r.stable for r in rows})
            slowest[axis] = next(r.max_real for r in rows if r.name == "vdva")
        _LINEAR[key] = (stable, slowest)
    return _LINEAR[key]


def _instructions(design: Design, controllers: tuple, steps: dict) -> dict:
    """Controller → host instructions of its law's C (vdva's, then each baseline's), memoised;
    {} without the tools. The compilers and valgrind are processes: two at a time."""
    if not tools_present():
        return {}
    key = (repr(design), controllers)
    if key not in _INSTRUCTIONS:
        jobs = [("vdva", law_step(design), embedded_parameters(design, rotors=False))]
        jobs += [(name, baseline_law_step(design), baseline_parameters(design, steps[name].laws))
                 for name in controllers]
        with ThreadPoolExecutor(max_workers=2) as pool:
            counts = list(pool.map(lambda j: law_instructions(j[1], j[2]), jobs))
        _INSTRUCTIONS[key] = {name: count for (name, *_), count in zip(jobs, counts, strict=True)}
    return dict(_INSTRUCTIONS[key])


_INSTRUCTIONS: dict = {}    # (repr of the design, controllers) → controller → instructions


def _operations(design: Design, name: str, step) -> int:
    key = (repr(design), name)
    if key not in _OPS:
        _OPS[key] = step_operations(discrete_controller(design) if step is None else step)
    return _OPS[key]


def _fly(name: str, plant: str, design: Design, scenario: Scenario, spec: PlantSpec,
         controller) -> SimulatedRun:
    try:
        result = simulate(design, scenario, "sampled", plant=spec, controller=controller)
    except SimulationError as exc:
        return SimulatedRun(controller=name, plant=plant, completed=False, error=exc.reason,
                            stop_time=exc.time)
    metrics = compute_metrics(result)
    window = result.window(*metrics.window)
    limited = (result.status[window] & _LIMIT_BITS) != 0
    return SimulatedRun(controller=name, plant=plant, completed=True, metrics=metrics,
                        settling=settling_times(result), saturated=float(limited.mean()))


def settling_times(result: SimulationResult, band: float = SETTLING_BAND) -> dict[str, float]:
    """Per axis with a Bézier step: the time after the step ends until |e| stays within
    ``band`` × |step size| (s), searched up to the axis's next segment or disturbance (or the
    run's end); ``inf`` if |e| is still outside the band there, 0 if it never leaves it.
    """
    s = result.scenario
    out = {}
    for ref in s.references:
        for k, seg in enumerate(ref.segments):
            if not isinstance(seg, Bezier) or seg.final == seg.initial:
                continue
            later = [d.start for d in s.disturbances if d.axis == ref.axis and d.start > seg.t2]
            later += [n.start for n in ref.segments[k + 1:] if n.start > seg.t2]
            end = min([*later, float(result.t[-1])])
            mask = (result.t >= seg.t2) & (result.t <= end)
            if end <= seg.t2 or mask.sum() < 2:
                continue
            e = np.abs(result.error(ref.axis)[mask])
            outside = np.flatnonzero(e > band * abs(seg.final - seg.initial))
            t = result.t[mask]
            out[ref.axis] = (0.0 if outside.size == 0 else
                             math.inf if outside[-1] == t.size - 1 else float(t[outside[-1] + 1] - seg.t2))
    return out


def within_yaw_authority(design: Design, scenario: Scenario,
                         fraction: float = YAW_FRACTION) -> Scenario | None:
    """``scenario`` with every yaw disturbance's amplitude scaled to ``fraction`` ×
    :func:`yaw_authority` when the largest exceeds the authority; None if none does.

    The variant keeps the scenario's name (the one a user runs) and says the change in its
    description, so a report citing it names a scenario that exists.
    """
    have = yaw_authority(design)
    yaw = [abs(d.amplitude) for d in scenario.disturbances if d.axis == "psi"]
    if not yaw or max(yaw) <= have:
        return None
    scale = fraction * have / max(yaw)
    dist = tuple(replace(d, amplitude=d.amplitude * scale) if d.axis == "psi" else d
                 for d in scenario.disturbances)
    return replace(scenario, disturbances=dist,
                   description=f"{scenario.description}; yaw torque disturbance scaled to "
                   f"{fraction * have:.3g} N·m, {fraction:.2g} of the rotors' yaw authority")


def late_window(scenario: Scenario, shift: float = LATE_SHIFT) -> Scenario:
    """``scenario`` run ``shift`` s longer, its metrics window moved by as much: what remains
    of a slowly decaying transient there, against what the window showed. The name is the
    scenario's; the description says the change."""
    t0, t1 = scenario.window()
    return replace(scenario, duration=scenario.duration + shift,
                   metrics_window=(t0 + shift, t1 + shift),
                   description=f"{scenario.description}; {shift:g} s longer, window {t0 + shift:g}–"
                   f"{t1 + shift:g} s")
