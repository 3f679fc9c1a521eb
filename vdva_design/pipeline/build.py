"""The stages of ``vdva build``: derive, design, codegen, simulate, report — into one folder.

Each stage is a function that takes the resolved design (:class:`vdva_design.tuning.resolve.
ResolvedDesign`: the CONFIG tuned once, by its ``[tuning]`` table, as every command resolves
it) and returns plain results; :func:`build` runs them in order, writing into a staging folder
that is moved into place only at the end (an interrupted build leaves no half-written file).
Progress goes to a callback, never to stdout. The proofs, the C and the baselines' section
need no run: they go to worker processes first and the scenarios fly here meanwhile
(:mod:`vdva_design.pipeline.build_jobs`; ``VDVA_JOBS=0`` runs everything in this process,
with the same artifacts).

Output layout (``--out``, default ``vdva-out``)::

    derivations/   the proofs (Markdown + LaTeX)             [reference]
    codegen/       the generated C, Makefile, CMakeLists.txt  [reference]
    reports/       README.md, the stability report, + figures [reference]
    design/        design.toml (a valid CONFIG), design.json
    simulations/   <scenario>/trajectory.csv, metrics.json (adaptive_comparison.json on a moving one)
    robust/        robust.json, robust.md: the Monte Carlo study (none with [build] robust_runs = 0)

Each scenario is one :func:`vdva_design.pipeline.scenario_run.run_scenario` (continuous mode,
with its absorbers-off baseline), written by :func:`vdva_design.pipeline.scenario_run.write_run`
— the same files, in the same ``metrics.json`` schema, as ``vdva simulate`` writes.

The ``[build]`` table of a CONFIG (which scenarios, comparisons and study a build runs) is
read by :func:`vdva_design.pipeline.build_options.build_options`.

The build's verdict (:class:`vdva_design.analysis.verdict.Verdict`) is the conjunction of
every stage's findings: the design check and the tuner's constraints, the proofs, the C, the
checks of every design a scenario flies, every scenario run, the rigid-body flights, the
comparisons and the study. Failures a scenario declares expected are listed with their
reasons and do not fail the exit code; nothing else is left out.

Every artifact names its design by :func:`vdva_design.tuning.resolve.design_fingerprint`:
``codegen/vdva.h`` (``design fingerprint: …``), ``design.json`` (``fingerprint``),
``design.toml`` (a header comment), each ``metrics.json`` (``design_fingerprint``)
and the report (``Design fingerprint: …`` near the top).

``reference=True`` writes only the three folders marked [reference]: exactly the
committed artifacts of this repository (``vdva build --reference --out .``).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from vdva_design.analysis.checks import check_design
from vdva_design.analysis.verdict import Verdict
from vdva_design.codegen.build_costs import build_costs
from vdva_design.codegen.code_metrics import measure
from vdva_design.codegen.generate import DesignRejected, generate, write_code
from vdva_design.design import ConfigError, Design
from vdva_design.fileio import LAYOUT, atomic_dir
from vdva_design.pipeline.baseline_stage import (
    baseline_lines,
    baseline_plan,
    build_adaptive_section,
    flown_section,
    linear_section,
)
from vdva_design.pipeline.build_jobs import StagePool, build_jobs
from vdva_design.pipeline.build_options import BuildOptions, build_options
from vdva_design.pipeline.plant_comparison import (
    PlantComparison,
    plant_comparison,
    plant_comparison_lines,
)
from vdva_design.pipeline.rigid_check import rigid_body_flights
from vdva_design.pipeline.robust_stage import robust_stage
from vdva_design.pipeline.scenario_run import (
    ScenarioOutcome,
    needs_baseline,
    run_findings,
    run_scenario,
    write_run,
)
from vdva_design.pipeline.verdicts import design_verdict, proof_findings, rigid_findings, study_findings
from vdva_design.proofs.design_proofs import prove_design
from vdva_design.proofs.markdown import render_derivations
from vdva_design.report.code_section import round2
from vdva_design.report.derivation_files import write_derivations
from vdva_design.report.design_files import write_design
from vdva_design.report.figures import save_design_figures
from vdva_design.report.inputs import CodeSummary, ReportInputs, ScenarioRun
from vdva_design.report.markdown import render_report
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.plots import save_figures
from vdva_design.tuning.resolve import ResolvedDesign, design_fingerprint, resolve_scenario

__all__ = ["REFERENCE_COMMAND", "BuildResult", "build"]

#: The one command that regenerates the committed reference artifacts.
REFERENCE_COMMAND = "vdva build --reference --out ."


@dataclass
class BuildResult:
    """What a build produced and its verdict.

    Attributes
    ----------
    out : Path
    verdict : Verdict
        Everything the build found (:mod:`vdva_design.analysis.verdict`): the exit code, the
        console summary and the report's first lines are read from it.
    files : list of str
        The files written, relative to ``out``.
    """

    out: Path
    verdict: Verdict
    files: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True iff the verdict holds (every failure, if any, declared expected): exit code 0."""
        return self.verdict.ok

    @property
    def failures(self) -> list[str]:
        """One line per finding, failures first (``FAIL …``), then ``EXPECTED …``."""
        return self.verdict.lines()


