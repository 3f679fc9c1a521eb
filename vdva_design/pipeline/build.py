"""The stages of ``vdva build``: derive, design, codegen, simulate, report — into one folder.

Each stage is a function that takes the resolved design (:class:`vdva_design.tuning.resolve.
ResolvedDesign`: the CONFIG tuned once, by its ``[tuning]`` table, as every command resolves
it) and returns plain results; :func:`build` runs them in order, writing into a staging folder
that is moved into place only at the end (an interrupted build leaves no half-written file).
Progress goes to a callback, never to stdout.

Output layout (``--out``, default ``vdva-out``)::

    derivations/   the proofs (Markdown + LaTeX)             [reference]
    codegen/       the generated C, Makefile, CMakeLists.txt  [reference]
    reports/       README.md, the stability report, + figures [reference]
    design/        design.toml (a valid CONFIG), design.json
    simulations/   <scenario>/trajectory.csv, metrics.json (adaptive_comparison.json: issue 13)

Each scenario is one :func:`vdva_design.pipeline.scenario_run.run_scenario` (continuous mode,
with its absorbers-off baseline), written by :func:`vdva_design.pipeline.scenario_run.write_run`
— the same files, in the same ``metrics.json`` schema, as ``vdva simulate`` writes.

The ``[build]`` table of a CONFIG (:func:`build_options`)::

    [build]
    scenarios = ["paper-1-disturbed", "gusty"]   # default: the CONFIG's own, else paper-1-disturbed
    comparisons = ["feed-forward", "sampled"]    # default: both (COMPARISONS); [] for none
    compare_on = "paper-1-disturbed"             # the scenario they run on (the default)

The report's comparisons (:data:`COMPARISONS`) run on the ``compare_on`` scenario
when it is among the build's scenarios and its run has an absorbers-off baseline.
By default that is ``paper-1-disturbed`` when the build runs it (the paper's
build does); a ``compare_on`` given must be among the scenarios and have a baseline.
The comparison with PID, notch, PR, ADRC and DOB (:mod:`~vdva_design.pipeline.baseline_stage`) flies it too.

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
from vdva_design.codegen.build_costs import build_costs
from vdva_design.codegen.code_metrics import measure
from vdva_design.codegen.generate import DesignRejected, generate, write_code
from vdva_design.config import reject_unknown_keys
from vdva_design.design import ConfigError, Design
from vdva_design.fileio import atomic_dir
from vdva_design.pipeline.baseline_stage import build_adaptive_section, build_baseline_section
from vdva_design.pipeline.plant_comparison import (
    DEFAULT_PLANT_COMPARE_ON,
    PlantComparison,
    plant_comparison,
    plant_comparison_lines,
)
from vdva_design.pipeline.robust_stage import BUILD_STUDY_RUNS, build_study_runs, robust_stage
from vdva_design.pipeline.scenario_run import ScenarioOutcome, needs_baseline, run_scenario, write_run
from vdva_design.proofs.design_proofs import prove_design
from vdva_design.proofs.markdown import render_derivations
from vdva_design.report.code_section import round2
from vdva_design.report.design_files import write_design
from vdva_design.report.figures import save_design_figures
from vdva_design.report.inputs import CodeSummary, ReportInputs, ScenarioRun
from vdva_design.report.markdown import render_report
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.plots import save_figures
from vdva_design.tuning.resolve import ResolvedDesign, design_fingerprint, resolve_scenario

__all__ = ["COMPARISONS", "DEFAULT_COMPARE_ON", "PAPER_SCENARIOS", "REFERENCE_COMMAND",
           "BuildOptions", "BuildResult", "build", "build_options", "configured_scenarios"]

#: The paper's scenarios run by a build without CONFIG (2.2 is 2.3's absorbers-off baseline).
PAPER_SCENARIOS = ("paper-1", "paper-1-disturbed", "paper-2.1", "paper-2.3", "paper-2.4")

#: Comparisons the report can show, each on one scenario: ``feed-forward`` (the φ̇*, θ̇*
#: command filter of Eq. 13 against zero feed-forward) and ``sampled`` (the continuous
#: controller against the sampled one the C implements). ``[build] comparisons`` picks them.
COMPARISONS = ("feed-forward", "sampled")

#: The scenario the comparisons run on unless ``[build] compare_on`` names another.
DEFAULT_COMPARE_ON = "paper-1-disturbed"

#: The one command that regenerates the committed reference artifacts.
REFERENCE_COMMAND = "vdva build --reference --out ."


@dataclass
class BuildResult:
    """What a build produced and whether everything holds."""

    out: Path
    proofs_ok: bool
    checks_ok: bool
    codegen_ok: bool
    simulations_ok: bool
    files: list[str] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True iff every proof and check holds (exit code 0)."""
        return self.proofs_ok and self.checks_ok and self.codegen_ok and self.simulations_ok


