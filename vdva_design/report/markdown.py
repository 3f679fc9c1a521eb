"""The Markdown stability report a reviewer reads before a design flies.

:func:`render_report` turns the results of every stage — proofs, design check,
tuning, simulations, generated code — into one GitHub-flavoured Markdown page
with LaTeX math and relative links to PNG figures beside it. It computes
nothing itself and prints nothing; :mod:`vdva_design.pipeline.build` runs the stages.

The text is deterministic: no dates, no timings, numbers rounded for reading,
so regenerating a report of the same design is byte-identical.
"""

from __future__ import annotations

import math

from vdva_design.analysis.robustness import MODEL
from vdva_design.analysis.verdict import Verdict
from vdva_design.design import AXES, POSITION_AXES
from vdva_design.fileio import LAYOUT
from vdva_design.proofs.markdown import PROOF_FILES, proof_cells
from vdva_design.proofs.two_absorber_ceiling import prove_two_absorber_ceiling
from vdva_design.report.code_section import code_section
from vdva_design.report.inputs import ReportInputs, ScenarioRun
from vdva_design.report.text_format import AXIS_NAMES as _NAME
from vdva_design.report.text_format import db_text as _db
from vdva_design.report.text_format import error_text as _err
from vdva_design.report.text_format import image as _image
from vdva_design.report.text_format import number as _g
from vdva_design.report.text_format import ok_text as _ok
from vdva_design.tuning.resolve import design_fingerprint

__all__ = [
    "render_report",
]

# --------------------------------------------------------------------------- sections

