"""``vdva compare``: the design beside the controllers people fly instead (issue 14).

The linear comparison of :func:`vdva_design.analysis.baseline_compare.linear_comparison`, per
axis with an absorber, at each absorber's Ω: vdva (PD + absorbers), vdva absorbers-off (PD)
and the baselines of :data:`vdva_design.analysis.baseline_designs.BASELINES`, each tuned by the
fairness rule (:data:`~vdva_design.analysis.baseline_designs.FAIRNESS`), with the vehicle's
motor time constant as actuator lag. Writes ``compare.md``, ``compare.json`` and the figure
``compare.png`` (:mod:`vdva_design.report.compare_figures`) into
``--out`` atomically and prints the Markdown. The simulated comparison (paper scenarios,
both plants) is not built yet. Exit 0 when it ran, 2 on bad input (nothing written).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from vdva_design.analysis.baseline_compare import comparison_table, linear_comparison
from vdva_design.analysis.baseline_designs import BASELINES, FAIRNESS
from vdva_design.cli._common import config_argument, fail_on_config_error, load
from vdva_design.design import AXES, ConfigError
from vdva_design.fileio import atomic_dir
from vdva_design.report.compare_figures import save_comparison_figure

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


def _number(x: float):
    return float(x) if math.isfinite(x) else None


def comparison_json(results, design_name: str, fingerprint: str) -> str:
    """``compare.json``: every result's numbers (SI units; non-finite as null), sorted keys."""
    rows = []
    for r in results:
        rows.append({"controller": r.name, "axis": r.axis, "omega_rad_s": r.omega,
                     "motor_time_constant_s": r.tau_m, "stable": bool(r.stable),
                     "max_real_pole_1_s": _number(r.max_real),
                     "poles": [[float(p.real), float(p.imag)] for p in r.poles],
                     "error_gain_at_omega": _number(r.gain),
                     "attenuation_db": _number(r.attenuation_db),
                     "worst_attenuation_db_band": _number(r.band_attenuation_db),
                     "sensitivity_peak": _number(r.sensitivity_peak),
                     "phase_margin_deg": _number(r.phase_margin),
                     "crossover_rad_s": _number(r.crossover),
                     "gain_margin": _number(r.gain_margin),
                     "gain_margin_lower": _number(r.gain_margin_lower),
                     "delay_margin_s": _number(r.delay_margin),
                     "zero_at_omega": r.gain == 0.0})
    doc = {"design": design_name, "design_fingerprint": fingerprint, "fairness": FAIRNESS,
           "kind": "linear, per axis (the feedback-linearised axis M s^2)", "results": rows}
    return json.dumps(doc, indent=2, sort_keys=True, allow_nan=False) + "\n"


@click.command("compare")
@config_argument
@click.option("--controllers", "-c", default=None, metavar="LIST",
              help=f"Baselines to compare, comma-separated [default: {','.join(BASELINES)}].")
@click.option("--axes", default=None, metavar="LIST",
              help="Axes, comma-separated [default: every axis with an absorber].")
@click.option("--out", "-o", type=click.Path(file_okay=False), default=None,
              help="Output folder [default: vdva-out/compare].")
@click.option("--plots/--no-plots", default=True, show_default=True,
              help="Write compare.png (|E/F(jω)| of every controller, one panel per axis).")
@fail_on_config_error
def command(config, controllers, axes, out, plots):
    """Compare the design with PID, PID + notch, PR, ADRC and a disturbance observer.

    Linear, per axis: stability, |E/F(jΩ)| at each absorber frequency, the attenuation
    against vdva's absorbers-off PD at Ω and the worst over Ω ± 10 % (dB), the peak
    sensitivity, the phase, gain and delay margins, with the vehicle's motor lag. Every
    baseline is tuned to the same crossover as vdva's PD (the fairness rule, printed).
    Writes compare.md, compare.json and compare.png. Exit 0, or 2 on bad input (nothing
    written).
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
    results = [r for a in picked for r in linear_comparison(design, a, controllers=chosen)]
    text = (f"# vdva against the usual controllers: design `{design.name}` "
            f"(fingerprint `{resolved.fingerprint}`)\n\n" + comparison_table(results))
    out = Path(out) if out else Path("vdva-out", "compare")
    with atomic_dir(out) as stage:
        (stage / "compare.md").write_text(text, encoding="utf-8", newline="\n")
        (stage / "compare.json").write_text(
            comparison_json(results, design.name, resolved.fingerprint), encoding="utf-8",
            newline="\n")
        if plots:
            save_comparison_figure(design, picked, stage / "compare.png", chosen)
    click.echo(text)
    click.echo(f"wrote {out}: compare.md, compare.json{', compare.png' if plots else ''} "
               f"(design fingerprint {resolved.fingerprint})")
