"""The simulated comparison as Markdown and JSON, and the acceptance of issue 14 with its reasons.

:func:`simulated_lines` renders a :class:`~vdva_design.pipeline.simulated_comparison.
SimulatedComparison` (per plant: the error amplitude at each axis's Ω and its ratio to vdva's;
RMS errors, peak inputs and settling), :func:`acceptance_lines` states where vdva's error at Ω
is at least :data:`MARGIN_DB` below PID's and PID + notch's, and where and why not, from the
numbers: a controller that diverged (with its linear stability), vdva's own slowest pole
against the time the disturbance has acted when the window opens (a transient not yet
decayed), and a disturbance beyond the rotors' authority
(:func:`~vdva_design.pipeline.simulated_comparison.yaw_authority`).
:func:`simulated_json` is the same in SI units for ``compare.json``. :func:`cite_scenario`
names a scenario as the report cites it: the name a user runs (``vdva simulate --scenario``),
and in words what a variant of it flown here changes (the yaw torque scaled within the rotors'
authority, the window moved later).
"""

from __future__ import annotations

import math

from vdva_design.analysis.authority import yaw_authority
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import AXES, POSITION_AXES
from vdva_design.fileio import json_number
from vdva_design.pipeline.simulated_comparison import SimulatedComparison, SimulatedRun
from vdva_design.report.code_section import round2
from vdva_design.scenarios.scenario import Scenario

__all__ = ["MARGIN_DB", "TIE_DB", "acceptance_lines", "cite_scenario", "simulated_json", "simulated_lines",
           "standing_lines"]

#: Flown amplitudes within this many dB of vdva's are a tie.
TIE_DB = 1.0

#: vdva's error at Ω this far below PID's and PID + notch's makes a win, dB (the thresholds table).
MARGIN_DB = THRESHOLDS.comparison_margin_db
_NAME = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}
_KIND = {"x": "force f_x", "y": "force f_y", "z": "force f_z", "phi": "roll torque",
         "theta": "pitch torque", "psi": "yaw torque"}


def _n(x, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{digits}g}".replace("-", "−")


def _unit(axis: str) -> str:
    return "m" if axis in POSITION_AXES else "rad"


def _variant_words(scenario: Scenario, base: Scenario) -> list[str]:
    """What ``scenario`` changes of ``base`` (the same name), in words, from the numbers."""
    scaled = []
    for a in AXES:
        amp = [abs(d.amplitude) for d in scenario.disturbances if d.axis == a]
        if amp and amp != [abs(d.amplitude) for d in base.disturbances if d.axis == a]:
            scaled.append(f"{_KIND[a]} disturbance scaled to {_n(max(amp))} "
                          f"{'N' if a in POSITION_AXES else 'N·m'}")
    words = ["with the " + " and the ".join(scaled)] if scaled else []
    if scenario.duration != base.duration:
        words.append(f"run {_n(scenario.duration - base.duration)} s longer")
    if scenario.window() != base.window():
        w0, w1 = scenario.window()
        words.append(f"metrics window {_n(w0, 4)}–{_n(w1, 4)} s")
    return words


def cite_scenario(scenario: Scenario, base: Scenario | None = None) -> str:
    """``scenario`` as the report cites it: its name in backticks (a scenario ``vdva simulate
    --scenario`` runs), then, when ``base`` is given and ``scenario`` is a variant of it
    (:func:`~vdva_design.pipeline.simulated_comparison.within_yaw_authority`,
    :func:`~vdva_design.pipeline.simulated_comparison.late_window`: the same name), what it
    changes in words: each axis's disturbance amplitude scaled, the duration, the window.

    Examples
    --------
    >>> from vdva_design.design import paper_design
    >>> from vdva_design.pipeline.simulated_comparison import within_yaw_authority
    >>> from vdva_design.scenarios.parse import get_scenario
    >>> s = get_scenario("paper-1-disturbed")
    >>> cite_scenario(within_yaw_authority(paper_design(), s), s)
    '`paper-1-disturbed` with the yaw torque disturbance scaled to 0.0513 N·m'
    """
    words = [] if base is None else _variant_words(scenario, base)
    return f"`{scenario.name}`" + (" " + ", ".join(words) if words else "")


