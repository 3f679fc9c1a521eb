"""``vdva identify LOG [CONFIG]``: a flight log's disturbances, and a CONFIG that rejects them.

Reads a PX4 ULog (:func:`vdva_design.identify.analyse.identify`), decides each peak's target
(:func:`vdva_design.identify.design_out.decide`) and writes into ``--out`` (default
``vdva-out/identify/<log name>``) ``identify.md`` with ``spectra.png`` and
``spectrogram.png``, ``identify.json`` and ``identified.toml``, the CONFIG with the absorbers
(:func:`vdva_design.identify.design_out.identified_config`; over CONFIG, else the paper's
design). Exit 0: the log was read without a warning; 1: a warning was named (short log, gaps,
unsynchronised topics, clipping, a possible alias, no rotor speed, no setpoints: the output
is written and says what it could not show); 2: bad input (nothing written).
"""

from __future__ import annotations

import re
from pathlib import Path, PurePosixPath

import click

from vdva_design.cli._common import OUT_ROOT, config_argument, fail_on_config_error, out_option
from vdva_design.config import resolve_design
from vdva_design.fileio import atomic_dir
from vdva_design.identify.analyse import identify
from vdva_design.identify.design_out import decide, identified_config
from vdva_design.identify.page import NO_PEAK, write_identification

__all__ = ["command"]


def _target(decision) -> str:
    """Where a peak goes, as the console line ends: no absorber says why in a few words (the
    whole reason is in identify.md)."""
    if decision.target != "none":
        return decision.target
    return f"none ({re.split(r' [(]|: ', decision.reason, maxsplit=1)[0]})"


@click.command("identify")
@click.argument("log", metavar="LOG", type=click.Path(dir_okay=False))
@config_argument
@out_option(f"Output folder [default: {OUT_ROOT}/identify/<LOG's name>].")
@fail_on_config_error
def command(log, config, out):
    """Identify the disturbances of a PX4 flight log (ULog) and write a CONFIG that rejects them.

    Per axis, the force and torque residuals of the vehicle model (the logged rates,
    velocities, attitude and setpoints; m, J and the setpoint scales from the log's VDVA_*
    parameters, else CONFIG, else fitted), their Welch spectra and peaks (frequency,
    amplitude, confidence), order-tracked against esc_status's rotor speed and classified
    fixed, rotor-locked k× or other; each topic's Nyquist frequency, aliases flagged with
    their candidate true frequencies. Each peak goes to an absorber or to a sensor-side
    filter, with the reason.

    Exit 0: no warning; 1: a named warning (the output says what the log could not show);
    2: bad input (nothing written).
    """
    design, raw = resolve_design(config)       # the vehicle and rate; the gains are not needed
    ident = identify(log, None if config is None else design)
    decisions = decide(ident.findings, design)
    analysed = [r.axis for r in ident.residuals]
    stem = Path(log).stem
    base = raw if raw else ({"preset": config} if config else None)
    data, _design = identified_config(decisions, design, base, analysed, f"{design.name}-{stem}")
    out = Path(out or PurePosixPath(OUT_ROOT, "identify", stem))
    with atomic_dir(out) as stage:
        write_identification(stage, ident, decisions, data)
    click.echo(f"{ident.log.path}: {ident.log.duration:.1f} s, vehicle scales {ident.scales.source}")
    for r in ident.residuals:
        click.echo(f"  {r.axis:6s} residual {r.unit:6s} at {r.rate:7.4g} Hz (Nyquist {r.rate / 2:.4g} Hz) "
                   f"from {', '.join(r.topics)}")
    if ident.sensor_rate:
        click.echo(f"  gyro (sensor_combined) at {ident.sensor_rate:.4g} Hz "
                   f"(Nyquist {ident.sensor_rate / 2:.4g} Hz)")
    residual_axes = set(analysed)
    shown = [d for d in decisions if d.finding.signal in residual_axes]
    if not shown:
        click.echo(f"  residuals: {NO_PEAK}")
    for d in decisions:
        f = d.finding
        order = f" order {f.harmonic:g}" if f.kind == "rotor-locked" and f.harmonic is not None else ""
        if f.alias in ("possible alias", "alias"):      # never stated as a vibration at the seen frequency
            where = ", ".join(f"{c:.4g}" for c in f.candidates[:4])
            click.echo(f"  {f.signal:6s} seen at {f.frequency:.4g} Hz: {f.alias} (from {where} Hz?), "
                       f"{f.snr_db:.0f} dB over the floor -> {_target(d)}")
            continue
        click.echo(f"  {f.signal:6s} {f.frequency:8.4g} Hz {f.kind}{order}, {f.amplitude:.3g} {f.unit}, "
                   f"{f.snr_db:.0f} dB over the floor, {f.alias} -> {_target(d)}")
    for name, text in ident.warnings:
        click.echo(f"warning: {name}: {text}", err=True)
    click.echo(f"wrote {out} (identify.md, identify.json, identified.toml)")
    raise SystemExit(1 if ident.warnings else 0)
