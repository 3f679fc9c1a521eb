"""Fixed absorbers, rotor-driven absorbers and a sensor-side dynamic notch on one ramp (issue 13).

Three controllers of one tuned design fly the same moving scenario (``paper-1-moving``: every
disturbance frequency ramping ±20 %/s over ±30 %) in the sampled loop, on the ideal plant:

* ``fixed``: the design's absorbers at their nominal Ω (they do not follow the disturbance);
* ``rotor``: the same absorbers following the rotor speed (``source = "rotor"``), the
  design's own when it has them, else :func:`rotor_driven_variant` (constant k_a, the
  matched law for a disturbance of constant amplitude, over the scenario's own range);
* ``estimate``: the same absorbers tuned by their own SOGI-FLL (``source = "estimate"``), the
  design's own where it has them, :func:`estimated_variant` elsewhere (the same range and
  law, the default estimator): they start at Ω and must find the frequency;
* ``pd-notch``: vdva's PD (absorbers removed) behind an RBJ biquad notch on every measured
  position/angle and rate of an axis with an absorber, recomputed each step at the same
  harmonic of the same prescribed rotor speed
  (:func:`~vdva_design.model.dynamic_notch.notch_controller`): the PX4/Betaflight approach.

**Attenuation** (:mod:`vdva_design.sim.moving_metrics`): the error at the disturbance's
instantaneous frequency, demodulated against its own phase, against the absorbers-off run
(the PD alone) of the same scenario; per axis its minimum over the summary window (the
scenario's metrics window, from half a demodulation window after the disturbance starts:
the rotor-driven absorber and the notch are fed the rotor speed, so they are locked from
the first instant; the estimators have from the disturbance's start to the window's to
lock) and the fraction of that window below 6 dB.

**Phase margin** (:func:`~vdva_design.analysis.notch_margins.frozen_margins`): the linear
loop of each axis at every frozen frequency of the range, continuous with the motor lag and
the hold's T/2; the worst over the range; with the sampled loop's spectral radius as the
cross-check.

Examples
--------
>>> from vdva_design.design import paper_design
>>> d = rotor_driven_variant(paper_design(), 0.3)
>>> ab = d.axes["psi"].absorbers[0]
>>> ab.source, ab.harmonic, ab.omega_min, ab.omega_max
('rotor', 6.0, 21.0, 39.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from vdva_design.analysis.notch_margins import LOOPS, FrozenMargin, frozen_margins
from vdva_design.design import AXES, Design
from vdva_design.fileio import json_number
from vdva_design.model.dynamic_notch import NOTCH_Q, notch_controller
from vdva_design.pipeline.simulated_comparison import within_yaw_authority
from vdva_design.scenarios.moving import frequency_bounds
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.moving_metrics import ABOVE_DB, BELOW_DB, moving_metrics
from vdva_design.sim.simulate import SimulationError, simulate

__all__ = ["CONTROLLERS", "AdaptiveComparison", "AxisAttenuation", "adaptive_comparison",
           "adaptive_json", "adaptive_lines", "estimated_flight", "estimated_variant", "fixed_variant",
           "is_moving", "moving_span", "on_rigid_body", "rotor_driven_variant"]

#: The controllers flown, in the report's order.
CONTROLLERS = ("fixed", "rotor", "estimate", "pd-notch")
_LABELS = {"pd": "PD alone (absorbers off)", "fixed": "fixed absorbers",
           "rotor": "rotor-driven absorbers",
           "estimate": "estimated absorbers (SOGI-FLL)", "pd-notch": "PD + dynamic notch"}
_SYMBOLS = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}


def is_moving(scenario: Scenario) -> bool:
    """True when a disturbance of ``scenario`` moves in frequency."""
    return any(d.frequency is not None for d in scenario.disturbances)


def moving_span(scenario: Scenario) -> float:
    """r: the largest relative excursion |ω/Ω − 1| of the scenario's moving disturbances."""
    spans = [max(1.0 - lo / d.omega, hi / d.omega - 1.0) for d in scenario.disturbances
             if d.frequency is not None for lo, hi in [frequency_bounds(d.frequency, d.omega)]]
    return float(max(spans, default=0.0))


