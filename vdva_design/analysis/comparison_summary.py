"""What the linear comparison says, in words read from its numbers: where vdva wins, ties, loses.

:func:`headline_lines` compares vdva's row with every stable baseline's on each axis, on four
figures of the same loop: the attenuation at Ω and the worst over Ω ± 10 % (smaller is better,
ties within :data:`TIE_DB`), M_s (smaller) and the delay margin (larger; ties within
:data:`TIE_RATIO`), and says whether vdva's own row meets the one fairness rule.
:data:`EQUIVALENCE` states what vdva is (proof 7, :mod:`vdva_design.proofs.resonant_equivalence`)
and what it adds; :data:`MEASUREMENT_NOTCH` why a measurement notch cannot reject a force at Ω.
:func:`extra_sections` adds the frequency-adaptive PR (frozen, linear analysis only) and the
flight stacks' notch banks (:mod:`vdva_design.analysis.flight_stack_filters`), and
:func:`summary_json` the same numbers for ``compare.json``.

Examples
--------
>>> from vdva_design.analysis.baseline_compare import linear_comparison
>>> from vdva_design.design import paper_design
>>> rows = linear_comparison(paper_design(), "x", controllers=["pid", "pr"])
>>> verdicts(rows)[("x", "pid", "at Ω")]
'wins'
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from vdva_design.analysis.baseline_compare import LinearResult
from vdva_design.analysis.baseline_designs import fair_crossover
from vdva_design.analysis.flight_stack_filters import bank_comparison, bank_table
from vdva_design.analysis.resonant_designs import adaptive_pr_frozen
from vdva_design.design import Design
from vdva_design.fileio import json_number

__all__ = ["EQUIVALENCE", "MEASUREMENT_NOTCH", "METRICS", "TIE_DB", "TIE_RATIO", "extra_sections",
           "headline_lines", "headline_section", "summary_json", "verdicts"]

#: Attenuations within this many dB are a tie.
TIE_DB = 1.0
#: M_s and delay margins within this ratio (5 %) are a tie.
TIE_RATIO = 0.05
#: The figures compared, in order.
METRICS = ("at Ω", "over Ω ± 10 %", "M_s", "delay margin")

EQUIVALENCE = (
    "What vdva is (proof 7 of the derivations): the absorber k_a s²/(s² + Ω²) = k_a − "
    "k_a Ω²/(s² + Ω²) is a phase-compensated resonant term (φ = 90°, k_r = k_a Ω), so vdva's "
    "C(s) is exactly a PD (kp = β0 + k_a, kd = β1) plus a resonant controller at Ω: the same "
    "E/F, poles and margins. Its rejection is the internal model a proportional-resonant "
    "controller has; it is not a different mechanism. What vdva adds is around that term: a "
    "mechanical design rule for its gains (m_a, k_a = m_a Ω², Eq. 6), the proofs (Routh–Hurwitz, "
    "Lyapunov, the decay-rate ceilings), the tuners and the generated, verified C step. A PR "
    "tuned by the same method (its four closed-loop poles placed) has one more free parameter per "
    "term than vdva (vdva is the case a = k_r cos φ = 0), so it can match vdva exactly (placed at "
    "vdva's own poles it returns vdva's gains) or spend that freedom on margin, as the `pr` rows do.")

MEASUREMENT_NOTCH = (
    "The notch where flight stacks put it (pid-notch, the banks below): on the measurement it "
    "zeroes the loop gain at Ω, L(jΩ) = 0, so E/F(jΩ) = 1/(1 + L)·P = 1/(M (jΩ)²), the open "
    "plant's, whatever the controller: it cannot reject a force at Ω, only keep the controller "
    "from reacting to it (its purpose on a gyro: vibration in the measurement, not a force). "
    "Moving it to the control output changes nothing in a single loop (the same L = P C N). The "
    "variant that rejects the force is its inverse on the control path (pid-peak): C/N puts the "
    "notch into the sensitivity, E/F = P N/(N + P C), of depth ≈ d at Ω.")


def _cmp(v: float, b: float, *, db: bool, larger_better: bool = False) -> str:
    """'wins', 'ties' or 'loses' for vdva's ``v`` against a baseline's ``b``."""
    if math.isinf(v) and math.isinf(b) and (v > 0) == (b > 0):
        return "ties"
    if db:
        diff = v - b
        return "ties" if abs(diff) <= TIE_DB else ("wins" if diff < 0 else "loses")
    if not (v > 0 and b > 0):
        return "ties" if v == b else ("wins" if (v > b) == larger_better else "loses")
    ratio = v / b
    if abs(ratio - 1.0) <= TIE_RATIO:
        return "ties"
    return "wins" if (ratio > 1.0) == larger_better else "loses"


def verdicts(results: Sequence[LinearResult]) -> dict:
    """(axis, baseline, metric) → 'wins' / 'ties' / 'loses' of vdva, for every stable
    baseline row of ``results`` (metrics: :data:`METRICS`)."""
    out = {}
    for r in results:
        if r.name in ("vdva", "vdva-pd") or not r.stable:
            continue
        v = next(x for x in results if x.name == "vdva" and x.axis == r.axis and x.omega == r.omega)
        out[(r.axis, r.name, "at Ω")] = _cmp(v.attenuation_db, r.attenuation_db, db=True)
        out[(r.axis, r.name, "over Ω ± 10 %")] = _cmp(v.band_attenuation_db, r.band_attenuation_db, db=True)
        out[(r.axis, r.name, "M_s")] = _cmp(v.sensitivity_peak, r.sensitivity_peak, db=False)
        out[(r.axis, r.name, "delay margin")] = _cmp(v.delay_margin, r.delay_margin, db=False,
                                                     larger_better=True)
    return out


def _axes_with(by_axis: dict, metric: str, word: str) -> str:
    """'wins on x, y' (the axes where ``by_axis[axis][metric]`` is ``word``)."""
    return f"{word} on {', '.join(a for a in by_axis if by_axis[a].get(metric) == word)}"


def headline_lines(results: Sequence[LinearResult]) -> list[str]:
    """Markdown: per axis, vdva within the rule or not, and whom it beats, ties and loses to on
    each of :data:`METRICS`; then the totals."""
    table = verdicts(results)
    off = {(r.axis, r.name) for r in results if not r.within_rule}
    lines = []
    pr = {a: {m: w for (x, n, m), w in table.items() if x == a and n == "pr"}
          for a in dict.fromkeys(r.axis for r in results)}
    if any(pr.values()):
        lines.append("- **Against PR tuned by the same method** (its poles placed, M_s ≤ 2 where a "
                     "damping allows it): " + "; ".join(
                         f"{m}: " + ", ".join(_axes_with(pr, m, w) for w in ("wins", "ties", "loses")
                                              if any(pr[a].get(m) == w for a in pr))
                         for m in METRICS) + ".")
    for axis in dict.fromkeys(r.axis for r in results):
        vdva = next(r for r in results if r.axis == axis and r.name == "vdva")
        rule = "within the rule" if vdva.within_rule else f"outside the rule ({vdva.rule})"
        parts = []
        for metric in METRICS:
            groups = {k: [n + ("*" if (a, n) in off else "") for (a, n, m), w in table.items()
                          if a == axis and m == metric and w == k] for k in ("wins", "ties", "loses")}
            words = [f"{k} {'against' if k == 'wins' else 'with' if k == 'ties' else 'to'} "
                     f"{', '.join(v)}" for k, v in groups.items() if v]
            parts.append(f"{metric}: {'; '.join(words) or '—'}")
        lines.append(f"- **{axis}** (Ω = {vdva.omega:.4g} rad/s; vdva {rule}, M_s "
                     f"{vdva.sensitivity_peak:.3g}, delay margin {1e3 * vdva.delay_margin:.3g} ms): "
                     + ". ".join(parts) + ".")
    counts = {k: sum(1 for w in table.values() if w == k) for k in ("wins", "ties", "loses")}
    lines.append(f"- In all: vdva wins {counts['wins']}, ties {counts['ties']} and loses "
                 f"{counts['loses']} of these {len(table)} comparisons (a win on attenuation: "
                 f"more than {TIE_DB:g} dB lower; on M_s and delay margin: more than "
                 f"{100 * TIE_RATIO:g} % better; * a baseline row outside the one rule, as "
                 "its table row says).")
    return lines


def headline_section(results: Sequence[LinearResult], heading: str = "##") -> list[str]:
    """Markdown: the heading, the rule in one line, :func:`headline_lines` and :data:`EQUIVALENCE`."""
    return [f"{heading} Where vdva wins, ties and loses", "",
            "One rule for every controller, vdva included: the same base-loop crossover ωc (vdva's "
            "PD's) and one robustness bound, a stable loop with M_s ≤ 2 (actuator lag and hold "
            "included); each row of the tables below says whether it meets it (the fairness rule "
            "under them). vdva's design is compared as it is, not retuned to the rule.", "",
            *headline_lines(results), "", EQUIVALENCE, ""]


def extra_sections(design: Design, axes: Sequence[str], heading: str = "##") -> tuple[list[str], dict]:
    """(Markdown, JSON) of the frequency-adaptive PR and the flight stacks' banks on ``axes``
    (each at its first absorber's Ω)."""
    adaptive, banks = [], []
    for axis in axes:
        omega = float(design.axes[axis].absorbers[0].omega)
        adaptive.append(adaptive_pr_frozen(design, axis, omega))
        banks += bank_comparison(design, axis, omega, fair_crossover(design, axis))
    lines = [f"{heading} Frequency-adaptive PR (linear analysis only)", "",
             "`pr` with its resonant term moved to the disturbance's frequency ω' (known exactly) "
             "and its poles re-placed there, frozen at 9 frequencies over Ω ± 10 %: the rate at "
             "which ω' may move is not analysed. vdva's rotor-driven absorbers are the same "
             "construction (proof 7).", "",
             "| axis | Ω (rad/s) | resonant damping ζ | stable at every ω' | worst M_s | "
             "worst attenuation at ω' vs PD (dB) |", "|---|---|---|---|---|---|"]
    for a in adaptive:
        att = "−∞" if math.isinf(a.worst_attenuation_db) else f"{a.worst_attenuation_db:.3g}"
        lines.append(f"| {a.axis} | {a.omega:.4g} | {a.zeta:.3g} | {'yes' if a.stable else 'no'} | "
                     f"{a.worst_sensitivity_peak:.3g} | {att} |")
    lines += ["", f"{heading} Flight-stack notch banks, on the measurement", "",
              "PX4's dynamic notch (3 harmonics, 15 Hz bandwidth each, parked at its 25 Hz "
              "minimum), ArduPilot's harmonic notch (harmonics 1 and 2, bandwidth f/2, 40 dB) and "
              "Betaflight's RPM filter (3 harmonics, Q = 5, off at or below 100 Hz), each as its "
              "code computes the biquads at the controller rate, on the measurement of vdva's PD "
              "loop of the axis; the phase each adds at that loop's crossover ωc is what it "
              "costs every loop it sits in. " + MEASUREMENT_NOTCH, "", *bank_table(banks)]
    doc = {"adaptive_pr": [{"axis": a.axis, "omega_rad_s": a.omega, "zeta": a.zeta,
                            "stable": a.stable, "worst_sensitivity_peak": a.worst_sensitivity_peak,
                            "worst_attenuation_db": json_number(a.worst_attenuation_db)}
                           for a in adaptive],
           "flight_stack_banks": [{"axis": b.axis, "omega_rad_s": b.omega, "stack": b.bank.stack,
                                   "as_shipped": b.bank.shipped, "note": b.bank.note,
                                   "centres_hz": list(b.bank.centres_hz),
                                   "depth_db": json_number(b.depth_db),
                                   "phase_lag_deg_at_crossover": json_number(b.phase_lag_deg),
                                   "crossover_rad_s": b.crossover,
                                   "attenuation_db": json_number(b.attenuation_db),
                                   "against_open_plant_db": json_number(b.open_plant_db),
                                   "stable": b.stable,
                                   "sensitivity_peak": json_number(b.sensitivity_peak)}
                                  for b in banks]}
    return lines, doc


def summary_json(results: Sequence[LinearResult]) -> dict:
    """The headline for ``compare.json``: ``verdicts`` as a list, and the totals."""
    table = verdicts(results)
    return {"verdicts": [{"axis": a, "baseline": n, "metric": m, "vdva": w}
                         for (a, n, m), w in table.items()],
            "totals": {k: sum(1 for w in table.values() if w == k) for k in ("wins", "ties", "loses")},
            "tie_db": TIE_DB, "tie_ratio": TIE_RATIO}