def _status(c: SimulatedComparison, r: SimulatedRun) -> str:
    text = "completed" if r.completed else f"diverged at {_n(r.stop_time, 4)} s"
    if r.completed and r.saturated > 0:
        text += f", limits active on {_n(100 * r.saturated, 2)} % of the window's steps"
    notes = []
    bad = [_NAME[a] for a in AXES if c.linear_stable.get((r.controller, a)) is False]
    if bad:
        notes.append(f"linear loop unstable on {', '.join(bad)}")
    rho = {a: c.sampled_radius[(r.controller, a)] for a in AXES
           if c.sampled_radius.get((r.controller, a), 0.0) >= 1.0}
    if rho:
        notes.append("sampled loop unstable on " + ", ".join(f"{_NAME[a]} (ρ = {v:.6f})"
                                                          for a, v in rho.items()))
    return text + (f" ({'; '.join(notes)})" if notes else "")


def simulated_lines(c: SimulatedComparison) -> list[str]:
    """Markdown: per plant, the amplitude table and the RMS / peak input / settling table."""
    s = c.scenario
    axes = [a for a in AXES if c.omega(a) is not None]
    lines = [f"Scenario `{s.name}`: {s.description}. Mode sampled at {c.design.controller.rate:g} Hz "
             f"(every controller's discrete step, zero-order hold); window {_n(s.window()[0], 4)}–"
             f"{_n(s.window()[1], 4)} s. Cells: error amplitude at the axis's disturbance frequency Ω "
             "and, in brackets, 20 log10(A / A_vdva) (dB; > 0: vdva's error is smaller).", ""]
    for plant in c.plants:
        lines += [f"Plant `{plant}`:", "",
                  "| controller | run | " + " | ".join(f"{_NAME[a]} at {_n(c.omega(a))} rad/s ({_unit(a)})"
                                                   for a in axes) + " |",
                  "|---|---|" + "---|" * len(axes)]
        for name in c.controllers:
            r = c.run(name, plant)
            cells = []
            for a in axes:
                amp, db = r.amplitude(a), None if name == "vdva" else c.against_vdva_db(name, plant, a)
                cells.append("—" if amp is None else _n(amp) + ("" if db is None else f" ({_n(db)} dB)"))
            lines.append(f"| {name} | {_status(c, r)} | " + " | ".join(cells) + " |")
        if not any(c.run(name, plant).completed for name in c.controllers):
            lines += ["", "No run completes on this plant.", ""]
            continue
        lines += ["", "| controller | RMS error x, y, z (m) | RMS error φ, θ, ψ (rad) | peak u (N) | "
                  "peak τ_φ, τ_θ, τ_ψ (N·m) | settling after the steps (s) |", "|---|---|---|---|---|---|"]
        for name in c.controllers:
            r = c.run(name, plant)
            if r.metrics is None:
                lines.append(f"| {name} | — | — | — | — | — |")
                continue
            m = r.metrics
            rms = [", ".join(_n(m.axes[a].rms) for a in group)
                   for group in (("x", "y", "z"), ("phi", "theta", "psi"))]
            settle = ", ".join(f"{_NAME[a]} {_n(t)}" for a, t in r.settling.items()) or "—"
            lines.append(f"| {name} | {rms[0]} | {rms[1]} | {_n(m.peak_inputs['u'])} | "
                         f"{', '.join(_n(m.peak_inputs[k]) for k in ('tau_phi', 'tau_theta', 'tau_psi'))} "
                         f"| {settle} |")
        lines.append("")
    lines.append("Settling: the time after a Bézier step of the references ends until |e| stays within "
                 "2 % of the step, before the axis's next segment or disturbance (∞: not within it).")
    if c.operations:
        names = ", ".join(c.operations)
        lines += ["", "| cost of one step | " + names + " |", "|---|---|",
                  "| CasADi SX operations of the guarded step, numbers folded in | "
                  + ", ".join(str(v) for v in c.operations.values()) + " |"]
        if c.instructions:
            lines.append("| host instructions per step of the law as C (CasADi, numbers compiled in, "
                         "gcc -O2, callgrind, libm included; the frame and guards, the same for every "
                         "controller, are vdva's and not counted apart) | "
                         + ", ".join(f"{round2(v):,}" for v in c.instructions.values()) + " |")
    return lines