def rotor_driven_variant(design: Design, span: float, law: str = "constant-ka") -> Design:
    """``design`` with every absorber following one rotor speed over Ω(1 ± ``span``).

    Harmonic Ω_k / Ω_first (Ω_first: the first absorber in :data:`AXES` order, so the rotor
    speed is that absorber's frequency), the range Ω_k(1 ± span), stiffness law ``law``.
    """
    first = next(ab.omega for a in AXES for ab in design.axes[a].absorbers)
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(
        replace(ab, source="rotor", harmonic=ab.omega / first, omega_min=(1.0 - span) * ab.omega,
                omega_max=(1.0 + span) * ab.omega, stiffness_law=law)
        for ab in design.axes[a].absorbers)) for a in AXES})


def estimated_variant(design: Design, span: float, law: str = "constant-ka") -> Design:
    """``design`` with every absorber tuned by its own SOGI-FLL over Ω(1 ± ``span``), stiffness
    law ``law``, the default estimator (:class:`~vdva_design.design.EstimatorSettings`)."""
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(
        replace(ab, source="estimate", harmonic=None, omega_min=(1.0 - span) * ab.omega,
                omega_max=(1.0 + span) * ab.omega, stiffness_law=law, estimator=None)
        for ab in design.axes[a].absorbers)) for a in AXES})


def estimated_flight(design: Design, span: float) -> Design:
    """The comparison's estimated absorbers: ``design``'s own ``"estimate"`` absorbers where
    it has them, every other absorber as :func:`estimated_variant` makes it (so every axis of
    the row is estimated, not only the design's own).

    >>> from vdva_design.design import paper_design
    >>> d = estimated_flight(paper_design(), 0.3)
    >>> [ab.source for a in AXES for ab in d.axes[a].absorbers] == ["estimate"] * 6
    True
    """
    default = estimated_variant(fixed_variant(design), span)
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(
        ab if ab.estimated else other for ab, other in zip(
            design.axes[a].absorbers, default.axes[a].absorbers, strict=True))) for a in AXES})


def fixed_variant(design: Design) -> Design:
    """``design`` with every absorber fixed at its nominal Ω (same mass; the default
    stiffness law, the only one a fixed absorber may state)."""
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(
        replace(ab, source="fixed", harmonic=None, omega_min=None, omega_max=None,
                stiffness_law="constant-ma", estimator=None)
        for ab in design.axes[a].absorbers)) for a in AXES})


@dataclass(frozen=True)
class AxisAttenuation:
    """One controller's attenuation on one axis during the change.

    Attributes
    ----------
    axis : str
    minimum_db, median_db : float
        Smallest and median attenuation over the summary window, dB.
    below_fraction : float
        Fraction of the window below :data:`~vdva_design.sim.moving_metrics.BELOW_DB`.
    """

    axis: str
    minimum_db: float
    median_db: float
    below_fraction: float


@dataclass
class AdaptiveComparison:
    """The three runs and the margins (see the module notes).

    Attributes
    ----------
    scenario : str
    design : str
        The flown design's name.
    variant : str
        Which rotor-driven variant was flown (a sentence).
    span : float
        r of the range, dimensionless.
    attenuation : dict
        Controller → axis → :class:`AxisAttenuation` (empty for a run that did not complete).
    errors : dict
        Controller → why its run (or the absorbers-off run, key ``off``) did not complete.
    margins : dict
        Axis → :class:`~vdva_design.analysis.notch_margins.FrozenMargin` per loop.
    rigid_scenario : str
        The same flights on the rigid-body plant (:func:`on_rigid_body`): its scenario's name,
        "" when not flown; ``rigid_attenuation``, ``rigid_errors`` as above.
    """

    scenario: str
    design: str
    variant: str
    span: float
    attenuation: dict = field(default_factory=dict)
    errors: dict = field(default_factory=dict)
    margins: dict = field(default_factory=dict)
    rigid_scenario: str = ""
    rigid_attenuation: dict = field(default_factory=dict)
    rigid_errors: dict = field(default_factory=dict)

    @property
    def axes(self) -> list[str]:
        """The axes with an absorber, :data:`AXES` order."""
        return list(self.margins)


def on_rigid_body(design: Design, scenario: Scenario) -> Scenario:
    """``scenario`` on the rigid-body plant, its yaw disturbance scaled within the rotors'
    authority when beyond it (:func:`~vdva_design.pipeline.simulated_comparison.within_yaw_authority`)."""
    scenario = within_yaw_authority(design, scenario) or scenario
    return replace(scenario, plant=replace(scenario.plant or PlantSpec(), model="rigid-body"))


