"""``vdva build``: the main job — derive, design, codegen, simulate, report into one folder."""

from __future__ import annotations

import time

import click

from vdva_design.cli._common import OUT_ROOT, config_argument, fail_on_config_error, finish, load, out_option
from vdva_design.pipeline.build import build

__all__ = ["command"]


@click.command("build")
@config_argument
@out_option("Output folder (derivations/, design/, codegen/, simulations/, robust/, reports/).",
            OUT_ROOT)
@click.option("--reference", is_flag=True,
              help="Write only derivations/, codegen/ and reports/ — the repository's committed "
                   "reference artifacts (`vdva build --reference --out .`).")
@fail_on_config_error
def command(config, out, reference):
    """Run every stage on CONFIG (default: the paper's design and scenarios).

    Stages: design (tuning by the CONFIG's [tuning] method, and checks), derive
    (symbolic proofs), codegen (embedded C), simulate (the configured scenarios,
    [build] scenarios = [...]; without CONFIG the paper's), report (Markdown).
    Nothing appears in --out until every stage has finished; an interrupted build
    leaves no half-written file. Exit 0 only when the verdict holds: every proof
    and check, or failures a scenario declares expected (listed with their reasons).
    """
    resolved = load(config)
    t0 = time.perf_counter()
    result = build(resolved, out, reference=reference, progress=lambda msg: click.echo(msg, err=True))
    seconds = time.perf_counter() - t0
    click.echo(f"\nvdva build finished in {seconds:.0f} s", err=True)
    click.echo(f"  design fingerprint {resolved.fingerprint} (method {resolved.method})", err=True)
    click.echo(f"  {out}/reports/README.md    the stability report (start here)", err=True)
    click.echo(f"  {out}/derivations/         the symbolic proofs", err=True)
    click.echo(f"  {out}/codegen/             the embedded C (make -C {out}/codegen)", err=True)
    if not reference:
        click.echo(f"  {out}/design/              design.toml (a valid CONFIG), design.json", err=True)
        click.echo(f"  {out}/simulations/         trajectory.csv and metrics.json per scenario", err=True)
    if any(f.startswith("robust/") for f in result.files):
        click.echo(f"  {out}/robust/              the Monte Carlo study: robust.md, robust.json", err=True)
    finish(result.verdict, prefix="verdict: ")
