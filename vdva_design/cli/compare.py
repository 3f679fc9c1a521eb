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
Writes ``compare.md``, ``compare.json`` and the figure ``compare.png``
(:mod:`vdva_design.report.compare_figures`) into ``--out`` atomically and prints the Markdown.
``--scenario NAME`` (repeatable) adds the simulated comparison on that scenario, both plants
(:func:`vdva_design.pipeline.baseline_stage.simulated_sections`: every controller in the same
nonlinear loop, mode sampled) to ``compare.md`` and ``compare.json`` (key ``simulated``); on a
moving scenario also fixed, rotor-driven and estimated absorbers and a dynamic notch
(:mod:`vdva_design.pipeline.adaptive_comparison`, key ``adaptive``).
Exit 0 when it ran, 2 on bad input (nothing written).
"""

from __future__ import annotations

import json

import click

from vdva_design.analysis.baseline_compare import comparison_table, linear_comparison
from vdva_design.analysis.baseline_designs import BASELINES, FAIRNESS
from vdva_design.analysis.checks import check_design
from vdva_design.analysis.comparison_summary import (
    EQUIVALENCE,
    extra_sections,
    headline_section,
    summary_json,
)
from vdva_design.cli._common import (
    config_argument,
    default_out,
    fail_on_config_error,
    finish,
    load,
    out_option,
)
from vdva_design.design import AXES, ConfigError
from vdva_design.fileio import atomic_dir, json_number, json_ready
from vdva_design.pipeline.adaptive_comparison import (
    adaptive_comparison,
    adaptive_json,
    adaptive_lines,
    is_moving,
)
from vdva_design.pipeline.baseline_stage import simulated_sections
from vdva_design.pipeline.verdicts import design_verdict
from vdva_design.report.compare_figures import save_comparison_figure
from vdva_design.scenarios.parse import get_scenario, list_scenarios
from vdva_design.tuning.resolve import resolve_scenario

__all__ = ["command", "comparison_json"]


def _names(text: str | None, allowed, field: str) -> tuple[str, ...]:
    if text is None:
        return tuple(allowed)
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise ConfigError(field, f"must be a comma-separated list of {', '.join(allowed)}; "
                          f"got {text!r}")
    return names


def comparison_json(results, design_name: str, fingerprint: str, simulated=(), adaptive=(),
                    extra: dict | None = None) -> str:
    """``compare.json``: every result's numbers (SI units; non-finite as null), sorted keys;
    ``headline``: where vdva wins, ties and loses (:func:`~vdva_design.analysis.
    comparison_summary.summary_json`), ``equivalence`` its statement; ``extra``: the
    frequency-adaptive PR and the flight-stack banks (keys ``adaptive_pr``,
    ``flight_stack_banks``); ``simulated``: the documents of the simulated comparisons (key
    ``simulated``, if any); ``adaptive``: those of the moving scenarios' fixed/adaptive/notch
    comparison (key ``adaptive``)."""
    rows = []
    for r in results:
        rows.append({"controller": r.name, "axis": r.axis, "omega_rad_s": r.omega,
                     "motor_time_constant_s": r.tau_m, "stable": bool(r.stable),
                     "max_real_pole_1_s": json_number(r.max_real),
                     "poles": [[float(p.real), float(p.imag)] for p in r.poles],
                     "error_gain_at_omega": json_number(r.gain),
                     "attenuation_db": json_number(r.attenuation_db),
                     "worst_attenuation_db_band": json_number(r.band_attenuation_db),
                     "sensitivity_peak": json_number(r.sensitivity_peak),
                     "phase_margin_deg": json_number(r.phase_margin),
                     "crossover_rad_s": json_number(r.crossover),
                     "gain_margin": json_number(r.gain_margin),
                     "gain_margin_lower": json_number(r.gain_margin_lower),
                     "delay_margin_s": json_number(r.delay_margin),
                     "delay_s": json_number(r.delay),
                     "base_crossover_rad_s": json_number(r.base_crossover),
                     "within_rule": r.within_rule, "rule_broken": r.rule,
                     "zero_at_omega": r.gain == 0.0})
    doc = {"design": design_name, "design_fingerprint": fingerprint, "fairness": FAIRNESS,
           "kind": "linear, per axis (the feedback-linearised axis M s^2)", "results": rows,
           "headline": summary_json(results), "equivalence": EQUIVALENCE, **(extra or {})}
    if simulated:
        doc["simulated"] = json_ready(list(simulated))
    if adaptive:
        doc["adaptive"] = json_ready(list(adaptive))
    return json.dumps(doc, indent=2, sort_keys=True, allow_nan=False) + "\n"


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
    text = (f"# vdva against the usual controllers: design `{design.name}` "
            f"(fingerprint `{resolved.fingerprint}`)\n\n" + "\n".join(headline_section(results))
            + "\n## Linear, per axis\n\n" + comparison_table(results) + "\n" + "\n".join(extra_lines) + "\n")
    docs, adaptive, findings = [], [], []
    for scenario in flown:
        sdesign = resolve_scenario(scenario, resolved).design
        lines, found, flown_findings = simulated_sections(sdesign, scenario, chosen)
        findings += flown_findings
        if is_moving(scenario):      # issue 13: fixed, rotor-driven, estimated, dynamic notch
            comp = adaptive_comparison(sdesign, scenario)
            lines += ["", *adaptive_lines(comp, heading="##")]
            adaptive.append(adaptive_json(comp))
        text += "\n" + "\n".join(lines).rstrip() + "\n"
        docs += found
    with atomic_dir(out) as stage:
        (stage / "compare.md").write_text(text, encoding="utf-8", newline="\n")
        (stage / "compare.json").write_text(
            comparison_json(results, design.name, resolved.fingerprint, docs, adaptive, extra),
            encoding="utf-8",
            newline="\n")
        if plots:
            save_comparison_figure(design, picked, stage / "compare.png", chosen)
    click.echo(text)
    click.echo(f"wrote {out}: compare.md, compare.json{', compare.png' if plots else ''} "
               f"(design fingerprint {resolved.fingerprint})")
    verdict = design_verdict(resolved, check_design(design),
                             scope="every check holds" + (" and vdva flies every scenario" if flown else ""))
    finish(verdict.extend(findings), prefix="verdict: ")