# --------------------------------------------------------------------------- stages

def _figure_job(result, folder: Path, baseline) -> list[Path]:
    """The figures of one run the report links (:data:`_FIGURE_CAPTIONS`), as a worker's job."""
    return save_figures(result, folder, baseline=baseline, names=_FIGURE_CAPTIONS)


def _simulate_stage(resolved: ResolvedDesign, check_failures: list[str], scenarios: list,
                    options: BuildOptions, stage: Path, verdict: Verdict, pool: StagePool, *,
                    write_data: bool, progress
                    ) -> tuple[list[ScenarioRun], list, Verdict, PlantComparison | None, list]:
    """Fly every scenario; (runs, comparisons, verdict, rigid-body comparison, figure jobs).

    Each run's figures are drawn by a worker while the next scenario flies: the last item
    is (run, job) pairs whose results are the figures' paths (:func:`_collect_figures`)."""
    runs, comparisons, plants, outcomes, drawing = [], [], None, {}, []
    checked = {resolved.fingerprint: check_failures}            # the design stage's
    flown: dict[str, list] = {}                                 # fingerprint → (design, scenarios)
    fig_root = stage / LAYOUT["report"] / "figures"
    for scenario in scenarios:
        t0 = time.perf_counter()
        sresolved = resolve_scenario(scenario, resolved)
        if sresolved.fingerprint not in checked:
            checked[sresolved.fingerprint] = check_design(sresolved.design).failures()
        flown.setdefault(sresolved.fingerprint, [sresolved.design.name, []])[1].append(scenario)
        # moving absorbers (source = "rotor") fly the discrete step: the continuous law has fixed Ω
        mode = "sampled" if sresolved.design.adaptive_absorbers() else "continuous"
        outcome = outcomes[scenario.name] = run_scenario(sresolved, scenario, mode,
                                                         failures=checked[sresolved.fingerprint])
        if write_data:
            write_run(outcome, stage / LAYOUT["simulate"] / scenario.name,
                      ulog_rate=options.ulog_rate, rotor_design=sresolved.design)
        run = ScenarioRun(name=scenario.name, description=scenario.description, mode=mode,
                          design_name=sresolved.design.name
                          + ("" if scenario.absorbers else " without absorbers"),
                          design_passed=outcome.design_passed,
                          design_failures=outcome.design_failures)
        runs.append(run)
        if not outcome.completed:
            run.error = str(outcome.error)
            verdict = verdict.add(f"scenario {scenario.name}", [str(outcome.error)],
                                  scenario.expected_failures)
            continue
        if outcome.baseline is not None:
            run.note = "Attenuation against the same run with every absorber removed."
        elif outcome.baseline_error is not None:
            run.note = (f"The absorbers-off baseline diverged ({outcome.baseline_error}), "
                        "so no attenuation is given.")
        run.metrics = outcome.metrics
        verdict = verdict.add(f"scenario {scenario.name}", run_findings(outcome),
                              scenario.expected_failures)
        drawing.append((run, pool.submit(_figure_job, outcome.result, fig_root / scenario.name,
                                         outcome.baseline)))
        progress(f"  {scenario.name}: {time.perf_counter() - t0:.1f} s")
        if scenario.name == options.plant_compare_on:        # a design the rigid body cannot fly fails
            plants = plant_comparison(sresolved.design, scenario, mode, ideal=outcome.result)
            verdict = verdict.add(f"rigid body {scenario.name}", plants.failures(),
                                  scenario.expected_failures)
        if scenario.name == options.compare_on and outcome.baseline is not None:
            found, why = _comparisons(outcome, options.comparisons)
            comparisons += found
            verdict = verdict.add(f"comparison on {scenario.name}", why, scenario.expected_failures)
    # every disturbed scenario on the rigid body too: the verdict does not rest on Eq. 3 alone
    rigid = rigid_body_flights(resolved, scenarios, outcomes=outcomes, progress=progress)
    verdict = rigid_findings(_flown_designs(verdict, resolved, checked, flown), rigid, scenarios)
    return runs, comparisons, verdict, plants, drawing