def acceptance_lines(c: SimulatedComparison, against=("pid", "pid-notch"), *,
                     late: SimulatedComparison | None = None) -> list[str]:
    """Where vdva's error at Ω is ≥ :data:`MARGIN_DB` below each of ``against``'s, and why not.

    ``late``: the same controllers with the window moved later
    (:func:`~vdva_design.pipeline.simulated_comparison.late_window`); its margins are given for
    the axes that fall short, on the plants it flew.
    """
    out = []
    t0 = c.scenario.window()[0]
    for plant in c.plants:
        vdva = c.run("vdva", plant)
        if not vdva.completed:
            out.append(f"- `{plant}`: vdva itself diverges at {_n(vdva.stop_time, 4)} s "
                       f"({vdva.error}).{_authority_reason(c)} No comparison at Ω on this plant.")
            continue
        for name in against:
            if name not in c.controllers:
                continue
            r = c.run(name, plant)
            if not r.completed:
                out.append(f"- `{plant}`, {name}: {_status(c, r)}; vdva completes, so its margin "
                           "over it is unbounded.")
                continue
            margins = {a: c.against_vdva_db(name, plant, a) for a in AXES if c.omega(a) is not None}
            ok = [a for a, db in margins.items() if db is not None and db >= MARGIN_DB]
            text = f"- `{plant}`, {name}: ≥ {_n(MARGIN_DB)} dB on " + (
                ", ".join(f"{_NAME[a]} ({_n(margins[a])} dB)" for a in ok) or "no axis")
            short = [a for a in margins if a not in ok]
            if short:
                text += "; not on " + "; ".join(
                    f"{_NAME[a]} ({_n(margins[a])} dB{_transient_reason(c, a, t0, margins[a])})"
                    for a in short)
            if short and late is not None and plant in late.plants and name in late.controllers:
                w0, w1 = late.scenario.window()
                text += (f". With the window at {_n(w0, 4)}–{_n(w1, 4)} s (the same run "
                         f"{_n(late.scenario.duration - c.scenario.duration)} s longer): "
                         + ", ".join(_late_text(c, late, name, plant, a) for a in short))
            if any(c.linear_stable.get((name, a)) is False or c.sampled_radius.get((name, a), 0) >= 1
                   for a in AXES):
                text += (f". Its loop is unstable ({_status(c, r)}): it completes only in a limit "
                         "cycle that the limits hold")
            out.append(text + ".")
    return out


def standing_lines(c: SimulatedComparison) -> list[str]:
    """Where vdva's flown error at each axis's Ω is smaller than every baseline's (by more
    than :data:`TIE_DB`: wins), within it (ties) or larger (loses), per plant, from
    :meth:`~vdva_design.pipeline.simulated_comparison.SimulatedComparison.against_vdva_db`;
    a baseline that diverged is a win, one vdva diverges beside is not judged."""
    out = []
    for plant in c.plants:
        if not c.run("vdva", plant).completed:
            continue
        groups: dict = {"wins": [], "ties": [], "loses": []}
        for name in c.controllers:
            if name in ("vdva", "vdva-pd"):
                continue
            r = c.run(name, plant)
            for a in AXES:
                if c.omega(a) is None:
                    continue
                db = c.against_vdva_db(name, plant, a) if r.completed else math.inf
                if db is None:
                    continue
                word = "ties" if abs(db) <= TIE_DB else ("wins" if db > 0 else "loses")
                groups[word].append(f"{name} on {_NAME[a]} ({_n(db)} dB)")
        words = [f"{k} {'against' if k == 'wins' else 'with' if k == 'ties' else 'to'} "
                 + ", ".join(v) for k, v in groups.items() if v]
        out.append(f"- `{plant}`: vdva " + "; ".join(words) + ".")
    return out