def configured_scenarios(raw: dict, config_given: bool) -> list[str]:
    """Scenario names a build runs: ``[build] scenarios``, else the CONFIG's own, else the paper's.

    With a CONFIG that names none, the disturbed hover ``paper-1-disturbed`` runs on it.
    """
    return build_options(raw, config_given).scenarios


@dataclass(frozen=True)
class BuildOptions:
    """The ``[build]`` table of a CONFIG, validated.

    Attributes
    ----------
    scenarios : list of str
        Scenario names to run (see :func:`configured_scenarios`).
    comparisons : tuple of str
        Comparisons of :data:`COMPARISONS` to run, in this order.
    compare_on : str
        The scenario they run on (it needs an absorbers-off baseline).
    compare_on_given : bool
        ``compare_on`` was set: then it must be among ``scenarios`` and have a baseline;
        by default the comparisons run only when :data:`DEFAULT_COMPARE_ON` is among them.
    robust_runs : int
        Runs of the Monte Carlo study in the report (0: none).
    plant_compare_on : str
        The scenario flown on Eq. 3 and on the rigid body, which must fly it ("" : none).
    """

    scenarios: list[str]
    comparisons: tuple[str, ...] = ()
    compare_on: str = ""
    compare_on_given: bool = False
    robust_runs: int = BUILD_STUDY_RUNS
    plant_compare_on: str = ""


def build_options(raw: dict, config_given: bool) -> BuildOptions:
    """Validate the ``[build]`` table of ``raw`` (keys ``scenarios``, ``comparisons``, ``compare_on``).

    Raises
    ------
    ConfigError
        Not a table, an unknown key, a value of the wrong type, an unknown comparison
        or a ``compare_on`` that is not among the scenarios.
    """
    table = raw.get("build", {}) if isinstance(raw, dict) else {}
    if not isinstance(table, dict):
        raise ConfigError("build", "must be a table")
    reject_unknown_keys(table, {"scenarios", "comparisons", "compare_on", "robust_runs",
                                "plant_compare_on"}, "build")
    if "scenarios" in table:
        names = table["scenarios"]
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise ConfigError("build.scenarios", "must be a list of scenario names")
        names = list(names)
    else:
        own = list(raw.get("scenarios", {})) if isinstance(raw.get("scenarios", {}), dict) else []
        names = own or (list(PAPER_SCENARIOS) if not config_given else ["paper-1-disturbed"])
    comparisons = table.get("comparisons", list(COMPARISONS))
    if not isinstance(comparisons, list) or not all(isinstance(c, str) for c in comparisons):
        raise ConfigError("build.comparisons", f"must be a list of {', '.join(COMPARISONS)}")
    for c in comparisons:
        if c not in COMPARISONS:
            raise ConfigError("build.comparisons",
                              f"unknown comparison {c!r}; allowed: {', '.join(COMPARISONS)}")
    if len(set(comparisons)) != len(comparisons):
        raise ConfigError("build.comparisons", "names a comparison twice")
    compare_on = table.get("compare_on", DEFAULT_COMPARE_ON)
    if not isinstance(compare_on, str):
        raise ConfigError("build.compare_on", "must be a scenario name")
    given = "compare_on" in table
    if given and compare_on not in names:
        raise ConfigError("build.compare_on", f"{compare_on!r} is not among the build's scenarios "
                          f"({', '.join(names)})")
    plant_on = table.get("plant_compare_on", DEFAULT_PLANT_COMPARE_ON if DEFAULT_PLANT_COMPARE_ON in names
                         else compare_on)       # default: paper-1, else the comparisons' one
    if not isinstance(plant_on, str):
        raise ConfigError("build.plant_compare_on", "must be a scenario name (\"\": none)")
    if "plant_compare_on" in table and plant_on and plant_on not in names:
        raise ConfigError("build.plant_compare_on", f"{plant_on!r} is not among the build's "
                          f"scenarios ({', '.join(names)})")
    return BuildOptions(scenarios=names, comparisons=tuple(comparisons), compare_on=compare_on,
                        compare_on_given=given, robust_runs=build_study_runs(table),
                        plant_compare_on=plant_on if plant_on in names else "")


