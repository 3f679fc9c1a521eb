"""The comparison with the usual controllers (issue 14) for ``vdva build`` and ``vdva compare``.

:func:`simulated_sections` flies a scenario with every controller on both plants
(:func:`~vdva_design.pipeline.simulated_comparison.simulated_comparison`), adds, when the
scenario's yaw disturbance is beyond the rotors' authority, the same scenario with it scaled
within (on the rigid body, where it matters) and the window moved later for the acceptance,
and renders them (:mod:`vdva_design.pipeline.comparison_section`). :func:`baseline_section` is
the report's section: the linear table of every axis with an absorber (with the fairness rule),
the figure ``compare.png`` and the simulated comparison on the build's ``compare_on`` scenario.
:func:`build_adaptive_section` is issue 13's comparison on a moving scenario (fixed absorbers,
rotor-driven absorbers, a sensor-side dynamic notch: :mod:`vdva_design.pipeline.adaptive_comparison`).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

from vdva_design.analysis.authority import yaw_authority
from vdva_design.analysis.baseline_compare import comparison_table, linear_comparison
from vdva_design.analysis.baseline_designs import BASELINES
from vdva_design.analysis.comparison_summary import extra_sections, headline_section
from vdva_design.analysis.verdict import Finding
from vdva_design.design import AXES, Design
from vdva_design.pipeline.adaptive_comparison import (
    adaptive_comparison,
    adaptive_json,
    adaptive_lines,
    is_moving,
)
from vdva_design.pipeline.comparison_section import (
    MARGIN_DB,
    TIE_DB,
    acceptance_lines,
    cite_scenario,
    simulated_json,
    simulated_lines,
    standing_lines,
)
from vdva_design.pipeline.simulated_comparison import (
    late_window,
    simulated_comparison,
    within_yaw_authority,
)
from vdva_design.report.compare_figures import save_comparison_figure
from vdva_design.report.moving_section import moving_section
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.estimator_lock import estimator_lock_runs
from vdva_design.tuning.resolve import ResolvedDesign, resolve_scenario

__all__ = ["baseline_lines", "baseline_plan", "baseline_section", "build_adaptive_section",
           "divergence_findings", "flown_section", "linear_section",
           "simulated_sections"]

#: The baselines the acceptance of issue 14 names.
_ACCEPTANCE = ("pid", "pid-notch")


def simulated_sections(design: Design, scenario: Scenario, controllers: Sequence[str] = BASELINES,
                       *, heading: str = "##") -> tuple[list[str], list[dict], list[Finding]]:
    """(Markdown lines, JSON documents, findings) of the simulated comparison on ``scenario``.

    The scenario on both plants; if its yaw disturbance exceeds the rotors' authority, the same
    with it scaled to a third of that on the rigid body; and, for the acceptance (PID and
    PID + notch among ``controllers``), the window moved later on the plants where vdva completes.
    The findings (:mod:`vdva_design.analysis.verdict`): every plant on which vdva itself stops,
    expected (with the reason) when it stops after a disturbance beyond the rotors' authority
    has started (:func:`divergence_findings`).
    """
    comps = [simulated_comparison(design, scenario, controllers=controllers)]
    variant = within_yaw_authority(design, scenario)
    if variant is not None:
        comps.append(simulated_comparison(design, variant, controllers=controllers,
                                          plants=("rigid-body",)))
    against = [c for c in _ACCEPTANCE if c in controllers]
    lines = []
    for comp in comps:
        late = None
        flying = [p for p in comp.plants if comp.run("vdva", p).completed]
        if against and flying:
            late = simulated_comparison(design, late_window(comp.scenario), controllers=against,
                                        plants=flying)
        lines += [f"{heading} Simulated: {cite_scenario(comp.scenario, scenario)}", "",
                  *simulated_lines(comp), ""]
        lines += [f"Against every controller flown, at each axis's Ω (the amplitudes above; within "
                  f"{TIE_DB:g} dB a tie, a baseline that diverged a win):", "",
                  *standing_lines(comp), ""]
        if against:
            lines += [f"At the tuned frequency: vdva's error amplitude at least {MARGIN_DB:g} dB below "
                      f"{' and '.join(against)}'s (the acceptance of the first comparison; against "
                      "the others, the lines above; PID + notch's error at Ω is the open plant's by "
                      "construction, its notch being on the measurement)?", "",
                      *acceptance_lines(comp, tuple(against), late=late), ""]
    return lines, [simulated_json(c) for c in comps], [f for c in comps for f in divergence_findings(c)]


def divergence_findings(comp) -> list[Finding]:
    """A finding per plant of ``comp`` on which vdva's run stops.

    Expected, with its reason, when the plant is the rigid body, a yaw disturbance of the
    scenario exceeds the rotors' yaw authority (:func:`yaw_authority`: no controller holds it
    on rotors that cannot push back) and the run stops after that disturbance starts.
    """
    out = []
    have = yaw_authority(comp.design)
    beyond = [d for d in comp.scenario.disturbances if d.axis == "psi" and abs(d.amplitude) > have]
    for plant in comp.plants:
        run = comp.run("vdva", plant)
        if run.completed:
            continue
        when = math.inf if run.stop_time is None else run.stop_time
        finding = Finding(f"comparison `{comp.scenario.name}` on the {plant} plant",
                          f"vdva stops at {when:.4g} s ({run.error})")
        late = [d for d in beyond if d.start <= when]
        if plant == "rigid-body" and late:
            d = max(late, key=lambda d: abs(d.amplitude))
            finding = replace(finding, expected=(
                f"the yaw torque disturbance, {abs(d.amplitude):.3g} N·m from {d.start:g} s, is "
                f"{abs(d.amplitude) / have:.2g} times the rotors' yaw authority at hover thrust "
                f"({have:.3g} N·m): no controller holds it on rotors that cannot push back "
                "(the same scenario with it scaled within that authority is flown too)"))
        out.append(finding)
    return out


def linear_section(design: Design, figures: Path, link: str = "figures/compare.png") -> list[str]:
    """The report section's linear part: headline, the table of every axis with an absorber
    (with the fairness rule), the figure (written to ``figures``/compare.png) and the extra
    tables; [] for a design without absorbers."""
    axes = [a for a in AXES if design.axes[a].absorbers]
    if not axes:
        return []
    results = [r for a in axes for r in linear_comparison(design, a)]
    figures.mkdir(parents=True, exist_ok=True)
    save_comparison_figure(design, axes, figures / "compare.png")
    return ["## vdva against the usual controllers", "",
            "PID, PID + measurement notch (where flight stacks put it), PID + the notch's inverse "
            "on the control path, proportional-resonant with its poles placed as vdva's, linear "
            "ADRC and a disturbance observer, each the same feedback-linearising structure as vdva "
            "(Eq. 13, Eqs. 15–16) with its own per-axis linear law v = −C(s) e in place of Eq. 14's "
            "PD + absorbers, held to one rule with vdva (below). `vdva compare` writes the same "
            "tables with JSON.", "", *headline_section(results, heading="###"),
            "### Linear, per axis", "", comparison_table(results).rstrip(), "",
            "![|E/F(jω)| of vdva and every baseline](" + link + ")", "",
            *extra_sections(design, axes, heading="###")[0], ""]


def flown_section(design: Design, scenario: Scenario) -> tuple[list[str], list[Finding]]:
    """The report section's simulated part on ``scenario`` (:func:`simulated_sections`) with the
    baselines' discretisation; (lines, findings)."""
    flown, _docs, findings = simulated_sections(design, scenario, heading="###")
    return [*flown,
            "Discretisation (every baseline alike): the part c₁ s of an improper C(s) on the "
            "measured rate, a pole at s = 0 split off as an integrator (held while the axis's "
            "command saturates: conditional integration), the rest by Tustin prewarped at the "
            "axis's Ω, at the design's controller period; vdva flies its own step (the one the "
            "C runs). ρ: spectral radius of the sampled linear loop of the axis."], findings