def _collect_figures(drawing: list) -> None:
    """Set each run's ``figures`` (caption, link) from its figure job (:func:`_simulate_stage`)."""
    for run, job in drawing:
        run.figures = [(f"{run.name}: {_FIGURE_CAPTIONS[p.name]}", f"figures/{run.name}/{p.name}")
                       for p in job.result() if p.name in _FIGURE_CAPTIONS]


def _flown_designs(verdict: Verdict, resolved: ResolvedDesign, checked: dict, flown: dict) -> Verdict:
    """``verdict`` with the failed checks of every design a scenario flew besides the build's
    own (the paper's scenario 2 flies the ``paper-2`` design): expected only where every
    scenario that flew it declares so."""
    for fingerprint, (name, scenarios) in flown.items():
        if fingerprint == resolved.fingerprint:
            continue
        rules = [r for r in scenarios[0].expected_failures
                 if all(any(q == r for q in s.expected_failures) for s in scenarios)]
        names = ", ".join(s.name for s in scenarios)
        verdict = verdict.add(f"design `{name}` (flown by {names})", checked[fingerprint], rules)
    return verdict


#: Captions of the figures of a run that the report shows.
_FIGURE_CAPTIONS = {"tracking.png": "Tracking", "attitude.png": "Attitude and torques",
                    "inputs.png": "Control inputs", "errors.png": "Tracking errors",
                    "path_xy.png": "Horizontal path"}


def _comparisons(outcome: ScenarioOutcome, kinds: tuple[str, ...]) -> tuple[list, list[str]]:
    """The report's comparisons of ``kinds`` (:data:`COMPARISONS`) on the run ``outcome``
    (continuous, with a baseline)."""
    scenario, sresolved = outcome.scenario, outcome.resolved
    sdesign = sresolved.design
    found, failures = [], []
    moving = bool(sdesign.adaptive_absorbers())      # flown sampled: no continuous controller
    for kind in kinds:
        if kind == "sampled" and moving:
            continue
        if kind == "feed-forward":
            ref = sdesign.controller.attitude_reference
            alt = replace(sdesign, controller=replace(
                sdesign.controller, attitude_reference="none" if ref == "filter" else "filter"))
            other = run_scenario(replace(sresolved, design=alt, fingerprint=design_fingerprint(alt)),
                                 scenario, "sampled" if moving else "continuous")
            entry = ("φ̇*, θ̇* feed-forward (Eq. 13)", (ref, outcome.metrics),
                     (alt.controller.attitude_reference, other.metrics))
            label = f"with {alt.controller.attitude_reference}"
        else:
            other = run_scenario(sresolved, scenario, "sampled", failures=outcome.design_failures)
            entry = ("controller", ("continuous", outcome.metrics),
                     (f"sampled at {sdesign.controller.rate:g} Hz", other.metrics))
            label = "sampled"
        error = other.error or other.baseline_error
        if error is not None:
            failures.append(f"scenario {scenario.name} {label}: {error}")
        else:
            found.append(entry)
    return found, failures


