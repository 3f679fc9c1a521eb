"""A Monte Carlo study's summary: per-axis fractions and percentiles, ``robust.json``, ``.md``, ``.png``.

Per axis: the fraction of runs bounded (:mod:`vdva_design.pipeline.robust_study`), and the 5th,
50th and 95th percentiles of the RMS error and of the attenuation over the *bounded* runs
that define them (a diverged run has neither). Percentiles are
:func:`numpy.percentile` with ``method="linear"`` (Hyndman & Fan type 7, NumPy's default),
over the values in run order.

``robust.json``
---------------
Keys sorted, floats rounded to 10 significant digits (no last-bit noise), no time stamp,
path or host: the same study writes the same bytes whatever the batching or the scheduler.

================================ ======================================================
``schema``                       ``"vdva-robust/1"``
``design``                       ``{"name", "fingerprint"}`` of the design flown
``scenario``                     the scenario's name; ``duration_s``, ``window_s`` [t0, t1], s
``spec``                         the study: runs, seed, mode, plant, bounds (m, rad),
                                 ``attenuation_baseline`` and the distributions
``percentile_method``            ``"linear"``
``bounded_fraction``             fraction of runs bounded on every axis
``axes.<a>.unit``                ``"m"`` or ``"rad"``
``axes.<a>.fraction_bounded``    fraction of runs bounded on the axis
``axes.<a>.rms``                 ``{"p5", "p50", "p95"}`` of the window RMS error, ``unit``
``axes.<a>.attenuation_db``      ``{"p5", "p50", "p95"}``, dB (null: no disturbance)
``axes.<a>.disturbance_rad_s``   the nominal frequencies acting on the axis, rad/s
``targets.<a>``                  a disturbed axis against ``spec.attenuation_target_db``:
                                 ``p5_db``, ``target_db``, ``met``, ``runs``, ``below`` and
                                 ``driver`` (null when met; else the drawn parameter of
                                 strongest rank correlation, ``robust_drivers.Driver``)
``divergence_driver``            the same for the runs not bounded (null: too few)
``runs``                         one entry per run, by index: ``index``, ``parameters``
                                 (as drawn), ``error``/``time_s`` (null unless it
                                 diverged), ``baseline_error``, ``axes.<a>`` {``bounded``,
                                 ``peak``, ``rms``, ``attenuation_db``}
================================ ======================================================
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vdva_design.design import AXES, POSITION_AXES
from vdva_design.pipeline.robust_drivers import AxisVerdict, axis_verdicts, divergence_driver
from vdva_design.pipeline.robust_study import RunRecord, StudyContext

__all__ = ["PERCENTILES", "AxisSummary", "RobustResult", "robust_figure", "robust_json",
           "robust_json_text", "robust_markdown", "save_robust_figure", "summarize", "write_robust"]

#: The percentiles reported, %.
PERCENTILES = (5, 50, 95)

_DIGITS = 10
#: The axes as the paper names them, for the figure.
_SYMBOL = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}


@dataclass(frozen=True)
class AxisSummary:
    """One axis over the study: fraction bounded; percentiles (p5, p50, p95) or None."""

    unit: str
    fraction_bounded: float
    rms: tuple[float, float, float] | None
    attenuation_db: tuple[float, float, float] | None
    disturbance_rad_s: tuple[float, ...]


@dataclass(frozen=True)
class RobustResult:
    """A finished study: its context, every run (by index), the per-axis summary and the
    nominal run (nothing drawn; None when it was not flown)."""

    context: StudyContext
    fingerprint: str
    records: list[RunRecord]
    axes: dict[str, AxisSummary]
    nominal: RunRecord | None = None
    attributions: dict = field(default_factory=dict)

    @property
    def bounded_fraction(self) -> float:
        """Fraction of the runs bounded on every axis."""
        return sum(r.bounded for r in self.records) / len(self.records)

    def verdicts(self) -> list[AxisVerdict]:
        """Each disturbed axis's 5th percentile against the study's attenuation target, with
        the drawn parameter that drives it when below
        (:func:`vdva_design.pipeline.robust_drivers.axis_verdicts`)."""
        p5 = self.p5()
        return axis_verdicts(self.context, self.records, p5, self.nominal, self.attributions)

    def p5(self) -> dict[str, float | None]:
        """Axis → the 5th percentile of its attenuation, dB (None: undefined)."""
        return {a: None if s.attenuation_db is None else s.attenuation_db[0]
                for a, s in self.axes.items()}

    def target_lines(self) -> list[str]:
        """Markdown bullets: each disturbed axis against the target, then the runs that were
        not bounded and what goes with them."""
        lines = [v.line() for v in self.verdicts()]
        lost = sum(not r.bounded for r in self.records)
        if lost:
            head = f"- Not bounded on every axis: {lost} of {len(self.records)} runs"
            driver = divergence_driver(self.context, self.records)
            lines.append(head + ("; no drawn parameter separates them from the rest."
                                 if driver is None else
                                 ". They go with " + driver.describe("the runs not bounded")
                                 + "."))
        return lines


def _percentiles(values: list[float]) -> tuple[float, float, float] | None:
    if not values:
        return None
    p = np.percentile(np.asarray(values, dtype=float), PERCENTILES, method="linear")
    return tuple(float(v) for v in p)


def summarize(context: StudyContext, records: list[RunRecord], fingerprint: str,
              nominal: RunRecord | None = None) -> RobustResult:
    """Aggregate the records (ordered by index) per axis; ``nominal`` is the run with nothing
    drawn (:func:`vdva_design.pipeline.robust_study.run_nominal`), kept for the verdicts."""
    records = sorted(records, key=lambda r: r.index)
    axes = {}
    for a in AXES:
        runs = [r.axes[a] for r in records]
        ok = [x for x in runs if x.bounded]
        axes[a] = AxisSummary(
            unit="m" if a in POSITION_AXES else "rad",
            fraction_bounded=len(ok) / len(runs),
            rms=_percentiles([x.rms for x in ok if x.rms is not None]),
            attenuation_db=_percentiles([x.attenuation_db for x in ok
                                         if x.attenuation_db is not None]),
            disturbance_rad_s=tuple(sorted({float(d.omega) for d in context.scenario.disturbances
                                            if d.axis == a})))
    return RobustResult(context=context, fingerprint=fingerprint, records=records, axes=axes,
                        nominal=nominal)


def _round(obj):
    if isinstance(obj, float):
        if not math.isfinite(obj):
            return None
        return float(f"{obj:.{_DIGITS}g}")
    if isinstance(obj, dict):
        return {str(k): _round(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_round(v) for v in obj]
    return obj


def _pct(p):
    return None if p is None else dict(zip(("p5", "p50", "p95"), p, strict=True))


def robust_json(result: RobustResult) -> dict:
    """The ``robust.json`` object (schema in the module notes)."""
    ctx = result.context
    axes = {a: {"unit": s.unit, "fraction_bounded": s.fraction_bounded, "rms": _pct(s.rms),
                "attenuation_db": _pct(s.attenuation_db),
                "disturbance_rad_s": list(s.disturbance_rad_s)} for a, s in result.axes.items()}
    driver = divergence_driver(ctx, result.records)
    runs = [{"index": r.index, "parameters": r.parameters, "error": r.error, "time_s": r.time_s,
             "baseline_error": r.baseline_error,
             "axes": {a: {"bounded": x.bounded, "peak": x.peak, "rms": x.rms,
                          "attenuation_db": x.attenuation_db} for a, x in r.axes.items()}}
            for r in result.records]
    return _round({"schema": "vdva-robust/1",
                   "design": {"name": ctx.design.name, "fingerprint": result.fingerprint},
                   "scenario": ctx.scenario.name, "duration_s": ctx.scenario.duration,
                   "window_s": list(ctx.scenario.window()), "spec": ctx.spec.to_dict(),
                   "percentile_method": "linear", "bounded_fraction": result.bounded_fraction,
                   "axes": axes, "runs": runs,
                   "targets": {v.axis: v.to_dict() for v in result.verdicts()},
                   "divergence_driver": None if driver is None else driver.to_dict()})


def robust_json_text(result: RobustResult) -> str:
    """``robust.json`` as text: sorted keys, 2-space indent, a final newline."""
    return json.dumps(robust_json(result), indent=2, sort_keys=True, allow_nan=False) + "\n"


def _fmt(p, scale=1.0, spec=".3g"):
    return "—" if p is None else " / ".join(format(v * scale, spec) for v in p)


def robust_markdown(result: RobustResult) -> str:
    """The per-axis table as Markdown (RMS in mm or mrad, attenuation in dB)."""
    ctx, spec = result.context, result.context.spec
    dists = ", ".join(f"{k} {d.dist} " + ", ".join(f"{kk} = {v:g}" for kk, v in d.to_dict().items()
                                                  if kk != "dist")
                      for k, d in spec.distributions.items()) or "none"
    lines = [f"# Monte Carlo robustness: {ctx.scenario.name}", "",
             f"Design `{ctx.design.name}` (fingerprint `{result.fingerprint}`), {spec.runs} runs, "
             f"seed {spec.seed}, mode {spec.mode}, plant {spec.plant}, "
             f"{ctx.scenario.duration:g} s, metrics window "
             f"[{ctx.scenario.window()[0]:g}, {ctx.scenario.window()[1]:g}] s.", "",
             f"Distributions: {dists}.", "",
             f"Bounded: a completed run with max |e| ≤ {spec.bound_position:g} m (x, y, z) and "
             f"≤ {spec.bound_angle:g} rad (φ, θ, ψ). Attenuation against the "
             + ("design's absorbers-off linear loop driven by the run's disturbance"
                if spec.attenuation == "linear" else "same run with every absorber removed")
             + ", at the run's true disturbance frequency, where the disturbance acts over "
             "the whole metrics window (else —). Percentiles (5 / 50 / 95, "
             "numpy `linear`) over the bounded runs.", "",
             f"Bounded on every axis: {result.bounded_fraction:.1%} of the runs.", "",
             "| axis | Ω (rad/s) | bounded | RMS error p5 / p50 / p95 | attenuation (dB) "
             "p5 / p50 / p95 |",
             "|---|---|---|---|---|"]
    for a, s in result.axes.items():
        unit = "mm" if s.unit == "m" else "mrad"
        omegas = ", ".join(f"{w:g}" for w in s.disturbance_rad_s) or "—"
        lines.append(f"| {a} | {omegas} | {s.fraction_bounded:.1%} | "
                     f"{_fmt(s.rms, 1e3)} {unit} | {_fmt(s.attenuation_db, spec='.1f')} |")
    targets = result.target_lines()
    if targets:
        lines += ["", f"Against the {spec.attenuation_target:g} dB target (the attenuation's 5th "
                  "percentile; below it, the drawn parameter whose rank correlation with the "
                  "axis's attenuation is strongest, |ε| the size of a relative error ε, "
                  "Ω errors " + ("one per nominal frequency" if spec.omega_error != "common"
                                 else "shared by every frequency, one rotor speed") + "):", "",
                  *targets]
    return "\n".join(lines) + "\n"


def robust_figure(result: RobustResult) -> Figure:
    """Per axis: attenuation and RMS error of every bounded run, with the 5/50/95 % marks."""
    fig = Figure(figsize=(10.0, 4.5), layout="constrained")
    ax_att, ax_rms = fig.subplots(1, 2)
    for i, a in enumerate(AXES):
        s = result.axes[a]
        ok = [r.axes[a] for r in result.records if r.axes[a].bounded]
        att = [x.attenuation_db for x in ok if x.attenuation_db is not None]
        rms = [x.rms for x in ok if x.rms is not None and x.rms > 0]
        jitter = i + 0.25 * (np.arange(len(att)) % 7 - 3) / 3
        ax_att.plot(jitter, att, ".", ms=2, alpha=0.4, color="tab:blue")
        jitter = i + 0.25 * (np.arange(len(rms)) % 7 - 3) / 3
        ax_rms.plot(jitter, rms, ".", ms=2, alpha=0.4, color="tab:green")
        for ax, p in ((ax_att, s.attenuation_db), (ax_rms, s.rms)):
            if p is not None:
                ax.plot([i - 0.35, i + 0.35], [p[1]] * 2, color="k", lw=1.5)
                ax.vlines(i, p[0], p[2], color="k", lw=1.0)
    labels = [f"{_SYMBOL[a]}\n{result.axes[a].fraction_bounded:.0%}" for a in AXES]
    for ax in (ax_att, ax_rms):
        ax.set_xticks(range(len(AXES)), labels)
        ax.set_xlabel("axis (fraction bounded)")
        ax.grid(True, alpha=0.3)
    ax_att.set_ylabel("attenuation at the disturbance frequency (dB)")
    ax_att.set_title("Attenuation against the absorbers removed "
                     f"({result.context.spec.attenuation} baseline)", fontsize=11)
    if any(r.axes[a].bounded and (r.axes[a].rms or 0.0) > 0 for r in result.records for a in AXES):
        ax_rms.set_yscale("log")                 # (no positive value: no bounded run to show)
    ax_rms.set_ylabel("RMS error (m on x, y, z; rad on φ, θ, ψ)")
    ax_rms.set_title("RMS tracking error in the metrics window", fontsize=11)
    ctx = result.context
    fig.suptitle(f"Monte Carlo on {ctx.scenario.name}: {ctx.spec.runs} runs, seed {ctx.spec.seed}, "
                 f"plant {ctx.spec.plant}; a dot per bounded run, median bar, 5–95 % line")
    return fig


def write_robust(result: RobustResult, folder: str | Path, *, figure: bool = True) -> list[Path]:
    """Write ``robust.json``, ``robust.md`` and (``figure``) ``robust.png`` into ``folder``.

    The caller makes it atomic (:func:`vdva_design.fileio.atomic_dir`). Returns the paths.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / "robust.json", folder / "robust.md"]
    paths[0].write_text(robust_json_text(result), encoding="utf-8", newline="\n")
    paths[1].write_text(robust_markdown(result), encoding="utf-8", newline="\n")
    if figure:
        paths.append(save_robust_figure(result, folder / "robust.png"))
    return paths


def save_robust_figure(result: RobustResult, path: str | Path) -> Path:
    """Write :func:`robust_figure` as a PNG (100 dpi, no metadata) to ``path``; return it."""
    path = Path(path)
    FigureCanvasAgg(robust_figure(result)).print_figure(path, dpi=100, metadata={"Software": None})
    return path
