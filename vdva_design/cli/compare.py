"""``vdva compare``: the design beside the controllers people fly instead (issue 14).

The linear comparison of :func:`vdva_design.analysis.baseline_compare.linear_comparison`, per
axis with an absorber, at each absorber's Ω: vdva (PD + absorbers), vdva absorbers-off (PD)
and the baselines of :data:`vdva_design.analysis.baseline_designs.BASELINES`, each tuned by the
fairness rule (:data:`~vdva_design.analysis.baseline_designs.FAIRNESS`: one rule for every
controller, vdva included, each row saying whether it meets it), with the vehicle's motor time
constant as actuator lag; above them the headline of where vdva wins, ties and loses and the
statement of what vdva is (:mod:`vdva_design.analysis.comparison_summary`, proof 7 of
:mod:`vdva_design.proofs.resonant_equivalence`), below them the frequency-adaptive PR and the
PX4, ArduPilot and Betaflight notch banks (:mod:`vdva_design.analysis.flight_stack_filters`).
Writes ``compare.md``, ``compare.json`` (:mod:`vdva_design.report.compare_files`) and the
figure ``compare.png`` (:mod:`vdva_design.report.compare_figures`) into ``--out`` atomically
and prints the Markdown.
``--scenario NAME`` (repeatable) adds the simulated comparison on that scenario, both plants
(:func:`vdva_design.pipeline.baseline_stage.simulated_sections`: every controller in the same
nonlinear loop, mode sampled) to ``compare.md`` and ``compare.json`` (key ``simulated``); on a
moving scenario also fixed, rotor-driven and estimated absorbers and a dynamic notch
(:mod:`vdva_design.pipeline.adaptive_comparison`, key ``adaptive``).
Exit 0 when it ran, 2 on bad input (nothing written).
"""

from __future__ import annotations

import click

from vdva_design.analysis.baseline_compare import linear_comparison
from vdva_design.analysis.baseline_designs import BASELINES
from vdva_design.analysis.checks import check_design
from vdva_design.analysis.comparison_summary import extra_sections
from vdva_design.cli._common import (
    config_argument,
    default_out,
    fail_on_config_error,
    finish,
    load,
    out_option,
)
from vdva_design.design import AXES, ConfigError
from vdva_design.fileio import atomic_dir
from vdva_design.pipeline.adaptive_comparison import (
    adaptive_comparison,
    adaptive_json,
    adaptive_lines,
    is_moving,
)
from vdva_design.pipeline.baseline_stage import simulated_sections
from vdva_design.pipeline.verdicts import design_verdict
from vdva_design.report.compare_figures import save_comparison_figure
from vdva_design.report.compare_files import compare_json, compare_markdown, write_compare_files
from vdva_design.scenarios.parse import get_scenario, list_scenarios
from vdva_design.tuning.resolve import resolve_scenario

__all__ = ["command"]


def _names(text: str | None, allowed, field: str) -> tuple[str, ...]:
    if text is None:
        return tuple(allowed)
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise ConfigError(field, f"must be a comma-separated list of {', '.join(allowed)}; "
                          f"got {text!r}")
    return names


@click.command("compare")
@config_argument
@click.option("--controllers", "-c", default=None, metavar="LIST",
              help=f"Baselines to compare, comma-separated [default: {','.join(BASELINES)}].")
@click.option("--axes", default=None, metavar="LIST",
              help="Axes, comma-separated [default: every axis with an absorber].")
@out_option("Output folder (the build has none: its report carries the comparison).",
            default_out("compare"))
@click.option("--plots/--no-plots", default=True, show_default=True,
              help="Write compare.png (|E/F(jω)| of every controller, one panel per axis).")
@click.option("--scenario", "-s", "scenarios", multiple=True, metavar="NAME",
              help="Also fly every controller on this scenario, on the ideal and rigid-body plants "
                   "(repeatable).")
@fail_on_config_error
def command(config, controllers, axes, out, plots, scenarios):
    """Compare the design with PID, PID + notch, PID + peak, PR, ADRC and a DOB.

    Linear, per axis: stability, |E/F(jΩ)| at each absorber frequency, the attenuation
    against vdva's absorbers-off PD at Ω and the worst over Ω ± 10 % (dB), the peak
    sensitivity, the phase, gain and delay margins, with the vehicle's motor lag. One rule
    for every controller, vdva included (the same crossover as vdva's PD, M_s <= 2), each
    row saying whether it meets it; a headline of where vdva wins, ties and loses; the
    frequency-adaptive PR; the PX4, ArduPilot and Betaflight notch banks.
    Writes compare.md, compare.json and compare.png. With --scenario, the same controllers
    fly that scenario in the nonlinear loop (sampled, both plants): error amplitude at each
    disturbance frequency, RMS and peak errors, peak inputs, settling; a diverged run is
    reported. On a moving scenario also the design's absorbers fixed, rotor-driven and
    estimated, and a dynamic notch, on the same ramp. Exit 0 when the design passes its checks
    and vdva completes every flight (or stops only where the scenario's disturbance is beyond
    the rotors' authority: listed as expected, with the reason), 1 otherwise (everything is still
    written), 2 on bad input (nothing written).
    """
    chosen = _names(controllers, BASELINES, "--controllers")
    resolved = load(config)
    design = resolved.design
    with_absorbers = [a for a in AXES if design.axes[a].absorbers]
    picked = _names(axes, AXES, "--axes")
    if axes is not None:
        missing = [a for a in picked if a not in with_absorbers]
        if missing:
            raise ConfigError("--axes", f"{', '.join(missing)} has no absorber to compare at")
    else:
        picked = tuple(with_absorbers)
    available = list_scenarios(resolved.raw)
    bad = [n for n in scenarios if n not in available]
    if bad:
        raise ConfigError("--scenario", f"unknown scenario {bad[0]!r}; allowed: {', '.join(available)}")
    flown = [get_scenario(n, resolved.raw) for n in dict.fromkeys(scenarios)]
    results = [r for a in picked for r in linear_comparison(design, a, controllers=chosen)]
    extra_lines, extra = extra_sections(design, picked)
    sections, docs, adaptive, findings = [], [], [], []
    for scenario in flown:
        sdesign = resolve_scenario(scenario, resolved).design
        lines, found, flown_findings = simulated_sections(sdesign, scenario, chosen)
        findings += flown_findings
        if is_moving(scenario):      # issue 13: fixed, rotor-driven, estimated, dynamic notch
            comp = adaptive_comparison(sdesign, scenario)
            lines += ["", *adaptive_lines(comp, heading="##")]
            adaptive.append(adaptive_json(comp))
        sections.append(lines)
        docs += found
    text = compare_markdown(results, design.name, resolved.fingerprint, extra_lines, sections)
    with atomic_dir(out) as stage:
        write_compare_files(stage, text, compare_json(results, design.name, resolved.fingerprint,
                                                      docs, adaptive, extra))
        if plots:
            save_comparison_figure(design, picked, stage / "compare.png", chosen)
    click.echo(text)
    click.echo(f"wrote {out}: compare.md, compare.json{', compare.png' if plots else ''} "
               f"(design fingerprint {resolved.fingerprint})")
    verdict = design_verdict(resolved, check_design(design),
                             scope="every check holds" + (" and vdva flies every scenario" if flown else ""))
    finish(verdict.extend(findings), prefix="verdict: ")