def baseline_section(design: Design, scenario: Scenario | None, figures: Path,
                     link: str = "figures/compare.png") -> tuple[list[str], list[Finding]]:
    """The report's section: :func:`linear_section` and, on ``scenario`` (None: none), the
    simulated comparison (:func:`flown_section`), with the findings of the simulated part."""
    lines = linear_section(design, figures, link)
    if not lines or scenario is None:
        return lines, []
    flown, findings = flown_section(design, scenario)
    return lines + flown, findings


def baseline_plan(resolved: ResolvedDesign, scenarios: Sequence[Scenario],
                  compare_on: str) -> tuple[Design, Scenario | None, bool]:
    """What the build compares: (design, the scenario of the simulated part or None, whether
    the design's absorbers follow the rotor speed).

    The simulated part flies the build's ``compare_on`` scenario when it is among
    ``scenarios`` (its design as the scenario resolves it), else none; for a design whose
    absorbers follow the rotor speed none either (the baselines fly the four-input step;
    :func:`build_adaptive_section` compares it on the ramp), nor for one without absorbers
    (the section is empty: :func:`linear_section`)."""
    scenario = next((s for s in scenarios if s.name == compare_on), None)
    design = resolved.design if scenario is None else resolve_scenario(scenario, resolved).design
    moving = bool(design.adaptive_absorbers())
    flies = not moving and any(design.axes[a].absorbers for a in AXES)
    return design, scenario if flies else None, moving


