"""``vdva robust``: a Monte Carlo robustness study of the design on a scenario.

Runs :func:`vdva_design.pipeline.robust.robust_study` (the ``[robust]`` table of CONFIG, the
options overriding it) and writes ``robust.json``, ``robust.md`` and ``robust.png``
(:func:`vdva_design.pipeline.robust_results.write_robust`) into ``--out`` atomically. A progress
bar goes to stderr. Exit 0 when the study ran (a study is a measurement, not a verdict: the
bounded fraction is printed), 2 on bad input (nothing written).
"""

from __future__ import annotations

import sys
import time

import click

from vdva_design.analysis.checks import check_design
from vdva_design.cli._common import (
    config_argument,
    default_out,
    fail_on_config_error,
    finish,
    load,
    out_option,
)
from vdva_design.design import ConfigError
from vdva_design.fileio import atomic_dir
from vdva_design.pipeline.robust import robust_study
from vdva_design.pipeline.robust_results import robust_markdown, write_robust
from vdva_design.pipeline.robust_study import EXECUTORS
from vdva_design.pipeline.verdicts import design_verdict, study_findings

__all__ = ["command"]


class _Bar:
    """A one-line progress bar on stderr (redrawn in place on a terminal, else every 10 %)."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.start = time.monotonic()
        self.shown = -1

    def __call__(self, done: int, total: int) -> None:
        tenth = 10 * done // total
        if not self.tty and tenth == self.shown:
            return
        self.shown = tenth
        width = 30
        fill = width * done // total
        rate = done / max(time.monotonic() - self.start, 1e-9)
        line = f"robust [{'#' * fill}{'.' * (width - fill)}] {done}/{total} runs, {rate:.1f} runs/s"
        self.stream.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and done == total:
            self.stream.write("\n")
        self.stream.flush()


@click.command("robust")
@config_argument
@click.option("--scenario", "-s", "scenario_name", default=None, metavar="NAME",
              help="A preset or a [scenarios.NAME] table of CONFIG [default: [robust] scenario, "
                   "else paper-1-disturbed].")
@click.option("--runs", "-n", type=int, default=None,
              help="Number of runs [default: [robust] runs, else 100].")
@click.option("--seed", type=int, default=None,
              help="Seed of the study (run k, parameter j: SeedSequence(seed, spawn_key=(k, j))) "
                   "[default: [robust] seed, else 0].")
@click.option("--mode", type=click.Choice(["continuous", "sampled", "c"]), default=None,
              help="Simulation mode, as vdva simulate [default: [robust] mode, else sampled "
                   "on the rigid body or with a drawn delay, continuous otherwise].")
@click.option("--plant", type=click.Choice(["ideal", "rigid-body"]), default=None,
              help="Plant model every run flies [default: [robust] plant, else [plant] model, "
                   "else ideal].")
@click.option("--duration", type=float, default=None, help="Override the scenario duration, s.")
@out_option("Output folder (the build's robust/).", default_out("robust"))
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Send the runs to a Dask distributed scheduler (tcp://host:port), or "
                   "'local:N' to start a local cluster of N worker processes.")
@click.option("--workers", "-j", type=int, default=None,
              help="Local workers [default: the CPU count].")
@click.option("--executor", type=click.Choice(EXECUTORS), default="auto", show_default=True,
              help="Local execution (without --scheduler): auto = processes when more than one "
                   "worker, else serial.")
@click.option("--backend", type=click.Choice(["auto", "c", "vm"]), default="auto",
              show_default=True, help="Compiled C (cached) or CasADi's virtual machine.")
@click.option("--plots/--no-plots", default=True, show_default=True, help="Write robust.png.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
@fail_on_config_error
def command(config, scenario_name, runs, seed, mode, plant, duration, out, scheduler, workers,
            executor, backend, plots, quiet):
    """Monte Carlo robustness: fly the design RUNS times on a scenario with drawn uncertainty.

    The distributions (mass, inertia, arm, motor lag τ_m in s, delay in controller periods,
    relative errors of the disturbance frequencies and amplitudes) come from CONFIG's [robust]
    table (see vdva_design.pipeline.robust_spec); without one, Ω ± 5 % and A ± 20 % (and on the
    rigid-body plant mass and inertia ± 10 %, delay 0–1 periods, the vehicle's τ_m).

    Reports per axis the fraction of bounded runs and the 5th / 50th / 95th percentiles of the
    RMS error (m or rad) and of the attenuation at the disturbance frequency (dB), as a table
    (printed, robust.md), robust.json and robust.png in --out. The results are the same,
    bit for bit, whatever --workers, --executor or --scheduler. Exit 0 when the design passes
    its checks and every run stays bounded, 1 when not (the study is still written), 2 on bad
    input (nothing written).
    """
    if workers is not None and workers < 1:
        raise ConfigError("--workers", f"must be ≥ 1, got {workers}")
    resolved = load(config)
    result = robust_study(resolved, executor=executor, workers=workers, scheduler=scheduler,
                          backend=backend, progress=None if quiet else _Bar(),
                          runs=runs, seed=seed, scenario=scenario_name, mode=mode, plant=plant,
                          duration=duration)
    name = result.context.scenario.name
    with atomic_dir(out) as stage:
        write_robust(result, stage, figure=plots)
    click.echo(robust_markdown(result))
    click.echo(f"{name}: {result.bounded_fraction:.1%} of {len(result.records)} runs bounded on "
               f"every axis; wrote {out} (design fingerprint {result.fingerprint})")
    verdict = design_verdict(resolved, check_design(resolved.design),
                             scope="every check holds and every run stays bounded")
    finish(verdict.add("study", study_findings(result.bounded_fraction, len(result.records)),
                       result.context.scenario.expected_failures), prefix="verdict: ")