def _verdict(inp: ReportInputs) -> list[str]:
    chk = inp.check
    verdict = inp.verdict if inp.verdict is not None else _default_verdict(inp)
    lines = [f"**Verdict: {verdict.headline()}.** "
             f"Proofs: {sum(p.verified for p in inp.proofs.proofs)}/{len(inp.proofs.proofs)} hold; "
             f"design checks: {'pass' if chk.passed else 'FAIL'}; "
             f"simulations: {sum(not r.error for r in inp.runs)}/{len(inp.runs)} complete"
             + ("; the rigid-body plant: **diverges**." if inp.flight_failures else "."), ""]
    if verdict.failures():
        lines += ["Failures (each fails the verdict and the exit code):", "",
                  *[f"- **{f.source}**: {f.message}" for f in verdict.failures()], ""]
    if verdict.expected():
        lines += ["Expected failures (declared by the scenario that shows them, with the reason; "
                  "listed, not counted as passes):", "",
                  *[f"- **{f.source}**: {f.message} — *expected*: {f.expected}" for f in verdict.expected()],
                  ""]
    lines += [
             "| axis | stable | slowest decay (1/s) | ceiling (1/s) | gain margin | phase margin | "
             "stability margin | disk margin α (gains; phase) | rejection at Ω (dB) | "
             "≥ 20 dB band (rad/s) | sampled loop | largest τ_m (ms): absorbers / PD |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for a in AXES:
        c = chk.axes[a]
        stable = c.hurwitz_symbolic and c.hurwitz_numeric
        m = c.margins
        rej = ", ".join(f"{_db(d)} at {_g(w)}" for w, d in zip(c.omegas, c.rejection_db, strict=True)) or "—"
        band = ", ".join(f"{_g(hi - lo)} ({_g(lo, 4)}–{_g(hi, 4)})" for lo, hi in c.band_20db) or "—"
        gm = _g(m.gain_margin) if m.gain_margin_lower == 0 else f"{_g(m.gain_margin_lower)}–{_g(m.gain_margin)}"
        k = c.disk
        disk = (f"{_g(k.alpha)} ({_g(k.gain_lower)}–{_g(k.gain_upper)}; {_g(k.phase)}°)" if k.stable
                else "— (unstable)")
        ceiling = "—" if c.ceiling is None else f"{_g(c.ceiling)} ({'proved' if c.ceiling_proved else 'computed'})"
        row = (f" | {_ok(stable)} | {_g(c.decay_rate)} | {ceiling} | {gm} | "
               f"{_g(m.phase_margin)}° | {_g(m.stability_margin)} | {disk} | {rej} | {band} | "
               f"{'stable' if c.sampled_stable else '**UNSTABLE**'} (ρ = {c.sampled_radius:.6f}) | "
               f"{_lag_cell(c)} |")
        if a == "y" and lines[-1] == f"| {_NAME['x']}{row}":     # identical x and y: one row
            lines[-1] = f"| x, y{row}"
        else:
            lines.append(f"| {_NAME[a]}{row}")
    lines += ["", f"Sampled loop at {_g(chk.rate)} Hz: spectral radius ρ of the discrete loop (plant with "
              "zero-order hold, absorbers stepped exactly); stable iff ρ < 1. Time-scale separation of the "
              f"attitude over the position loops: {_g(chk.separation)} (required ≥ {_g(chk.separation_min)}). "
              "Margins are of the loop the vehicle has, broken at the plant input: "
              "$L(s) = C(s)\\,e^{-sT/2}/(Ms^2(\\tau_m s + 1))$, with "
              f"{chk.loop.describe()}, the hold's delay evaluated exactly (the computation of "
              "`vdva compare`'s margins); stability margin $= \\min_\\omega|1 + L(j\\omega)|$; gain margin "
              "a–b: the loop tolerates gains between a and b times its own; disk margin "
              "$\\alpha = 1/\\max_\\omega|S - 1/2|$, $S = 1/(1 + L)$ (symmetric): the gain factors and the "
              "phase it tolerates at once, the absorbers' poles on the $j\\omega$ axis included "
              "($S = 0$ there). Rejection is $|G_{PD}(j\\Omega)|/|G(j\\Omega)|$ against "
              "the same gains without absorbers (an exact notch is infinite; beyond 200 dB the floating-point "
              "evaluation is at round-off, shown as ≥ 200).",
              "", _lag_sentence(chk)]
    lines += ["", *_ceiling_lines(chk)]
    warns = chk.warnings()
    if warns:
        lines += ["", "<details><summary>Quality notes (do not fail the check)</summary>", ""]
        lines += [f"- {w}" for w in warns] + ["", "</details>"]
    return lines


def _default_verdict(inp: ReportInputs) -> Verdict:
    """The verdict a report given none shows: the check, the proofs, the runs and flights."""
    v = Verdict(f"design `{inp.design.name}`").add("design check", inp.check.failures())
    v = v.add("proof", [f"{p.title}" + (f" [{p.axis}]" if p.axis else "") + f": {p.reason}"
                        for p in inp.proofs.failures()])
    for r in inp.runs:
        v = v.add(f"scenario {r.name}", [r.error] if r.error else [])
    return v.add("rigid body", inp.flight_failures)


def _lag_cell(c) -> str:
    """Largest motor time constant, ms, with absorbers / for the PD baseline; bold if not covered."""
    def one(t):
        return "∞" if math.isinf(t) else f"{1e3 * t:.3g}"
    cell = f"{one(c.tau_limit)} / {one(c.tau_limit_pd)}"
    return cell if c.lag_covered else f"**{cell}**"


def _lag_sentence(chk) -> str:
    tau_m = chk.design.vehicle.motor_time_constant
    stated = (f"the vehicle's motor time constant τ_m = {1e3 * tau_m:.3g} ms must be below it on "
              "every axis (bold: it is not)" if tau_m > 0 else
              "the vehicle states no motor time constant (`vehicle.motor_time_constant` = 0: ideal "
              "actuators, the paper's model), so it is reported, not required")
    return ("Largest τ_m: the largest motor time constant for which the axis loop stays stable, "
            f"computed for the {MODEL} model (linear loop of Eq. 14, the rotors' lag "
            "1/(τ_m s + 1) in series, the controller's zero-order hold at the controller rate; the "
            "smaller of the half-sample-delay and the exact sampled-data estimates), with the "
            f"absorbers and for the PD baseline (same gains, absorbers removed); {stated}.")


def _design_section(inp: ReportInputs) -> list[str]:
    d = inp.design
    v, c = d.vehicle, d.controller
    lines = ["## The design", "",
             f"Tuning method: **{d.tuning}**.", "",
             "| vehicle | value |", "|---|---|",
             f"| mass $m$ | {_g(v.mass, 4)} kg |",
             f"| inertia $J_x, J_y, J_z$ | {_g(v.inertia[0], 5)}, {_g(v.inertia[1], 5)}, {_g(v.inertia[2], 5)} kg·m² |",
             f"| arm length $l$ | {_g(v.arm_length)} m |",
             f"| $g$ | {_g(v.g, 4)} m/s² |",
             f"| gyroscopic $J_r\\Omega_n$ | {_g(v.rotor_inertia)} kg·m² × {_g(v.rotor_speed)} rad/s |",
             "| motor time constant τ_m | "
             + (f"{_g(1e3 * v.motor_time_constant)} ms |" if v.motor_time_constant > 0 else
                "not stated (ideal actuators) |"),
             "", "| controller | value |", "|---|---|",
             f"| rate | {_g(c.rate)} Hz |", f"| precision | {c.precision} |",
             f"| attitude-reference derivatives | {c.attitude_reference}"
             + (f" (command filter ω_f = {_g(c.filter_omega)} rad/s, ζ_f = {_g(c.filter_zeta)})"
                if c.attitude_reference == "filter" else " (zero feed-forward)") + " |",
             f"| tilt limit | {_g(c.tilt_limit)} rad |",
             f"| saturation | u ≤ {_g(c.max_thrust)} N, τ ≤ {', '.join(_g(t) for t in c.max_torque)} N·m |",
             "", "| axis | β0 | β1 | absorbers: Ω (rad/s), $m_a$, $k_a = m_a\\Omega^2$ |", "|---|---|---|---|"]
    for a in AXES:
        loop = d.axes[a]
        unit_m, unit_k = ("kg", "N/m") if a in POSITION_AXES else ("kg·m²", "N·m/rad")
        abs_txt = "; ".join(f"{_g(ab.omega)}, {_g(ab.mass, 4)} {unit_m}, {_g(ab.stiffness, 4)} {unit_k}"
                            for ab in loop.absorbers) or "none (PD)"
        lines.append(f"| {_NAME[a]} | {_g(loop.beta0, 4)} | {_g(loop.beta1, 4)} | {abs_txt} |")
    if inp.tuning is not None:
        notes = inp.tuning.notes() if hasattr(inp.tuning, "notes") else []
        if notes:
            lines += ["", "Tuning notes:", ""] + [f"- {n}" for n in notes]
    return lines


#: What each proof claims, for every axis at once (the derivations state it per axis).
_CLAIMS = {
    "error-polynomial": "Eliminating $\\eta$ gives a monic error polynomial of degree $2 + 2N$; "
                        "for $N = 1$ it is Eq. 17.",
    "hurwitz": "The error polynomial is Hurwitz for every positive $\\beta_0, \\beta_1, k_{a,k}, m_{a,k}$ "
               "(distinct $\\Omega_k$ for $N \\ge 2$).",
    "lyapunov": "$\\dot V = -c\\,y_2^2$ for Eq. 10 along Eq. 9 ($N = 1$); the loop energy has "
                "$\\dot E = -\\beta_1\\dot e^2$ and LaSalle gives $e, \\dot e, \\eta_k \\to 0$.",
}


#: Where the report (``reports/README.md``) finds the proofs: the build's, and ``vdva derive``'s,
#: ``derivations/`` beside it.
_DERIVATIONS = f"../{LAYOUT['derive']}"


def _proofs_section(inp: ReportInputs) -> list[str]:
    lines = ["## Proofs", "",
             f"Derived by SymPy from the one model; full derivations in [derivations]({_DERIVATIONS}/README.md).",
             "", "| proof | claim | " + " | ".join(_NAME[a] for a in AXES) + " |",
             "|---|---|" + "---|" * len(AXES)]
    for key, (fname, heading) in PROOF_FILES.items():
        proofs = inp.proofs.by_key(key)
        if not proofs:
            continue
        claim = _CLAIMS.get(key, proofs[0].statement).replace("|", "\\|")
        cells = proof_cells(proofs, mark="¹")
        lines.append(f"| [{heading}]({_DERIVATIONS}/{fname}) | {claim} | " + " | ".join(cells) + " |")
    if any(p.scope != "symbolic" for p in inp.proofs.proofs):
        lines += ["", "¹ for this design's numbers in exact arithmetic (symbolic determinants too large)."]
    return lines


def _poles_section(inp: ReportInputs) -> list[str]:
    chk = inp.check
    lines = ["## Poles, damping and decay", "",
             "| axis | closed-loop poles (1/s) | damping ζ_min | slowest decay (1/s) | e-fold time (s) |",
             "|---|---|---|---|---|"]
    for a in AXES:
        c = chk.axes[a]
        poles = ", ".join(_pole(p) for p in c.poles if p.imag >= 0)
        efold = 1.0 / c.decay_rate if c.decay_rate > 0 else math.inf
        lines.append(f"| {_NAME[a]} | {poles} | {_g(c.damping)} | {_g(c.decay_rate)} | {_g(efold)} |")
    lines += ["", "Poles listed once per conjugate pair. Routh–Hurwitz determinants "
              "$\\Delta_1 \\ldots \\Delta_n$ of each error polynomial (scaled by $M\\prod m_{a,k}$), "
              "evaluated for this design:", "",
              "| axis | Δ_1 … Δ_n | all > 0 |", "|---|---|---|"]
    for a in AXES:
        c = chk.axes[a]
        dets = ", ".join(_g(x) for x in c.hurwitz_determinants)
        lines.append(f"| {_NAME[a]} | {dets} | {_ok(c.hurwitz_symbolic)} |")
    return lines


def _pole(p: complex) -> str:
    if abs(p.imag) < 1e-12 * max(1.0, abs(p)):
        return _g(p.real, 4)
    return f"{_g(p.real, 4)} ± {_g(abs(p.imag), 4)}j"


def _figures_section(inp: ReportInputs) -> list[str]:
    captions = {"bode-disturbance.png": "Disturbance-to-error magnitude per axis: notch at every Ω "
                                        "beside the PD baseline",
                "mistuning.png": "Attenuation against mistuning of the disturbance frequency",
                "poles.png": "Pole maps of the error loops"}
    lines = ["## Frequency response, mistuning and poles", ""]
    for name, path in inp.design_figures.items():
        lines += [f"**{captions.get(name, name)}.**", "", _image(captions.get(name, name), path), ""]
    return lines[:-1]


def _run_rows(run: ScenarioRun) -> list[str]:
    m = run.metrics
    base = m.has_baseline
    lines = ["| axis | RMS error | peak error | disturbance Ω (rad/s) | error amplitude at Ω"
             + (" | attenuation vs absorbers off (dB)" if base else "") + " |",
             "|---|---|---|---|---" + ("|---" if base else "") + "|"]
    for a in AXES:
        am = m.axes[a]
        own = m.own_frequencies.get(a, [])
        amps = ", ".join(_err(am.amplitudes.get(w), am.unit) for w in own) or "—"
        row = (f"| {_NAME[a]} | {_err(am.rms, am.unit)} | {_err(am.peak, am.unit)} | "
               f"{', '.join(_g(w) for w in own) or '—'} | {amps}")
        if base:
            row += f" | {_db(m.attenuation(a)) if own else '—'}"
        lines.append(row + " |")
    pk = m.peak_inputs
    lines += ["", f"Window {_g(m.window[0])}–{_g(m.window[1])} s. Peak inputs over the run: "
              f"u {_g(pk['u'])} N, τ_φ {_g(pk['tau_phi'])} N·m, τ_θ {_g(pk['tau_theta'])} N·m, "
              f"τ_ψ {_g(pk['tau_psi'])} N·m; peak tilt {_g(m.peak_tilt)} rad. {_limits_sentence(m.limits)}"]
    return lines


#: The controller's limits in words (the names of ``metrics.json``'s ``limits``).
_LIMIT_WORDS = {"attitude_reference_tilt": "the tilt limit on θ*, φ*", "measured_tilt": "the measured-tilt guard",
                "thrust": "the thrust limits", "torque": "the torque limits",
                "vertical_force_floor": "the 0.1 m g floor of Eqs. 15–16"}


def _limits_sentence(limits: dict) -> str:
    """Which of the controller's stated limits acted in a run, from when and how often."""
    if not limits:
        return ""
    skipped = [_LIMIT_WORDS.get(n, n) for n in limits.get("not_applied", [])]
    text = "Not applied in this mode: " + ", ".join(skipped) + ". " if skipped else ""
    reached = limits.get("reached", [])
    if not reached:
        return text + "No limit of the controller acted."
    return text + "Limits that acted: " + "; ".join(
        f"{_LIMIT_WORDS.get(n, n)} from {_g(limits['first_s'][n])} s "
        f"({_g(100 * limits['fraction'][n], 2)} % of the steps)" for n in reached) + "."


def _simulation_section(inp: ReportInputs) -> list[str]:
    lines = ["## Simulations", "",
             "The nonlinear closed loop (Eq. 3 with Eqs. 13–16), RK4 at the scenario's step "
             "(continuous mode) or the discrete controller step with zero-order hold (sampled mode). "
             "Errors are $e = i - i_{ref}$; amplitudes at each disturbance frequency are least-squares "
             "fits over the window; attenuation compares with the same scenario with every absorber removed."]
    for run in inp.runs:
        lines += ["", f"### {run.name} ({run.mode})", "",
                  f"{run.description.rstrip('.')}. Design: `{run.design_name}` "
                  f"(checks {'pass' if run.design_passed else 'FAIL: ' + '; '.join(run.design_failures)})."
                  + (f" {run.note}" if run.note else "")]
        if run.error:
            lines += ["", f"**Stopped: {run.error}**"]
        if run.metrics is not None:
            lines += ["", *_run_rows(run)]
        for caption, path in run.figures:
            lines += ["", _image(caption, path)]
    if inp.comparisons:
        lines += ["", "### Choices compared", "",
                  "| comparison | variant | worst attenuation x, y, z (dB) | RMS x, y, z (m) |", "|---|---|---|---|"]
        for label, (name_a, m_a), (name_b, m_b) in inp.comparisons:
            for variant, m in ((f"{name_a} (default)", m_a), (name_b, m_b)):
                att = ", ".join(_db(m.attenuation(a)) if m.has_baseline else "—" for a in POSITION_AXES)
                rms = ", ".join(_err(m.axes[a].rms, "") .strip() for a in POSITION_AXES)
                lines.append(f"| {label} | {variant} | {att} | {rms} |")
    return lines


_ERRATA = [
    ("Eq. 20 (Bézier step) is garbled in the text",
     "$B(\\tau) = \\tau^5(252 - 1050\\tau + 1800\\tau^2 - 1575\\tau^3 + 700\\tau^4 - 126\\tau^5)$, "
     "$\\tau = (t - T_1)/(T_2 - T_1)$: $B(0) = 0$, $B(1) = 1$, derivatives 1–4 vanish at both ends."),
    ("Eq. 13 needs $\\dot\\phi^*, \\ddot\\phi^*, \\dot\\theta^*, \\ddot\\theta^*$, never defined",
     "default: a second-order command filter on $\\phi^*, \\theta^*$ (states in the controller, exact "
     "zero-order-hold map in the C); alternative `attitude_reference = \"none\"`: zero feed-forward. "
     "Both are compared above when the paper's scenarios run."),
    ("Table 2's Lissajous derivatives carry sign slips",
     "derived from $x^*, y^*$ symbolically (SymPy) instead of copied; $T = t/2$, switch at 9.4 s ≈ 3π s "
     "where $x^* = y^* = 0$ (the reference velocity still jumps there)."),
    ("Scenario 1 timings are vague (“in 10 and 15 s”, yaw “near 19 s”)",
     "named, configurable fields of each scenario (`vdva simulate --list`); the yaw cosine "
     "$0.5\\cos(0.25t)$ starts at $6\\pi \\approx 18.85$ s, where its value meets the Bézier end value "
     "but its rate jumps by 0.125 rad/s (the τ_ψ spike there)."),
    ("β0 = ω_n², β1 = 2ζω_n are raw gains, not scaled by m or J",
     "kept as the paper does; the effective damping of each loop differs from ζ, so the report shows "
     "the real poles."),
    ("Absorbers of the angle axes and of scenario 2 are not tuned in the paper",
     "each absorber at its disturbance frequency, $m_a = J/2$ on angle axes mirroring $m_a = m/2$."),
    ("Eq. 3's $\\Omega_n$ is not given", "default 0 (no gyroscopic term), configurable."),
    ("Noise Eq. 23", "$\\gamma_n = \\gamma + \\Gamma[\\mathcal U(0,1) + \\mathrm{sign}(\\mathcal N(0,1)) - 0.5]$, "
     "Γ = 0.25, on φ, θ, ψ, seeded."),
    ("Disturbance start times", "every force $f_x, f_y, f_z$ starts after 20 s in both scenarios; "
     "torques as the text states."),
]


def _errata_section() -> list[str]:
    lines = ["## Where the paper is silent or wrong: the choices made", "",
             "| the paper | vdva's choice |", "|---|---|"]
    lines += [f"| {a} | {b} |" for a, b in _ERRATA]
    return lines


def render_report(inp: ReportInputs) -> str:
    """The report as Markdown text (see the module notes)."""
    d = inp.design
    parts = [[f"# Stability report: design `{d.name}`", "",
              f"Design fingerprint: `{design_fingerprint(d)}` (method {d.tuning}; the same in "
              "`vdva design`'s output, the C header and every `metrics.json` of this design).", "",
              "Virtual dynamic vibration absorbers in a feedback-linearising quadrotor controller "
              "(Beltran-Carbajal et al., *Mathematics* 10(2):235, 2022); equation numbers are the paper's.",
              "", "## Verdict", "", *_verdict(inp)],
             _design_section(inp), _proofs_section(inp), _poles_section(inp), _figures_section(inp),
             _simulation_section(inp), inp.plant_comparison or [], _robust_section(inp),
             inp.baseline_comparison or [], _errata_section(),
             code_section(inp.code)]
    text = "\n\n".join("\n".join(p).strip() for p in parts if p)
    return "\n".join(line.rstrip() for line in text.split("\n")) + "\n"


def _robust_section(inp: ReportInputs) -> list[str]:
    """The Monte Carlo study: its table (plant, scenario, distributions stated) and figure."""
    if inp.robust is None:
        return []
    return [*inp.robust.lines, "", _image("Monte Carlo: attenuation and RMS error of every "
                                          "bounded run", inp.robust.figure)]


def _ceiling_lines(chk) -> list[str]:
    """What the ceiling column rests on, per number of absorbers present."""
    counts = {a: len(chk.axes[a].omegas) for a in AXES}
    out = ["Ceiling: the largest slowest decay rate any gains reach with the absorber frequencies "
           "fixed. One absorber: Ω, reached by the quadruple pole at −Ω (proved by SymPy on the axis' "
           "own polynomial)."]
    two = [a for a in AXES if counts[a] == 2]
    if two:
        out[0] += (" Two absorbers at Ω1 < Ω2: √3(Ω2 − Ω1)/2 for Ω2/Ω1 ≤ 3 (a triple pole pair), else "
                   "the root of H(α) = 2π (Hermite–Biehler phase counting; attained up to Ω2/Ω1 = 2 + √5, "
                   "a supremum beyond) — proved step by step with SymPy:")
        for a in two:
            c = chk.axes[a]
            w1, w2 = sorted(c.omegas)
            out.append(f"- {_NAME[a]}: Ω = {_g(w1)}, {_g(w2)} rad/s → ceiling {_g(c.ceiling, 6)} 1/s "
                       f"({'proved' if c.ceiling_proved else 'computed'}); the design decays at "
                       f"{_g(c.decay_rate, 6)} 1/s ({_g(100 * c.decay_rate / c.ceiling, 4)} % of it).")
        out.insert(1, "")
        out += ["", "<details><summary>The N = 2 ceiling, step by step</summary>", "",
                prove_two_absorber_ceiling().to_markdown().replace("### ", "#### "), "</details>"]
    if any(n >= 3 for n in counts.values()):
        out.append("")
        out.append("Three or more absorbers: no ceiling is proved; the tuner searches globally.")
    return out