def _codegen_stage(design: Design, stage: Path, checked) -> tuple[CodeSummary | None, list[str]]:
    try:
        code = generate(design, checked=checked)      # the design stage's check, not run again
    except DesignRejected as exc:
        return None, [f"codegen refused: {exc}"]
    folder = stage / LAYOUT["codegen"]
    write_code(code, folder)
    prefix = code.interface.prefix
    with tempfile.TemporaryDirectory(prefix="vdva-m4f-") as tmp:
        # the Cortex-M4F figures are of a float build, as that FPU runs it
        write_code(generate(design, precision="float", check=False), tmp)
        m = measure(folder, prefix, arm_folder=tmp,
                    sx_instructions=code.step_operations)
    arm = None if m.arm_text is None else {"text": m.arm_text, "data": m.arm_data, "flash": m.arm_flash,
                                           "stack": m.arm_stack_step, "step": m.arm_text_step}
    notes = [f"not measured: {', '.join(m.missing)} not installed"] if m.missing else []
    builds = build_costs(design)
    return CodeSummary(link="../codegen/", prefix=prefix, precision=code.interface.precision,
                       rate=design.controller.rate, files=sorted(code.files),
                       operations=m.sx_instructions, arm=arm,
                       instructions=round2(m.host_instructions),
                       instructions_own=round2(m.host_instructions_own),
                       forced=code.forced, builds=builds, notes=notes), []


def _timed_job(fn: Callable, *args) -> tuple[object, float]:
    """``fn(*args)`` as a worker's job: (its value, its own seconds)."""
    t0 = time.perf_counter()
    return fn(*args), time.perf_counter() - t0


def _submit_baselines(pool: StagePool, resolved: ResolvedDesign, scenarios: list, compare_on: str,
                      figures: Path) -> Callable[[], tuple[list[str], list, str]]:
    """The baselines' section (:mod:`vdva_design.pipeline.baseline_stage`) as two jobs, its
    simulated part and its linear part, each about half of it; returns the call that collects
    them: (lines, findings, progress line)."""
    design, scenario, moving = baseline_plan(resolved, scenarios, compare_on)
    flown = None if scenario is None else pool.submit(_timed_job, flown_section, design, scenario)
    linear = pool.submit(_timed_job, linear_section, design, figures)

    def collect():
        (lin, t_lin), (fl, t_fl) = linear.result(), flown.result() if flown else (None, 0.0)
        where = "" if scenario is None else " on " + scenario.name
        return (*baseline_lines(lin, fl, moving), f"  baselines{where}: {t_lin + t_fl:.1f} s in two jobs")
    return collect