# --------------------------------------------------------------------------- stages

def _simulate_stage(resolved: ResolvedDesign, check_failures: list[str], scenarios: list,
                    options: BuildOptions, stage: Path, *, write_data: bool,
                    progress) -> tuple[list[ScenarioRun], list, list[str], PlantComparison | None]:
    runs, failures, comparisons, plants = [], [], [], None
    checked = {resolved.fingerprint: check_failures}            # the design stage's
    fig_root = stage / "reports" / "figures"
    for scenario in scenarios:
        t0 = time.perf_counter()
        sresolved = resolve_scenario(scenario, resolved)
        if sresolved.fingerprint not in checked:
            checked[sresolved.fingerprint] = check_design(sresolved.design).failures()
        # moving absorbers (source = "rotor") fly the discrete step: the continuous law has fixed Ω
        mode = "sampled" if sresolved.design.adaptive_absorbers() else "continuous"
        outcome = run_scenario(sresolved, scenario, mode, failures=checked[sresolved.fingerprint])
        if write_data:
            write_run(outcome, stage / "simulations" / scenario.name)
        run = ScenarioRun(name=scenario.name, description=scenario.description, mode=mode,
                          design_name=sresolved.design.name
                          + ("" if scenario.absorbers else " without absorbers"),
                          design_passed=outcome.design_passed,
                          design_failures=outcome.design_failures)
        runs.append(run)
        if not outcome.completed:
            run.error = str(outcome.error)
            failures.append(f"scenario {scenario.name}: {outcome.error}")
            continue
        if outcome.baseline is not None:
            run.note = "Attenuation against the same run with every absorber removed."
        elif outcome.baseline_error is not None:
            run.note = (f"The absorbers-off baseline diverged ({outcome.baseline_error}), "
                        "so no attenuation is given.")
        run.metrics = outcome.metrics
        paths = save_figures(outcome.result, fig_root / scenario.name, baseline=outcome.baseline)
        run.figures = [(f"{scenario.name}: {_FIGURE_CAPTIONS[p.name]}", f"figures/{scenario.name}/{p.name}")
                       for p in paths if p.name in _FIGURE_CAPTIONS]
        progress(f"  {scenario.name}: {time.perf_counter() - t0:.1f} s")
        if scenario.name == options.plant_compare_on:        # a design the rigid body cannot fly fails
            plants = plant_comparison(sresolved.design, scenario, mode, ideal=outcome.result)
            failures += plants.failures()
        if scenario.name == options.compare_on and outcome.baseline is not None:
            found, why = _comparisons(outcome, options.comparisons)
            comparisons += found
            failures += why
    return runs, comparisons, failures, plants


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