def _transient_reason(c: SimulatedComparison, axis: str, t0: float, margin) -> str:
    """Why vdva's error at Ω is not smaller: its slowest pole against the time since the start,
    and when (extrapolated at that pole) the margin would reach :data:`MARGIN_DB`."""
    sigma = c.slowest_pole.get(axis)
    starts = [d.start for d in c.scenario.disturbances if d.axis == axis]
    if any(d.frequency is not None for d in c.scenario.disturbances if d.axis == axis):
        return (": the disturbance's frequency moves away from the absorber's Ω (a fixed "
                "absorber rejects at Ω only), and the amplitude here is at the nominal Ω, "
                "not at the instantaneous frequency (metrics.json's `moving` entry of `vdva "
                "simulate` gives that)")
    if sigma is None or not starts or sigma >= 0:
        return ""
    since = t0 - min(starts)
    text = (f": vdva's linear |E/F(jΩ)| is 0, but its slowest pole is {_n(sigma)} 1/s (time "
            f"constant {_n(-1.0 / sigma)} s) and the window opens {_n(since)} s after the "
            f"disturbance starts, when e^(σt) = {_n(math.exp(sigma * since))} of the absorber's "
            "transient remains")
    if margin is not None:
        more = (MARGIN_DB - margin) / 20.0 * math.log(10.0) / -sigma
        text += f"; decaying at σ, it would be {_n(MARGIN_DB)} dB below {_n(since + more)} s after the start"
    return text


def _late_text(c: SimulatedComparison, late: SimulatedComparison, name: str, plant: str,
               axis: str) -> str:
    """The margin in the later window, and vdva's own decay between the windows against e^(σ Δt)."""
    text = f"{_NAME[axis]} {_n(late.against_vdva_db(name, plant, axis))} dB"
    a0, a1 = c.run("vdva", plant).amplitude(axis), late.run("vdva", plant).amplitude(axis)
    sigma = c.slowest_pole.get(axis)
    if a0 and a1 and sigma is not None:
        shift = late.scenario.window()[0] - c.scenario.window()[0]
        text += (f" (vdva's amplitude × {_n(a1 / a0)} between the windows; e^(σ·{_n(shift)} s) = "
                 f"{_n(math.exp(sigma * shift))})")
    return text


def _authority_reason(c: SimulatedComparison) -> str:
    need = max((abs(d.amplitude) for d in c.scenario.disturbances if d.axis == "psi"), default=0.0)
    have = yaw_authority(c.design)
    if need <= have:
        return ""
    return (f" The scenario's yaw torque disturbance, {_n(need)} N·m, is {_n(need / have)} times the "
            f"rotors' yaw authority at hover thrust (drag ratio × m g = {_n(have)} N·m with every rotor "
            "force ≥ 0): no controller can hold the yaw on a plant whose rotors cannot push back, and "
            "every run on this plant stops soon after that disturbance starts.")


def simulated_json(c: SimulatedComparison) -> dict:
    """The comparison in SI units: per run its status, metrics (``Metrics.to_dict``), settling
    (s; null: not settled) and attenuation against vdva at each axis's Ω (dB)."""
    rows = []
    for r in c.runs:
        rows.append({"controller": r.controller, "plant": r.plant, "completed": r.completed,
                     "error": r.error or None, "stop_time_s": r.stop_time,
                     "metrics": None if r.metrics is None else r.metrics.to_dict(),
                     "settling_s": {a: json_number(t) for a, t in r.settling.items()},
                     "against_vdva_db": {a: c.against_vdva_db(r.controller, r.plant, a)
                                         for a in AXES if c.omega(a) is not None}})
    return {"scenario": c.scenario.name, "description": c.scenario.description,
            "mode": "sampled", "rate_hz": c.design.controller.rate,
            "window_s": list(c.scenario.window()), "plants": c.plants,
            "linear_stable": {f"{k[0]}/{k[1]}": v for k, v in sorted(c.linear_stable.items())},
            "vdva_slowest_pole_1_s": c.slowest_pole, "step_sx_operations": c.operations,
            "law_c_instructions": c.instructions,
            "runs": rows}