def _diverged(exc: SimulationError) -> str:
    return f"diverged at {exc.time:.4g} s ({exc.reason})"


def _fly(flights: dict, scenario: Scenario, axes) -> tuple[dict, dict]:
    """(attenuation, errors) of every controller of ``flights`` (name → (design, controller),
    ``off`` the absorbers-off run) on ``scenario``."""
    attenuation, errors = {}, {}
    try:
        off = simulate(flights["off"][0], scenario, "sampled")
    except SimulationError as exc:
        return {}, {"off": _diverged(exc)}
    for name in CONTROLLERS:
        d, ctrl = flights[name]
        try:
            run = simulate(d, scenario, "sampled", controller=ctrl)
        except SimulationError as exc:
            errors[name] = _diverged(exc)
            continue
        attenuation[name] = {
            m.axis: AxisAttenuation(m.axis, float(np.min(m.attenuation_db)),
                                    float(np.median(m.attenuation_db)),
                                    float(np.mean(m.attenuation_db < BELOW_DB)))
            for m in moving_metrics(run, off) if m.axis in axes}
    return attenuation, errors


def adaptive_comparison(design: Design, scenario: Scenario, *, rigid_body: bool = True
                        ) -> AdaptiveComparison:
    """Fly the controllers of ``design`` on ``scenario`` (sampled) and take the margins; with
    ``rigid_body`` (and a scenario on the ideal plant) also on the rigid body (:func:`on_rigid_body`).

    ``design``: fixed or rotor-driven absorbers (the other variant is derived); ``scenario``
    must move (:func:`is_moving`).
    """
    if not is_moving(scenario):
        raise ValueError(f"scenario {scenario.name!r} has no moving disturbance")
    span = moving_span(scenario)
    fixed = fixed_variant(design) if design.adaptive_absorbers() else design
    own_rotor = bool(design.rotor_absorbers()) and not design.estimated_absorbers()
    own_estimate = [a for a, _, _ in design.estimated_absorbers()] if not design.rotor_absorbers() else []
    rotor = design if own_rotor else rotor_driven_variant(fixed, span)
    estimated = estimated_flight(design, span)
    variant = ("the design's own rotor-driven absorbers (its harmonics, ranges and stiffness law)"
               if own_rotor else f"the design's absorbers made rotor-driven: harmonic Ω/Ω_first, "
               f"range Ω(1 ± {span:g}), constant k_a (the matched law for the ramp's constant "
               "amplitude)")
    own = ", ".join(_SYMBOLS[a] for a in dict.fromkeys(own_estimate))
    variant += (f"; estimated: the design's own on {own}, elsewhere the same range and law, the "
                "default SOGI-FLL" if own_estimate else
                "; estimated: the same range and law, the default SOGI-FLL")
    comp = AdaptiveComparison(scenario=scenario.name, design=design.name, variant=variant,
                              span=span)
    axes = [a for a in AXES if design.axes[a].absorbers]
    comp.margins = {a: frozen_margins(rotor, a, span) for a in axes}
    pd = fixed.without_absorbers()
    flights = {"off": (pd, None), "fixed": (fixed, None), "rotor": (rotor, None),
               "estimate": (estimated, None), "pd-notch": (pd, notch_controller(rotor))}
    comp.attenuation, comp.errors = _fly(flights, scenario, axes)
    if rigid_body and (scenario.plant is None or scenario.plant.model == "ideal"):
        rigid = on_rigid_body(design, scenario)
        comp.rigid_scenario = rigid.name
        comp.rigid_attenuation, comp.rigid_errors = _fly(flights, rigid, axes)
    return comp


def _num(x: float, decimals: int = 1) -> str:
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{decimals}f}".replace("-", "−")


