"""``vdva derive``: prove the design's properties and write them as Markdown."""

from __future__ import annotations

import time

import click

from vdva_design.cli._common import config_argument, default_out, fail_on_config_error, load, out_option
from vdva_design.fileio import atomic_dir
from vdva_design.proofs.design_proofs import prove_design
from vdva_design.proofs.markdown import render_derivations
from vdva_design.report.derivation_files import write_derivations

__all__ = ["command"]


@click.command("derive")
@config_argument
@out_option("Folder for the Markdown proofs (the build's derivations/).", default_out("derive"))
@click.option("--flip-coupling", is_flag=True, hidden=True,
              help="Self-test: prove a controller with the absorber coupling's sign flipped (must fail).")
@fail_on_config_error
def command(config, out, flip_coupling):
    """Prove Eq. 17, Hurwitz, Lyapunov and rejection for CONFIG (default: the paper's design).

    Writes README.md and one Markdown file per proof into --out (LaTeX math as
    GitHub renders it). Exit 0 when every proof holds, 1 when any fails (the
    files are still written and say which), 2 on bad input (nothing written).
    """
    design = load(config).design
    t0 = time.perf_counter()
    result = prove_design(design, coupling_sign=-1 if flip_coupling else 1)
    with atomic_dir(out) as stage:
        write_derivations(render_derivations(result), stage)
    seconds = time.perf_counter() - t0
    n_ok = sum(p.verified for p in result.proofs)
    click.echo(f"{n_ok}/{len(result.proofs)} proofs hold for design '{design.name}' "
               f"({seconds:.1f} s); written to {out}/", err=True)
    if not result.verified:
        for p in result.failures():
            click.echo(f"FAILED: {p.title}" + (f" [{p.axis}]" if p.axis else "") + f": {p.reason}",
                       err=True)
        raise SystemExit(1)
