"""``vdva report``: the Markdown stability report of a design.

Writes into ``--out`` (default ``vdva-out/reports``, the build's ``reports/``) what the build
writes there: ``README.md`` (the report) and ``figures/``. The report links to the proofs
where the build keeps them, ``../derivations/`` (``vdva derive``'s default folder beside it);
it does not copy them.
"""

from __future__ import annotations

from pathlib import Path

import click

from vdva_design.cli._common import (
    config_argument,
    default_out,
    fail_on_config_error,
    finish,
    load,
    out_option,
)
from vdva_design.fileio import LAYOUT
from vdva_design.pipeline.build import build

__all__ = ["command"]


@click.command("report")
@config_argument
@out_option("Folder for README.md (the report) and figures/ (the build's reports/).",
            default_out("report"))
@fail_on_config_error
def command(config, out):
    """Write the stability report of CONFIG (default: the paper's design and scenarios).

    Verdict table first (per axis: stability, decay, margins, rejection depth and
    band, sampled loop), then the design, proofs, poles and Routh–Hurwitz
    conditions, frequency-response figures, simulations (absorbers on vs off),
    the choices where the paper is silent, and the generated code's size.
    The report links to the proofs in ../derivations/, where vdva derive writes
    them by default. Exit 0 when the verdict holds (as ``vdva build``'s), 1
    otherwise, 2 on bad input.
    """
    resolved = load(config)
    result = build(resolved, out, report_only=True, progress=lambda msg: click.echo(msg, err=True))
    click.echo(f"report written to {out}/README.md (design fingerprint {resolved.fingerprint})",
               err=True)
    proofs = Path(out).parent / LAYOUT["derive"]
    if not (proofs / "README.md").is_file():
        click.echo(f"note: the report links to the proofs in {proofs}/: vdva derive --out {proofs} "
                   "writes them", err=True)
    finish(result.verdict, prefix="verdict: ")