def build(resolved: ResolvedDesign, out: str | Path, *, reference: bool = False,
          report_only: bool = False, progress: Callable[[str], None] = lambda msg: None) -> BuildResult:
    """Run every stage for ``resolved`` into ``out`` (see the module notes for the layout).

    Parameters
    ----------
    resolved : ResolvedDesign
        The CONFIG resolved to its tuned design (:func:`vdva_design.tuning.resolve.resolve`);
        every stage uses ``resolved.design`` as it is, nothing is re-tuned. Its ``raw``
        holds the ``[scenarios.*]`` and ``[build]`` tables; without CONFIG
        (``config_given`` False) each paper scenario runs the design it names.
    out : path
    reference : bool
        Write only ``derivations/``, ``codegen/`` and ``reports/``.
    report_only : bool
        ``vdva report``: write what a build writes in ``reports/`` (``README.md``,
        ``figures/``) at the top of ``out``, linking to the proofs in ``../derivations/``
        (where ``vdva derive`` writes them) without writing them; the C is generated only
        to be measured.
    progress : callable
        Receives one line per stage.
    """
    raw, design, tuning = resolved.raw, resolved.design, resolved.tuning
    # All input is validated before any stage runs: bad input fails in a second.
    options = build_options(raw, resolved.config_given)
    names = options.scenarios
    scenarios = [get_scenario(n, raw) for n in names]
    for scenario in scenarios:
        sdesign = resolve_scenario(scenario, resolved).design
        if options.compare_on_given and scenario.name == options.compare_on \
                and options.comparisons and not needs_baseline(sdesign, scenario):
            raise ConfigError("build.compare_on", f"scenario {scenario.name!r} has no absorbers-off "
                              "baseline (it needs disturbances and a design with absorbers)")
    jobs = build_jobs()
    with atomic_dir(out) as stage, StagePool(jobs) as pool:
        # the baselines and the proofs need no run: they go to the workers first (the C after
        # the design's check, which it reuses)
        t_jobs = time.perf_counter()
        comparing = _submit_baselines(pool, resolved, scenarios, options.compare_on,
                                      stage / LAYOUT["report"] / "figures")
        proving = pool.submit(prove_design, design)
        t0 = time.perf_counter()
        progress(f"[1/5] design: checks (method {resolved.method}, "
                 f"fingerprint {resolved.fingerprint})")
        check = check_design(design)
        coding = pool.submit(_codegen_stage, design, stage, check)
        design_figures = pool.submit(save_design_figures, design, check,
                                     stage / LAYOUT["report"] / "figures")
        verdict = design_verdict(resolved, check, scope="every proof and check holds")
        if not (reference or report_only):
            write_design(resolved, check, stage / LAYOUT["design"], verdict=verdict)
        progress(f"      {'pass' if verdict.ok else 'FAIL'} ({time.perf_counter() - t0:.1f} s)")

        # the simulations fly while the workers prove and generate: their results are taken after
        where = f"in {jobs} worker processes, beside the simulations" if jobs else "after the simulations"
        progress(f"[2/5] derive: symbolic proofs ({where})")
        progress(f"[3/5] codegen: embedded C ({where})")
        t0 = time.perf_counter()
        progress(f"[4/5] simulate: {', '.join(names)}")
        runs, comparisons, flown, plants, drawing = _simulate_stage(   # the flights' findings alone
            resolved, check.failures(), scenarios, options, stage, replace(verdict, findings=()), pool,
            write_data=not (reference or report_only), progress=progress)
        robust, studied = None, []
        if options.robust_runs:
            t1 = time.perf_counter()
            robust = robust_stage(resolved, options.robust_runs, stage, scenarios,
                                  write_data=not (reference or report_only))
            if robust is not None:
                progress(f"  Monte Carlo, {options.robust_runs} runs: "
                         f"{robust.bounded_fraction:.0%} bounded ({time.perf_counter() - t1:.1f} s)")
                studied = study_findings(robust.bounded_fraction, options.robust_runs)
        adaptive = build_adaptive_section(resolved, scenarios, options.compare_on, progress,
                                          None if reference or report_only else stage / LAYOUT["simulate"],
                                          check.moving)
        baselines, found, said = comparing()
        progress(said)
        baselines += adaptive
        t1 = time.perf_counter()
        proofs = proving.result()
        if not report_only:     # vdva report links to them where vdva derive writes them
            write_derivations(render_derivations(proofs), stage / LAYOUT["derive"])
        progress(f"      derive: {sum(p.verified for p in proofs.proofs)}/{len(proofs.proofs)} hold "
                 f"({time.perf_counter() - (t_jobs if jobs else t1):.1f} s)")
        t1 = time.perf_counter()
        code, code_failures = coding.result()
        progress(f"      codegen: {'written' if code else 'refused'} "
                 f"({time.perf_counter() - (t_jobs if jobs else t1):.1f} s)")
        # the verdict in the stages' order: design, proofs, C, flights, study, baselines
        verdict = verdict.add("proof", proof_findings(proofs)).add("codegen", code_failures) \
            .extend(flown.findings).add("study", studied).extend(found)
        progress(f"      done ({time.perf_counter() - t0:.1f} s)")

        pool.checkpoint()
        t0 = time.perf_counter()
        progress("[5/5] report")
        figs = design_figures.result()
        _collect_figures(drawing)
        if report_only and code is not None:
            code = replace(code, link="", notes=[*code.notes, "Measured on a temporary copy; "
                                                 "`vdva codegen --out DIR` writes the C."])
            shutil.rmtree(stage / LAYOUT["codegen"])
        inputs = ReportInputs(design=design, proofs=proofs, check=check, tuning=tuning, runs=runs,
                              comparisons=comparisons, code=code, robust=robust, verdict=verdict,
                              plant_comparison=plants and plant_comparison_lines(plants),
                              flight_failures=plants.failures() if plants else [],
                              baseline_comparison=baselines,
                              design_figures={p.name: f"figures/{p.name}" for p in figs})
        (stage / LAYOUT["report"] / "README.md").write_text(render_report(inputs))
        if report_only:
            for item in (stage / LAYOUT["report"]).iterdir():
                item.rename(stage / item.name)
            (stage / LAYOUT["report"]).rmdir()
        progress(f"      written ({time.perf_counter() - t0:.1f} s)")
        files = sorted(str(p.relative_to(stage)) for p in stage.rglob("*") if p.is_file())
        pool.checkpoint()           # an interrupt lost inside a library call still stops here
    return BuildResult(out=Path(out), verdict=verdict, files=files)