def _codegen_stage(design: Design, stage: Path) -> tuple[CodeSummary | None, list[str]]:
    try:
        code = generate(design)
    except DesignRejected as exc:
        return None, [f"codegen refused: {exc}"]
    folder = stage / "codegen"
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
        ``vdva report``: write the report itself (``README.md``, ``figures/``) at the top of
        ``out`` with the proofs it links to in ``derivations/``; the C is generated only to
        be measured.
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
    failures: list[str] = []
    with atomic_dir(out) as stage:
        t0 = time.perf_counter()
        progress(f"[1/5] design: checks (method {resolved.method}, "
                 f"fingerprint {resolved.fingerprint})")
        check = check_design(design)
        failures += check.failures()
        if not (reference or report_only):
            write_design(resolved, check, stage / "design")
        progress(f"      {'pass' if check.passed else 'FAIL'} ({time.perf_counter() - t0:.1f} s)")

        t0 = time.perf_counter()
        progress("[2/5] derive: symbolic proofs")
        proofs = prove_design(design)
        (stage / "derivations").mkdir()
        for name, text in render_derivations(proofs).items():
            (stage / "derivations" / name).write_text(text)
        failures += [f"proof {p.key}" + (f" [{p.axis}]" if p.axis else "") + f": {p.reason}"
                     for p in proofs.failures()]
        progress(f"      {sum(p.verified for p in proofs.proofs)}/{len(proofs.proofs)} hold "
                 f"({time.perf_counter() - t0:.1f} s)")

        t0 = time.perf_counter()
        progress("[3/5] codegen: embedded C")
        code, code_failures = _codegen_stage(design, stage)
        failures += code_failures
        progress(f"      {'written' if code else 'refused'} ({time.perf_counter() - t0:.1f} s)")

        t0 = time.perf_counter()
        progress(f"[4/5] simulate: {', '.join(names)}")
        runs, comparisons, sim_failures, plants = _simulate_stage(resolved, check.failures(), scenarios,
                                                          options, stage,
                                                          write_data=not (reference or report_only),
                                                          progress=progress)
        failures += sim_failures
        if options.robust_runs:
            t1 = time.perf_counter()
            robust = robust_stage(resolved, options.robust_runs, stage, scenarios,
                                  write_data=not (reference or report_only))
            if robust is not None:
                progress(f"  Monte Carlo, {options.robust_runs} runs: "
                         f"{robust.bounded_fraction:.0%} bounded ({time.perf_counter() - t1:.1f} s)")
        else:
            robust = None
        baselines = build_baseline_section(resolved, scenarios, options.compare_on,
                                           stage / "reports" / "figures", progress)
        baselines += build_adaptive_section(resolved, scenarios, options.compare_on, progress,
                                            None if reference or report_only else stage / "simulations",
                                            check.moving)
        progress(f"      done ({time.perf_counter() - t0:.1f} s)")

        t0 = time.perf_counter()
        progress("[5/5] report")
        figs = save_design_figures(design, check, stage / "reports" / "figures")
        if report_only and code is not None:
            code = replace(code, link="", notes=[*code.notes, "Measured on a temporary copy; "
                                                 "`vdva codegen --out DIR` writes the C."])
            shutil.rmtree(stage / "codegen")
        inputs = ReportInputs(design=design, proofs=proofs, check=check, tuning=tuning, runs=runs,
                              comparisons=comparisons, code=code, robust=robust,
                              plant_comparison=plants and plant_comparison_lines(plants),
                              flight_failures=plants.failures() if plants else [],
                              baseline_comparison=baselines,
                              design_figures={p.name: f"figures/{p.name}" for p in figs},
                              derivations_link="derivations/README.md" if report_only
                              else "../derivations/README.md")
        (stage / "reports" / "README.md").write_text(render_report(inputs))
        if report_only:
            for item in (stage / "reports").iterdir():
                item.rename(stage / item.name)
            (stage / "reports").rmdir()
        progress(f"      written ({time.perf_counter() - t0:.1f} s)")
        files = sorted(str(p.relative_to(stage)) for p in stage.rglob("*") if p.is_file())
    return BuildResult(out=Path(out), proofs_ok=proofs.verified, checks_ok=check.passed,
                       codegen_ok=code is not None, simulations_ok=not sim_failures,
                       files=files, failures=failures)