def adaptive_lines(comp: AdaptiveComparison, heading: str = "###") -> list[str]:
    """The report's section of ``comp``: the attenuation table, the margin table, the notes."""
    axes = comp.axes
    head = " | ".join(_SYMBOLS[a] for a in axes)
    rule = "|---" * (len(axes) + 1) + "|"
    lines = [f"{heading} Fixed, adaptive and a sensor-side notch on `{comp.scenario}`", "",
             f"Design `{comp.design}` flown four ways in the sampled loop on the same ramp: its "
             f"absorbers fixed at Ω; following the disturbance ({comp.variant}), fed the rotor "
             "speed or estimating the frequency from Ω on; and its PD with the absorbers "
             f"removed behind a dynamic notch (RBJ biquad, Q = {NOTCH_Q:g}, recomputed every step "
             "at the same harmonic of the same rotor speed) on each measured position/angle and "
             "rate of an axis with an absorber: the PX4/Betaflight approach.", "",
             "Attenuation during the change, dB, against the absorbers-off run (the PD alone): "
             "minimum over the window / share of the window below "
             f"{BELOW_DB:g} dB (%).", "",
             *_attenuation_table(axes, comp.attenuation, comp.errors)]
    lines += ["", *_attenuation_summary(comp), *_where_lost(axes, comp.attenuation, comp.errors)]
    if comp.rigid_scenario:
        lines += ["", f"The same flights on the rigid-body plant (`{comp.rigid_scenario}`: the "
                  "controller's model is Eq. 3, the plant the quaternion rigid body with four "
                  "rotors; a yaw disturbance beyond the rotors' authority scaled within it):", "",
                  *_attenuation_table(axes, comp.rigid_attenuation, comp.rigid_errors),
                  *_where_lost(axes, comp.rigid_attenuation, comp.rigid_errors)]
    lines += ["", f"Phase margin each loop leaves, degrees: the worst over the frozen frequencies "
              f"Ω' ∈ Ω(1 ± {comp.span:g}) (at Ω', rad/s); then, over the same range, the largest "
              "real part of a closed-loop pole (1/s) and the largest spectral radius of the "
              "sampled loop (dimensionless; ≥ 1: unstable).", "",
              f"| loop | {head} |", rule]
    for name in LOOPS:
        cells = []
        for a in axes:
            m: FrozenMargin = next(r for r in comp.margins[a] if r.name == name)
            cells.append(f"{_num(m.phase_margin)} (at {m.omega:.4g}); {_num(m.max_real, 3)}; "
                         f"{m.sampled_radius:.6f}")
        lines.append(f"| {_LABELS[name]} | " + " | ".join(cells) + " |")
    lines += ["", *_margin_summary(comp)]
    lines += ["", "Margins: continuous, the loop L = C(s) e^{−sT/2}/(M s² (τ_m s + 1)) with the "
              "vehicle's motor lag and the hold's half-period delay exact (as the design check has it), the "
              "smallest phase margin over all gain crossovers (an estimated absorber's frozen loop "
              "is the rotor-driven one's: the same range and law); the notch loop is the PD times the "
              "analog notch the biquad maps exactly (bilinear, prewarped at Ω'). The absorbers "
              "reject the force (an internal model: the error's component at ω vanishes); the "
              "notch hides it from the feedback, so the vehicle moves as the open-loop axis does "
              "at ω (negative attenuation: more than the PD alone), and below the crossover its "
              "phase lag takes the margin and can make the frozen loop unstable (max Re > 0).", ""]
    return lines


def _attenuation_table(axes, attenuation: dict, errors: dict) -> list[str]:
    """The attenuation table's header and rows (a run that did not complete: why)."""
    lines = [f"| controller | {' | '.join(_SYMBOLS[a] for a in axes)} |", "|---" * (len(axes) + 1) + "|"]
    for name in CONTROLLERS:
        if name in errors or "off" in errors:
            why = errors.get(name, errors.get("off"))
            lines.append(f"| {_LABELS[name]} | " + " | ".join([why] + ["—"] * (len(axes) - 1)) + " |")
            continue
        cells = ["—" if (m := attenuation[name].get(a)) is None else
                 f"{_num(m.minimum_db)} / {_num(100.0 * m.below_fraction, 0)} %" for a in axes]
        lines.append(f"| {_LABELS[name]} | " + " | ".join(cells) + " |")
    return lines


def _lost(axes, attenuation: dict, names) -> list[str]:
    """The axes measured for every controller of ``names`` where the fixed absorbers fall
    below BELOW_DB for part of the window."""
    return [a for a in axes if all(a in attenuation[n] for n in names)
            and attenuation["fixed"][a].below_fraction > 0.0]


