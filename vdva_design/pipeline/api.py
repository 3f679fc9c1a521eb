"""The public API: one function per command, for notebooks and scripts.

Each function takes a CONFIG as the command line does — ``None`` (the paper's design), a
preset name (``"paper"``, ``"paper-2"``), a TOML path — or an already resolved design
(:class:`~vdva_design.tuning.resolve.ResolvedDesign`, what :func:`load` returns), and returns
a result object; none prints or exits. ``vdva COMMAND`` is a thin layer over the same calls.

=================  ==========================================================================
:func:`load`       CONFIG → the tuned design every command uses (``ResolvedDesign``)
:func:`design`     the design with its check and verdict (``vdva design``)
:func:`prove`      the symbolic proofs (``vdva derive``)
:func:`simulate`   one scenario in the nonlinear closed loop (``vdva simulate``)
:func:`generate`   the embedded C of the controller step (``vdva codegen``)
:func:`compare`    the linear comparison with the usual controllers (``vdva compare``)
:func:`robust`     a Monte Carlo study on the uncertain plant (``vdva robust``)
:func:`build`      every stage into one folder, with the verdict (``vdva build``)
=================  ==========================================================================

Examples
--------
>>> import vdva_design as vdva
>>> d = vdva.design("paper")
>>> d.verdict.ok, d.resolved.fingerprint
(True, '27740d458a98')
>>> round(d.check.axes["x"].decay_rate, 3)        # the paper's gains: e-fold ≈ 6 s
0.168
>>> run = vdva.simulate(None, "paper-1", duration=2.0, baseline=False)
>>> run.completed, run.metrics.axes["z"].unit
(True, 'm')
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from vdva_design.analysis.baseline_compare import LinearResult, linear_comparison
from vdva_design.analysis.baseline_designs import BASELINES
from vdva_design.analysis.checks import DesignCheck, check_design
from vdva_design.analysis.verdict import Verdict
from vdva_design.codegen.generate import GeneratedCode
from vdva_design.codegen.generate import generate as _generate
from vdva_design.design import AXES
from vdva_design.pipeline.build import BuildResult
from vdva_design.pipeline.build import build as _build
from vdva_design.pipeline.robust import robust_study
from vdva_design.pipeline.robust_results import RobustResult
from vdva_design.pipeline.scenario_run import ScenarioOutcome, run_scenario
from vdva_design.pipeline.verdicts import design_verdict
from vdva_design.proofs.design_proofs import DesignProofs, prove_design
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.tuning.resolve import ResolvedDesign, resolve, resolve_scenario

__all__ = ["DesignResult", "build", "compare", "design", "generate", "load", "prove", "robust",
           "simulate"]

#: What every function accepts as CONFIG.
Config = ResolvedDesign | str | Path | None


@dataclass(frozen=True)
class DesignResult:
    """A tuned design with its check and verdict (what ``vdva design`` prints).

    Attributes
    ----------
    resolved : ResolvedDesign
        The design (``resolved.design``), its tuning (``resolved.tuning``) and fingerprint.
    check : DesignCheck
        Every check, per axis (poles, margins, rejection, sampled loop, motor lag).
    verdict : Verdict
        The checks' and the tuner's failures; ``verdict.ok`` iff the design passes.
    """

    resolved: ResolvedDesign
    check: DesignCheck
    verdict: Verdict


def load(config: Config = None, *, method: str | None = None) -> ResolvedDesign:
    """CONFIG resolved to its tuned design, as every command resolves it.

    Parameters
    ----------
    config : ResolvedDesign, str, Path or None
        ``None``: the paper's design; a preset name; a TOML path; a resolved design (returned
        as it is, unless ``method`` asks for another tuning).
    method : {"paper", "place", "optimal"}, optional
        Overrides the config's ``[tuning] method``.

    Raises
    ------
    ConfigError
        Bad input, naming the field and what is allowed.
    """
    if isinstance(config, ResolvedDesign):
        if method is None or method == config.method:
            return config
        raise ValueError("method: a resolved design is already tuned; pass its CONFIG instead")
    return resolve(config, method=method)


def design(config: Config = None, *, method: str | None = None) -> DesignResult:
    """The tuned design of CONFIG with its check and verdict (``vdva design``)."""
    resolved = load(config, method=method)
    check = check_design(resolved.design)
    return DesignResult(resolved=resolved, check=check, verdict=design_verdict(resolved, check))


def prove(config: Config = None) -> DesignProofs:
    """Every symbolic proof of CONFIG's design (``vdva derive``): ``.verified``, ``.failures()``."""
    return prove_design(load(config).design)


def simulate(config: Config, scenario: str, mode: str = "continuous", *, plant: str | None = None,
             duration: float | None = None, baseline: bool = True) -> ScenarioOutcome:
    """Fly CONFIG's design on ``scenario`` (``vdva simulate``).

    Parameters
    ----------
    config : ResolvedDesign, str, Path or None
    scenario : str
        A preset (``vdva simulate --list``) or one of CONFIG's ``[scenarios.NAME]``.
    mode : {"continuous", "sampled", "c"}
    plant : {"ideal", "rigid-body"}, optional
        Overrides the plant model the scenario flies.
    duration : float, optional
        Overrides the scenario's duration, s.
    baseline : bool
        Also fly it with every absorber removed (the attenuation in dB).

    Returns
    -------
    ScenarioOutcome
        ``.completed``, ``.metrics`` (per axis RMS, peak, amplitudes and attenuation),
        ``.result`` (the trajectory), ``.error``; ``.design_failures``.
    """
    resolved = load(config)
    s = get_scenario(scenario, resolved.raw, duration=duration)
    if plant is not None:
        s = replace(s, plant=replace(s.plant or PlantSpec(), model=plant))
    sresolved = resolve_scenario(s, resolved)
    failures = check_design(sresolved.design).failures()
    return run_scenario(sresolved, s, mode, baseline=baseline, failures=failures)


def generate(config: Config = None, **options) -> GeneratedCode:
    """The embedded C of CONFIG's controller step (``vdva codegen``): ``.files`` maps a file
    name to its text. ``options`` are those of :func:`vdva_design.codegen.generate.generate`
    (``prefix``, ``precision``, ``rate``, ``specialise``, ``force``, …)."""
    return _generate(load(config).design, **options)


def compare(config: Config = None, *, axes: Sequence[str] | None = None,
            controllers: Sequence[str] = BASELINES) -> list[LinearResult]:
    """The linear comparison of CONFIG's design with the usual controllers (``vdva compare``),
    on ``axes`` (default: every axis with an absorber), each with the vehicle's loop."""
    d = load(config).design
    picked = axes if axes is not None else [a for a in AXES if d.axes[a].absorbers]
    return [r for a in picked for r in linear_comparison(d, a, controllers=list(controllers))]


def robust(config: Config = None, **options) -> RobustResult:
    """A Monte Carlo study of CONFIG's design (``vdva robust``): ``options`` are those of
    :func:`vdva_design.pipeline.robust.robust_study` (``runs``, ``seed``, ``scenario``,
    ``plant``, ``executor``, ``scheduler``, …); ``.bounded_fraction``, ``.axes``."""
    return robust_study(load(config), **options)


def build(config: Config = None, out: str | Path = "vdva-out", *, reference: bool = False) -> BuildResult:
    """Every stage into ``out`` (``vdva build``): ``.verdict`` (``.ok``, ``.headline()``,
    ``.lines()``) and ``.files``."""
    return _build(load(config), out, reference=reference)
