"""``vdva simulate``: run a scenario on the nonlinear closed loop and write its results.

Writes into ``--out``: ``trajectory.csv`` (columns
:data:`vdva_design.sim.simulate.TRAJECTORY_COLUMNS`) and ``metrics.json`` (the schema of
:mod:`vdva_design.pipeline.scenario_run`, the same as ``vdva build`` writes), both by
:func:`vdva_design.pipeline.scenario_run.write_run`, and the PNG figures of
:mod:`vdva_design.sim.plots`. The run is :func:`vdva_design.pipeline.scenario_run.run_scenario`
on the design resolved as by every command (:func:`vdva_design.tuning.resolve.resolve`:
CONFIG tuned by its ``[tuning]`` table); this module only parses the options and
prints. Exit 0 when the design passes its checks and the run completes (failures the
scenario declares expected are listed with their reasons and do not count); 1 when the
design fails a check (said on stderr before the run; the run still happens and is
written) or the trajectory diverged (what was computed is still written,
``metrics.json`` says where and why); 2 on bad input (nothing written).
With ``--ulog`` it also writes ``run.ulg``, the run as a PX4 ULog
(:func:`vdva_design.sim.ulog_run.write_run_ulog`: PX4's topic and field names and frames).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import click
import numpy as np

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
from vdva_design.pipeline.scenario_run import run_findings, run_scenario, write_run
from vdva_design.pipeline.verdicts import design_verdict
from vdva_design.scenarios.parse import get_scenario, list_scenarios
from vdva_design.scenarios.plant import PLANT_MODELS, PlantSpec
from vdva_design.sim.plots import save_figures
from vdva_design.sim.ulog_run import write_run_ulog
from vdva_design.tuning.resolve import resolve_scenario

__all__ = ["command"]


def _list(raw) -> None:
    for name, s in list_scenarios(raw).items():
        design = s.design or "(CONFIG)"
        flags = [] if s.absorbers else ["absorbers off"]
        if s.noise is not None:
            flags.append(f"noise seed {s.noise.seed}")
        extra = f" [{', '.join(flags)}]" if flags else ""
        click.echo(f"{name:20s} {design:9s} {s.duration:6g} s  {s.description}{extra}")


@click.command("simulate")
@config_argument
@click.option("--scenario", "-s", "scenario_name", default="paper-1-disturbed", show_default=True,
              metavar="NAME", help="A preset or a [scenarios.NAME] table of CONFIG (see --list).")
@click.option("--mode", type=click.Choice(["continuous", "sampled", "c"]), default="continuous",
              show_default=True,
              help="continuous: controller and plant by RK4; sampled: the discrete "
                   "controller step at its rate with zero-order hold; c: the generated C "
                   "step (compiled, loaded) in the loop, same plant and disturbances as "
                   "sampled.")
@click.option("--plant", "plant_model", type=click.Choice(PLANT_MODELS), default=None,
              help="The plant flown, overriding the model of the scenario's plant table "
                   "(and CONFIG's [plant]): ideal = Eq. 3 with the design's parameters (the "
                   "paper's runs; the default); rigid-body = the 6-DoF rigid body, rotors "
                   "through Eq. 1 with thrust k_f ω², motor lag and speed limits, the "
                   "measurement derived from the true attitude.")
@out_option("Output folder; metrics.json names the mode [default: the build's folder of "
            f"scenario NAME, {default_out('simulate', 'NAME')}].")
@click.option("--duration", type=float, default=None, help="Override the duration, s.")
@click.option("--step", type=float, default=None, help="Override the integration step, s.")
@click.option("--baseline/--no-baseline", default=True, show_default=True,
              help="Also run with every absorber removed, for the attenuation in dB.")
@click.option("--plots/--no-plots", default=True, show_default=True, help="Write the PNG figures.")
@click.option("--backend", type=click.Choice(["auto", "c", "vm"]), default="auto",
              show_default=True, help="Compiled C (cached) or CasADi's virtual machine.")
@click.option("--ulog", "ulog", is_flag=True,
              help="Also write run.ulg: the run as a PX4 ULog (vehicle_attitude, "
                   "vehicle_angular_velocity, vehicle_local_position, vehicle_torque_setpoint, "
                   "vehicle_thrust_setpoint, actuator_motors; esc_status with the rigid body's "
                   "rotors or the speed rotor-driven absorbers are fed), NED/FRD frames, "
                   "setpoints normalised as PX4's.")
@click.option("--list", "list_only", is_flag=True, help="List the scenarios and exit.")
@fail_on_config_error
def command(config, scenario_name, mode, plant_model, out, duration, step, baseline, plots,
            backend, ulog, list_only):
    """Simulate the nonlinear closed loop (Eq. 3 + Eqs. 13–16) on a scenario.

    Writes trajectory.csv, metrics.json (errors, amplitudes at the disturbance
    frequencies, attenuation in dB against the absorbers-off run, peak inputs,
    tilt; schema in vdva_design.pipeline.scenario_run, the same as vdva build writes)
    and PNG figures after the paper's Figs. 3–19 into --out.

    The plant is the scenario's plant table, else CONFIG's [plant] table, else
    ideal (Eq. 3 with the design's parameters); --plant overrides its model.
    metrics.json names the plant ("plant").

    Without CONFIG a scenario runs on the design it names (scenario 2: the
    paper-2 design, absorbers at its disturbance frequencies); with CONFIG, on
    CONFIG's design, tuned by its [tuning] table. Exit 0: the design passes its
    checks and the run completed (or a failure the scenario declares expected,
    listed with its reason); 1: the design fails a check (said first; the
    run is still done and written) or the trajectory diverged (what was computed
    is written, metrics.json says when and why); 2: bad input (nothing written).
    """
    resolved = load(config)
    raw = resolved.raw
    if list_only:
        _list(raw)
        return
    for name, value in (("--duration", duration), ("--step", step)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise ConfigError(name, f"must be a finite number > 0, got {value:g}")
    scenario = get_scenario(scenario_name, raw, duration=duration, step=step)
    if plant_model is not None:
        scenario = replace(scenario, plant=replace(scenario.plant or PlantSpec(), model=plant_model))
    sresolved = resolve_scenario(scenario, resolved)
    design = sresolved.design
    if config is not None and scenario.design not in (None, design.name):
        click.echo(f"note: scenario {scenario.name} names design {scenario.design!r}; "
                   f"running CONFIG's design {design.name!r}", err=True)
    out = Path(out or default_out("simulate", scenario.name))
    check = check_design(design)
    design_failures = check.failures()
    verdict = design_verdict(sresolved, check, scope="every check holds and the run completes").expecting(
        scenario.expected_failures)
    if design_failures:
        click.echo(f"{'error' if verdict.failures() else 'note'}: design fails its checks:", err=True)
        for line in design_failures:
            click.echo(f"  - {line}", err=True)
        click.echo(f"(design {design.name!r}, fingerprint {sresolved.fingerprint}: simulated "
                   "anyway, results written)", err=True)

    outcome = run_scenario(sresolved, scenario, mode, baseline=baseline, backend=backend,
                           failures=design_failures)
    result = outcome.result
    with atomic_dir(out) as stage:
        write_run(outcome, stage)
        if plots and result.t.size > 1:
            save_figures(result, stage, baseline=outcome.baseline)
        if ulog and result.t.size > 0:
            write_run_ulog(result, stage / "run.ulg", rotor_design=design)
    if not outcome.completed:
        click.echo(f"error: {outcome.error}", err=True)
        click.echo(f"partial results written to {out}", err=True)
        finish(verdict.add(f"scenario {scenario.name}", [str(outcome.error)], scenario.expected_failures),
               prefix="verdict: ")
    plant_note = "" if result.plant.model == "ideal" else f", plant {result.plant.model}"
    click.echo(f"{scenario.name} ({mode}, {result.backend}{plant_note}): wrote {out} "
               f"(design fingerprint {sresolved.fingerprint})")
    if outcome.baseline_error is not None:
        click.echo(f"note: the absorbers-off baseline diverged ({outcome.baseline_error}); "
                   "no attenuation given", err=True)
    m = outcome.metrics
    moving = {d.axis for d in scenario.disturbances if d.frequency is not None}
    if outcome.baseline is not None:
        for a in m.axes:
            att = m.attenuation(a)
            if att is not None and a not in moving:     # a moving Ω: see "during the change"
                click.echo(f"  {a:6s} attenuation {att:7.1f} dB at "
                           f"{', '.join(f'{w:g}' for w in m.own_frequencies[a])} rad/s")
    for mm in outcome.moving or ():
        if mm.attenuation_db is not None:
            sm = mm.summary()
            lo, hi = mm.omega_bounds
            click.echo(f"  {mm.axis:6s} during the change (ω {lo:g}–{hi:g} rad/s): attenuation "
                       f"min {sm['attenuation_db_min']:.1f}, median "
                       f"{sm['attenuation_db_median']:.1f} dB; ≥ 20 dB "
                       f"{100 * sm['fraction_above_20_db']:.0f} % of the time, < 6 dB "
                       f"{100 * sm['fraction_below_6_db']:.0f} %")
    for msg in outcome.controller_status:
        click.echo(f"  controller status: {msg}")
    finish(verdict.add(f"scenario {scenario.name}", run_findings(outcome),
                       scenario.expected_failures), prefix="verdict: ")