def _where_lost(axes, attenuation: dict, errors: dict) -> list[str]:
    """Issue 13's acceptance on one plant: where the fixed absorbers fall below BELOW_DB, the
    least the rotor-driven and the estimated ones keep, in bold below ABOVE_DB."""
    flown = ("fixed", "rotor", "estimate")
    if "off" in errors or any(n in errors or n not in attenuation for n in flown):
        return []
    lost = _lost(axes, attenuation, flown)
    if not lost:
        return []
    parts = []
    for name in ("rotor", "estimate"):
        worst = min(lost, key=lambda a: attenuation[name][a].minimum_db)
        least = attenuation[name][worst].minimum_db
        text = f"{_LABELS[name]} {_num(least)} dB (on {_SYMBOLS[worst]})"
        parts.append(text if least >= ABOVE_DB else f"**{text}, below {ABOVE_DB:g} dB**")
    return ["", f"Where the fixed absorbers fall below {BELOW_DB:g} dB "
            f"({', '.join(_SYMBOLS[a] for a in lost)}) the least kept: " + "; ".join(parts) + "."]


def _attenuation_summary(comp: AdaptiveComparison) -> list[str]:
    """One sentence on what the attenuation table shows (empty when a run is missing), over
    the axes measured (an axis whose demodulation window is longer than the metrics window has
    no entry: "—" in the table)."""
    if any(n not in comp.attenuation for n in CONTROLLERS):
        return []
    fixed, rotor, est, notch = (comp.attenuation[n] for n in CONTROLLERS)
    axes = [a for a in comp.axes if all(a in comp.attenuation[n] for n in CONTROLLERS)]
    if not axes:
        return []
    every = "every axis" if axes == comp.axes else "every axis measured"
    lost = _lost(axes, comp.attenuation, CONTROLLERS)
    where = (f"fall below {BELOW_DB:g} dB on {', '.join(_SYMBOLS[a] for a in lost)} (up to "
             f"{100.0 * max(fixed[a].below_fraction for a in lost):.0f} % of the window)") if lost \
        else f"stay above {BELOW_DB:g} dB"
    return [f"What it shows: the fixed absorbers {where}; the rotor-driven ones keep at least "
            f"{_num(min(rotor[a].minimum_db for a in axes))} dB on {every}, the estimated "
            f"ones (locked before the window) {_num(min(est[a].minimum_db for a in axes))} dB;"
            " the notch "
            f"gives between {_num(min(notch[a].minimum_db for a in axes))} and "
            f"{_num(max(notch[a].median_db for a in axes))} dB (minimum and largest median; "
            "negative: more error at ω than the PD alone)."]


def _margin_summary(comp: AdaptiveComparison) -> list[str]:
    """One sentence on what the margin table shows."""
    by = {a: {m.name: m for m in comp.margins[a]} for a in comp.axes}
    cost = {n: max(by[a]["pd"].phase_margin - by[a][n].phase_margin for a in comp.axes)
            for n in ("fixed", "rotor", "pd-notch")}
    bad = [_SYMBOLS[a] for a in comp.axes if not by[a]["pd-notch"].stable]
    tail = (f"and leaves the frozen loop unstable somewhere in the range on {', '.join(bad)}"
            if bad else "and the frozen loop stable over the range")
    return [f"What it shows: the absorbers take at most {_num(cost['fixed'])}° of the PD's phase "
            f"margin fixed and {_num(cost['rotor'])}° following the rotor over the whole range; the "
            f"notch takes up to {_num(cost['pd-notch'])}° {tail}."]


def adaptive_json(comp: AdaptiveComparison) -> dict:
    """``comp`` as JSON (sorted keys when dumped; non-finite numbers as null)."""
    def table(attenuation):
        return {name: {a: {"minimum_db": json_number(m.minimum_db), "median_db": json_number(m.median_db),
                           "below_6_db_fraction": json_number(m.below_fraction)}
                       for a, m in attenuation[name].items()}
                for name in CONTROLLERS if name in attenuation}

    rigid = ({"rigid_body": {"scenario": comp.rigid_scenario, "attenuation": table(comp.rigid_attenuation),
                             "errors": dict(sorted(comp.rigid_errors.items()))}}
             if comp.rigid_scenario else {})
    return {**rigid, "scenario": comp.scenario, "design": comp.design, "variant": comp.variant,
            "span": json_number(comp.span), "notch_q": NOTCH_Q, "errors": dict(sorted(comp.errors.items())),
            "attenuation": table(comp.attenuation),
            "phase_margin": {a: {r.name: {"phase_margin_deg": json_number(r.phase_margin),
                                          "at_omega_rad_s": json_number(r.omega),
                                          "crossover_rad_s": json_number(r.crossover),
                                          "stable": r.stable, "max_real_1_s": json_number(r.max_real),
                                          "sampled_radius": json_number(r.sampled_radius)}
                                 for r in comp.margins[a]} for a in comp.axes}}
