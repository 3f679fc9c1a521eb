"""``vdva compare``'s files: ``compare.md`` and ``compare.json``, one writer for both.

The command computes (:func:`vdva_design.analysis.baseline_compare.linear_comparison`, the
simulated and adaptive comparisons of :mod:`vdva_design.pipeline`); this module only presents
what it computed: the Markdown page (:func:`compare_markdown`), the JSON document
(:func:`compare_json`: SI units, non-finite numbers as null, sorted keys) and the writer of
both (:func:`write_compare_files`, UTF-8, ``\\n`` line ends).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from vdva_design.analysis.baseline_compare import comparison_table
from vdva_design.analysis.baseline_designs import FAIRNESS
from vdva_design.analysis.comparison_summary import EQUIVALENCE, headline_section, summary_json
from vdva_design.fileio import json_number, json_ready

__all__ = ["compare_json", "compare_markdown", "write_compare_files"]


def compare_markdown(results, design_name: str, fingerprint: str, extra_lines: Sequence[str],
                     sections: Sequence[Sequence[str]] = ()) -> str:
    """``compare.md``: the headline, the linear table of ``results``, the extra tables
    (``extra_lines``: the frequency-adaptive PR and the flight-stack banks) and one section of
    Markdown lines per flown scenario."""
    text = (f"# vdva against the usual controllers: design `{design_name}` "
            f"(fingerprint `{fingerprint}`)\n\n" + "\n".join(headline_section(results))
            + "\n## Linear, per axis\n\n" + comparison_table(results) + "\n" + "\n".join(extra_lines) + "\n")
    for lines in sections:
        text += "\n" + "\n".join(lines).rstrip() + "\n"
    return text


def compare_json(results, design_name: str, fingerprint: str, simulated=(), adaptive=(),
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


def write_compare_files(folder: str | Path, markdown: str, document: str) -> list[Path]:
    """Write ``compare.md`` (``markdown``) and ``compare.json`` (``document``) into ``folder``;
    the paths written."""
    folder = Path(folder)
    paths = [folder / "compare.md", folder / "compare.json"]
    for path, text in zip(paths, (markdown, document), strict=True):
        path.write_text(text, encoding="utf-8", newline="\n")
    return paths
