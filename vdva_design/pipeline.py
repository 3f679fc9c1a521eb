"""The stages of ``vdva build``: derive, design, codegen, simulate, report — into one folder.

Each stage is a function that takes the resolved design
(:class:`vdva_design.resolve.ResolvedDesign`: the CONFIG tuned once, by its
``[tuning]`` table, as every command resolves it) and returns plain results;
:func:`build` runs them in order, writing into a staging folder that is moved into
place only at the end (an interrupted build leaves no half-written file). Progress
goes to a callback, never to stdout.

Output layout (``--out``, default ``vdva-out``)::

    derivations/   the proofs (Markdown + LaTeX)             [reference]
    codegen/       the generated C, Makefile, CMakeLists.txt  [reference]
    reports/       README.md, the stability report, + figures [reference]
    design/        design.toml (a valid CONFIG), design.json
    simulations/   <scenario>/trajectory.csv, metrics.json

Every artifact names its design by :func:`vdva_design.resolve.design_fingerprint`:
``codegen/vdva.h`` (``design fingerprint: …``), ``design.json`` (``fingerprint``),
``design.toml`` (a header comment), each ``metrics.json`` (``design_fingerprint``)
and the report (``Design fingerprint: …`` near the top).

``reference=True`` writes only the three folders marked [reference]: exactly the
committed artifacts of this repository (``vdva build --reference --out .``).
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from .checks import check_design
from .config import ConfigError, Design, reject_unknown_keys
from .derivations import render_derivations
from .design_output import render_design, scenario_metrics
from .fileio import atomic_dir
from .proofs import prove_design
from .report import CodeSummary, ReportInputs, ScenarioRun, render_report
from .resolve import ResolvedDesign, resolve_scenario

__all__ = ["PAPER_SCENARIOS", "REFERENCE_COMMAND", "BuildResult", "build", "configured_scenarios"]

#: The paper's scenarios run by a build without CONFIG (2.2 is 2.3's absorbers-off baseline).
PAPER_SCENARIOS = ("paper-1", "paper-1-disturbed", "paper-2.1", "paper-2.3", "paper-2.4")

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
    table = raw.get("build", {}) if isinstance(raw, dict) else {}
    if not isinstance(table, dict):
        raise ConfigError("build", "must be a table")
    reject_unknown_keys(table, {"scenarios"}, "build")
    if "scenarios" in table:
        names = table["scenarios"]
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise ConfigError("build.scenarios", "must be a list of scenario names")
        return list(names)
    own = list(raw.get("scenarios", {})) if isinstance(raw.get("scenarios", {}), dict) else []
    if own:
        return own
    return list(PAPER_SCENARIOS) if not config_given else ["paper-1-disturbed"]


# --------------------------------------------------------------------------- stages

def _simulate_stage(resolved: ResolvedDesign, check_failures: list[str], scenarios: list,
                    stage: Path, *, write_data: bool, progress) -> tuple[list[ScenarioRun], list, list[str]]:
    from .metrics import compute_metrics
    from .plots import save_figures
    from .simulate import SimulationError, simulate

    runs, failures, comparisons = [], [], []
    checked: list[tuple[str, list[str]]] = [(resolved.fingerprint, check_failures)]  # design stage's
    fig_root = stage / "reports" / "figures"
    for scenario in scenarios:
        t0 = time.perf_counter()
        sresolved = resolve_scenario(scenario, resolved)
        sdesign = sresolved.design
        found = [f for fp, f in checked if fp == sresolved.fingerprint]
        if not found:
            found = [check_design(sdesign).failures()]
            checked.append((sresolved.fingerprint, found[0]))
        sdesign_failures = found[0]
        run = ScenarioRun(name=scenario.name, description=scenario.description, mode="continuous",
                          design_name=sdesign.name + ("" if scenario.absorbers else " without absorbers"),
                          design_passed=not sdesign_failures, design_failures=sdesign_failures)
        try:
            result = simulate(sdesign, scenario, "continuous")
        except SimulationError as exc:
            run.error = str(exc)
            failures.append(f"scenario {scenario.name}: {exc}")
            runs.append(run)
            continue
        base = None
        if scenario.disturbances and scenario.absorbers and any(sdesign.absorber_counts()):
            try:
                base = simulate(sdesign, replace(scenario, absorbers=False), "continuous")
                run.note = "Attenuation against the same run with every absorber removed."
            except SimulationError as exc:
                run.note = f"The absorbers-off baseline diverged ({exc}), so no attenuation is given."
        run.metrics = compute_metrics(result, baseline=base)
        folder = fig_root / scenario.name
        paths = save_figures(result, folder, baseline=base)
        wanted = {"tracking.png": "Tracking", "attitude.png": "Attitude and torques",
                  "inputs.png": "Control inputs", "errors.png": "Tracking errors",
                  "path_xy.png": "Horizontal path"}
        run.figures = [(f"{scenario.name}: {wanted[p.name]}", f"figures/{scenario.name}/{p.name}")
                       for p in paths if p.name in wanted]
        if write_data:
            data = stage / "simulations" / scenario.name
            data.mkdir(parents=True, exist_ok=True)
            (data / "trajectory.csv").write_text(result.to_csv())
            metrics_json = json.dumps(scenario_metrics(run.metrics.to_dict(), sresolved,
                                                       sdesign_failures, scenario.absorbers),
                                      indent=2, sort_keys=True)
            (data / "metrics.json").write_text(metrics_json + "\n")
        runs.append(run)
        progress(f"  {scenario.name}: {time.perf_counter() - t0:.1f} s")
        if scenario.name == "paper-1-disturbed" and base is not None:
            # the paper is silent on φ̇*, θ̇*: compare the command filter with zero feed-forward,
            # and the continuous controller with the sampled one the C implements.
            alt = replace(sdesign, controller=replace(
                sdesign.controller,
                attitude_reference="none" if sdesign.controller.attitude_reference == "filter" else "filter"))
            try:
                m_alt = compute_metrics(simulate(alt, scenario), baseline=simulate(
                    alt, replace(scenario, absorbers=False)))
                comparisons.append(("φ̇*, θ̇* feed-forward (Eq. 13)",
                                    (sdesign.controller.attitude_reference, run.metrics),
                                    (alt.controller.attitude_reference, m_alt)))
            except SimulationError as exc:
                failures.append(f"scenario {scenario.name} with {alt.controller.attitude_reference}: {exc}")
            try:
                m_s = compute_metrics(simulate(sdesign, scenario, "sampled"),
                                      baseline=simulate(sdesign, replace(scenario, absorbers=False),
                                                        "sampled"))
                comparisons.append(("controller", ("continuous", run.metrics),
                                    (f"sampled at {sdesign.controller.rate:g} Hz", m_s)))
            except SimulationError as exc:
                failures.append(f"scenario {scenario.name} sampled: {exc}")
    return runs, comparisons, failures


def _round2(x: float | None) -> int | None:
    """Two significant figures: libm variants differ in the last digits of a count."""
    if x is None:
        return None
    digits = len(str(round(x))) - 2
    return int(round(x, -digits)) if digits > 0 else round(x)


def _codegen_stage(design: Design, stage: Path) -> tuple[CodeSummary | None, list[str]]:
    import tempfile

    from .cmetrics import measure
    from .codegen import DesignRejected, generate, write_code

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
                    sx_instructions=int(code.function.n_instructions()))
    arm = None if m.arm_text is None else {"text": m.arm_text, "data": m.arm_data, "flash": m.arm_flash,
                                           "stack": m.arm_stack_step}
    notes = [f"not measured: {', '.join(m.missing)} not installed"] if m.missing else []
    return CodeSummary(link="../codegen/", prefix=prefix, precision=code.interface.precision,
                       rate=design.controller.rate, files=sorted(code.files),
                       operations=m.sx_instructions, arm=arm,
                       instructions=_round2(m.host_instructions),
                       instructions_own=_round2(m.host_instructions_own),
                       forced=code.forced, notes=notes), []


def build(resolved: ResolvedDesign, out: str | Path, *, reference: bool = False,
          report_only: bool = False, progress: Callable[[str], None] = lambda msg: None) -> BuildResult:
    """Run every stage for ``resolved`` into ``out`` (see the module notes for the layout).

    Parameters
    ----------
    resolved : ResolvedDesign
        The CONFIG resolved to its tuned design (:func:`vdva_design.resolve.resolve`);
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
    from .scenarios import get_scenario

    raw, design, tuning = resolved.raw, resolved.design, resolved.tuning
    # All input is validated before any stage runs: bad input fails in a second.
    names = configured_scenarios(raw, resolved.config_given)
    scenarios = [get_scenario(n, raw) for n in names]
    for scenario in scenarios:
        resolve_scenario(scenario, resolved)
    failures: list[str] = []
    with atomic_dir(out) as stage:
        t0 = time.perf_counter()
        progress(f"[1/5] design: checks (method {resolved.method}, "
                 f"fingerprint {resolved.fingerprint})")
        check = check_design(design)
        failures += check.failures()
        if not (reference or report_only):
            (stage / "design").mkdir()
            (stage / "design" / "design.toml").write_text(render_design(resolved, check, "toml"))
            (stage / "design" / "design.json").write_text(render_design(resolved, check, "json"))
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
        runs, comparisons, sim_failures = _simulate_stage(resolved, check.failures(), scenarios,
                                                          stage, write_data=not (reference or report_only),
                                                          progress=progress)
        failures += sim_failures
        progress(f"      done ({time.perf_counter() - t0:.1f} s)")

        t0 = time.perf_counter()
        progress("[5/5] report")
        from .report_figures import save_design_figures

        figs = save_design_figures(design, check, stage / "reports" / "figures")
        if report_only and code is not None:
            code = replace(code, link="", notes=[*code.notes, "Measured on a temporary copy; "
                                                 "`vdva codegen --out DIR` writes the C."])
            shutil.rmtree(stage / "codegen")
        inputs = ReportInputs(design=design, proofs=proofs, check=check, tuning=tuning, runs=runs,
                              comparisons=comparisons, code=code,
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
