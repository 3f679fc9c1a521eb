"""``vdva report``: the Markdown stability report of a design."""

from __future__ import annotations

import click

from vdva_design.cli._common import config_argument, fail_on_config_error, finish, load
from vdva_design.pipeline.build import build

__all__ = ["command"]


@click.command("report")
@config_argument
@click.option("--out", "out", default="vdva-out/report", show_default=True,
              type=click.Path(file_okay=False),
              help="Folder for README.md (the report), figures/ and the derivations/ it links to.")
@fail_on_config_error
def command(config, out):
    """Write the stability report of CONFIG (default: the paper's design and scenarios).

    Verdict table first (per axis: stability, decay, margins, rejection depth and
    band, sampled loop), then the design, proofs, poles and Routh–Hurwitz
    conditions, frequency-response figures, simulations (absorbers on vs off),
    the choices where the paper is silent, and the generated code's size.
    Exit 0 when the verdict holds (as ``vdva build``'s), 1 otherwise, 2 on bad input.
    """
    resolved = load(config)
    result = build(resolved, out, report_only=True, progress=lambda msg: click.echo(msg, err=True))
    click.echo(f"report written to {out}/README.md (design fingerprint {resolved.fingerprint})",
               err=True)
    finish(result.verdict, prefix="verdict: ")