def baseline_lines(linear: list[str], flown: tuple[list[str], list[Finding]] | None,
                   moving: bool) -> tuple[list[str], list[Finding]]:
    """The build's section from its parts (:func:`linear_section`, :func:`flown_section` or
    None), with the note for a design whose absorbers follow the rotor speed."""
    if not linear:
        return [], []
    lines, findings = (linear, []) if flown is None else (linear + flown[0], flown[1])
    if moving:
        lines = [*lines, "The simulated comparison with these baselines is not run for a design "
                 "whose absorbers follow the rotor speed (they fly the four-input step); the "
                 "comparison below flies it against its fixed absorbers and a sensor-side dynamic "
                 "notch on the moving scenario.", ""]
    return lines, findings


def build_adaptive_section(resolved: ResolvedDesign, scenarios: Sequence[Scenario], compare_on: str,
                           progress: Callable[[str], None], out: Path | None = None,
                           ranges: Sequence = ()) -> list[str]:
    """The Markdown lines of issue 13's comparison for ``vdva build``
    (:mod:`vdva_design.pipeline.adaptive_comparison`): on the ``compare_on`` scenario when it
    moves, else on the first of ``scenarios`` that does, with the design as that scenario
    resolves it; none when no scenario moves or the design has no absorber. With ``out`` (the
    build's ``simulations/`` folder) its JSON goes to ``out/<scenario>/adaptive_comparison.json``
    (sorted keys, two-space indent).

    First, for a design with moving absorbers, the section on them
    (:mod:`vdva_design.report.moving_section`): ``ranges``, the design check's moving ranges,
    and the estimators' lock and hold flown (:mod:`vdva_design.sim.estimator_lock`)."""
    lines = []
    if resolved.design.adaptive_absorbers():
        t0 = time.perf_counter()
        lines = moving_section(resolved.design, ranges, estimator_lock_runs(resolved.design))
        progress(f"  moving absorbers: {time.perf_counter() - t0:.1f} s")
    moving = [s for s in scenarios if is_moving(s)]
    if not moving:
        return lines
    t0 = time.perf_counter()
    scenario = next((s for s in moving if s.name == compare_on), moving[0])
    design = resolve_scenario(scenario, resolved).design
    if not any(design.axes[a].absorbers for a in AXES):
        return lines
    comp = adaptive_comparison(design, scenario)
    if out is not None:
        folder = out / scenario.name
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "adaptive_comparison.json").write_text(
            json.dumps(adaptive_json(comp), indent=2, sort_keys=True) + "\n")
    progress(f"  fixed, rotor-driven and notch on {scenario.name}: {time.perf_counter() - t0:.1f} s")
    return lines + adaptive_lines(comp, heading="###")
