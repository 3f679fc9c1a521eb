"""The identification's files: ``identify.md`` (with figures), ``identify.json``, ``identified.toml``.

:func:`write_identification` writes into a folder: the Markdown page (the log's topics with
their rates and Nyquist frequencies, the residuals, the rotor speed, the warnings, the peak
table with each peak's class, alias status and target with its reason), ``spectra.png``
(each residual's Welch spectrum, its local floor and peaks), ``spectrogram.png`` (the
spectrogram of the residual with the strongest rotor-locked peak, else the strongest peak,
the rotor orders 1–4 overlaid when the rotor speed is logged), ``identify.json`` (the same
numbers) and the CONFIG ``identified.toml``.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import tomli_w
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy import signal

from vdva_design.fileio import json_ready
from vdva_design.identify.analyse import Identification
from vdva_design.identify.spectra import welch

__all__ = ["NO_PEAK", "identification_json", "identification_markdown", "write_identification"]

#: What the page says when no residual shows a peak.
NO_PEAK = "no harmonic disturbance above the floor"


def _save(fig: Figure, path: Path) -> None:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=90)


def _spectra_figure(ident: Identification) -> Figure:
    res = ident.residuals
    height = 1.6 * max(1, len(res)) + 0.8
    fig = Figure(figsize=(8, height))
    fig.subplots_adjust(left=0.12, right=0.97, top=0.97, bottom=0.6 / height, hspace=0.35)
    for k, r in enumerate(res):
        ax = fig.add_subplot(len(res), 1, k + 1)
        spec = welch(r.value, r.rate)
        ax.semilogy(spec.f, np.sqrt(spec.psd), lw=0.8, label="√PSD")
        ax.semilogy(spec.f, np.sqrt(spec.floor), lw=0.8, ls="--", label="local floor")
        for f in ident.axis_findings(r.axis):
            ax.axvline(f.frequency, color="C3" if f.kind == "rotor-locked" else "C2", lw=0.6, alpha=0.7)
        ax.set_ylabel(f"{r.axis} [{r.unit}/√Hz]", fontsize=8)
        ax.set_xlim(0, r.rate / 2)
        ax.tick_params(labelsize=7)
    if res:
        ax.set_xlabel("frequency [Hz] (to each residual's Nyquist; green: fixed, red: rotor-locked)")
    return fig


def _spectrogram_figure(ident: Identification) -> Figure | None:
    found = [f for f in ident.findings if any(r.axis == f.signal for r in ident.residuals)]
    locked = [f for f in found if f.kind == "rotor-locked"]
    pick = max(locked or found, key=lambda f: f.snr_db).signal if found else None
    r = next((r for r in ident.residuals if r.axis == pick), ident.residuals[0] if ident.residuals else None)
    if r is None or r.t.size < 64:
        return None
    nper = min(r.t.size // 4, max(64, int(2 * r.rate)))
    f, t, s = signal.spectrogram(r.value, fs=r.rate, window="hann", nperseg=nper, noverlap=nper // 2)
    fig = Figure(figsize=(8, 4))
    fig.subplots_adjust(left=0.1, right=0.95, top=0.92, bottom=0.12)
    ax = fig.add_subplot()
    db = 10 * np.log10(np.maximum(s, 1e-30))
    mesh = ax.imshow(db, origin="lower", aspect="auto", cmap="viridis",
                     extent=(r.t[0] + t[0], r.t[0] + t[-1], f[0], f[-1]), interpolation="nearest")
    fig.colorbar(mesh, ax=ax, label=f"dB ({r.unit}²/Hz)")
    if ident.rotor is not None:
        for k in (1, 2, 3, 4):
            ax.plot(ident.rotor.t, k * ident.rotor.hz, lw=0.8, color="w", ls=":")
            ax.text(ident.rotor.t[-1], k * ident.rotor.hz[-1], f" {k}×", color="k", fontsize=7)
    ax.set_ylim(0, r.rate / 2)
    ax.set_xlim(r.t[0], r.t[-1])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(f"{r.axis} residual" + (", rotor orders 1–4 dotted" if ident.rotor is not None else ""),
                 fontsize=9)
    return fig


def _peak_row(d) -> str:
    f = d.finding
    order = "" if f.harmonic is None else f"{f.harmonic:.3g}"
    rng = "" if f.frequency_range is None else f" ({f.frequency_range[0]:.4g}–{f.frequency_range[1]:.4g})"
    cands = ", ".join(f"{c:.4g}" for c in f.candidates[:4])
    folded = f.alias in ("possible alias", "alias")
    kind = f"{f.alias} (seen as {f.kind})" if folded else f.kind
    freq = f"seen at {f.frequency:.4g}" if folded else f"{f.frequency:.4g}{rng}"
    return (f"| {f.signal} | {kind} | {freq} | {order} | {f.amplitude:.3g} {f.unit} | "
            f"{f.snr_db:.1f} | {f.confidence:.3f} | {f.alias} | {cands} | {f.group or '—'} | "
            f"{d.target}: {d.reason} |")


def identification_markdown(ident: Identification, decisions, config_name: str | None) -> str:
    """The Markdown page (see the module's docstring)."""
    log = ident.log
    used = sorted({n for r in ident.residuals for n in r.topics} | {"sensor_combined", "esc_status",
                                                                     "sensor_gyro_fft"})
    lines = [f"# Disturbances identified in {log.path}", "",
             f"Log: {log.duration:.1f} s, {len(log.topics)} topics. Vehicle scales: {ident.scales.source}.",
             "", "## What the log can show", "",
             "| topic | samples | rate [Hz] | Nyquist [Hz] | gaps | longest interval [s] |",
             "|---|---|---|---|---|---|"]
    for n in used:
        r = log.rates.get(n)
        if r is not None:
            lines.append(f"| {n} | {r.samples} | {r.rate:.4g} | {r.nyquist:.4g} | {r.gaps} "
                         f"| {r.longest_gap:.3g} |")
    lines += ["", "A vibration above a topic's Nyquist frequency appears, if at all, folded below it.", ""]
    lines += ["## Residuals (disturbance estimates)", "",
              "| axis | unit | grid rate [Hz] | Nyquist [Hz] | topics | model |", "|---|---|---|---|---|---|"]
    for r in ident.residuals:
        lines.append(f"| {r.axis} | {r.unit} | {r.rate:.4g} | {r.rate / 2:.4g} | {', '.join(r.topics)} "
                     f"| {r.model} |")
    lines += ["", f"Rotor speed: {ident.rotor.source}." if ident.rotor else "Rotor speed: not logged.", ""]
    lines += ["## Warnings", ""] + ([f"- **{n}**: {t}" for n, t in ident.warnings] or ["- none"]) + [""]
    if ident.notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in ident.notes] + [""]
    lines += ["## Peaks", ""]
    res_axes = {r.axis for r in ident.residuals}
    if not any(d.finding.signal in res_axes for d in decisions):
        lines += [f"Residuals: {NO_PEAK}.", ""]
    if decisions:
        lines += ["| signal | class | f [Hz] (range) | order | amplitude | over floor [dB] | confidence "
                  "| alias | may come from [Hz] | harmonic group | target |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        lines += [_peak_row(d) for d in decisions]
        lines.append("")
    lines += ["## Figures", "", "![spectra](spectra.png)", "", "![spectrogram](spectrogram.png)", ""]
    absorbers = [d for d in decisions if d.target == "absorber"]
    lines += ["## The CONFIG", ""]
    if config_name:
        listed = ", ".join(f"{d.finding.signal} {d.finding.frequency:.4g} Hz" for d in absorbers) or "none"
        lines.append(f"`{config_name}`: {len(absorbers)} absorber(s) ({listed}); check it with "
                     "`vdva design` and fly it with `vdva build`.")
    else:
        lines.append("Not written.")
    return "\n".join(lines) + "\n"


def identification_json(ident: Identification, decisions, config_name: str | None) -> dict:
    """The numbers of the page as a JSON-ready mapping."""
    return json_ready({
        "log": ident.log.path, "duration_s": ident.log.duration, "scales": asdict(ident.scales),
        "topics": {n: asdict(r) for n, r in ident.log.rates.items()},
        "rotor_speed": None if ident.rotor is None else {
            "source": ident.rotor.source, "median_hz": float(np.median(ident.rotor.hz)),
            "p1_hz": float(np.percentile(ident.rotor.hz, 1)),
            "p99_hz": float(np.percentile(ident.rotor.hz, 99))},
        "residuals": [{"axis": r.axis, "unit": r.unit, "rate_hz": r.rate, "nyquist_hz": r.rate / 2,
                       "topics": r.topics, "model": r.model, "effectiveness": r.effectiveness}
                      for r in ident.residuals],
        "warnings": [{"name": n, "text": t} for n, t in ident.warnings],
        "notes": ident.notes,
        "peaks": [{**asdict(d.finding), "target": d.target, "reason": d.reason} for d in decisions],
        "config": config_name,
    })


def write_identification(folder: Path, ident: Identification, decisions, config: dict | None) -> list[Path]:
    """Write the page, the figures, the JSON and (when given) the CONFIG into ``folder``."""
    folder = Path(folder)
    name = "identified.toml" if config is not None else None
    paths = []
    if config is not None:
        (folder / name).write_text(tomli_w.dumps(config), encoding="utf-8")
        paths.append(folder / name)
    fig = _spectra_figure(ident)
    _save(fig, folder / "spectra.png")
    spec = _spectrogram_figure(ident)
    if spec is not None:
        _save(spec, folder / "spectrogram.png")
    (folder / "identify.md").write_text(identification_markdown(ident, decisions, name), encoding="utf-8")
    text = json.dumps(identification_json(ident, decisions, name), indent=1, ensure_ascii=False)
    (folder / "identify.json").write_text(text + "\n", encoding="utf-8")
    return [*paths, folder / "spectra.png", folder / "identify.md", folder / "identify.json"]
