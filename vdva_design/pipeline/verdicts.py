"""The verdicts the commands share: what a design, its proofs and a study contribute.

Every command assembles its :class:`~vdva_design.analysis.verdict.Verdict` from these, so
``vdva design`` and ``vdva build`` judge the same design by the same findings: the design
check (:func:`vdva_design.analysis.checks.check_design`) and the tuner's own constraints
(:meth:`vdva_design.tuning.result.TuningResult.failures`) in :func:`design_verdict`, the
proofs in :func:`proof_findings`, a Monte Carlo study in :func:`study_findings`.
"""

from __future__ import annotations

from collections.abc import Sequence

from vdva_design.analysis.checks import DesignCheck
from vdva_design.analysis.verdict import Finding, Verdict
from vdva_design.pipeline.build_options import build_options
from vdva_design.pipeline.rigid_check import RigidCheck, rigid_body_flights
from vdva_design.scenarios.parse import config_plant, get_scenario, scenarios_from_config
from vdva_design.scenarios.scenario import Scenario
from vdva_design.tuning.resolve import ResolvedDesign

__all__ = ["declared_rigid_flights", "design_verdict", "proof_findings", "rigid_findings",
           "study_findings"]


def design_verdict(resolved: ResolvedDesign, check: DesignCheck, scope: str = "every check holds") -> Verdict:
    """The verdict on ``resolved``'s design before anything flies: every failed check and
    every constraint the tuner could not meet (each with the binding constraint named);
    ``scope`` names what holds when nothing fails (a build widens it to its proofs)."""
    verdict = Verdict(f"design `{resolved.design.name}`", scope=scope).add("design check", check.failures())
    return verdict.add("tuning", resolved.tuning.failures())


def proof_findings(proofs) -> list[str]:
    """One line per proof of ``proofs`` (:func:`vdva_design.proofs.design_proofs.prove_design`)
    that did not verify."""
    return [f"{p.key}" + (f" [{p.axis}]" if p.axis else "") + f": {p.reason}" for p in proofs.failures()]


def study_findings(bounded_fraction: float | None, runs: int) -> list[str]:
    """One line when some of the ``runs`` of a Monte Carlo study (:mod:`vdva_design.pipeline.robust_study`)
    did not stay bounded (``bounded_fraction`` < 1); none when every run did, or there is no
    study (None)."""
    if bounded_fraction is None or not bounded_fraction < 1.0:
        return []
    return [f"{1.0 - bounded_fraction:.0%} of the {runs} Monte Carlo runs on the uncertain plant "
            "did not stay bounded"]


def rigid_findings(verdict: Verdict, rigid: RigidCheck, scenarios: Sequence[Scenario] = ()) -> Verdict:
    """``verdict`` with the rigid-body flights (:func:`vdva_design.pipeline.rigid_check.rigid_body_flights`):
    a flight that diverges fails, with its cause, unless its scenario (one of ``scenarios``)
    declares it expected; a disturbance beyond the actuators' authority is expected, with the
    reason no controller holds it (the flight then tests the design with it scaled within that
    authority)."""
    rules = {s.name: s.expected_failures for s in scenarios}
    out = verdict
    for f in rigid.flights:
        source = f"rigid body {f.scenario}"
        for e in f.authority.beyond():
            out = out.extend([Finding(source, f"{e.describe()} is beyond the actuators' authority",
                                      expected=e.reason)])
        if not f.completed:
            out = out.add(source, [f.failure()], rules.get(f.scenario, ()))
    return out


def declared_rigid_flights(resolved: ResolvedDesign) -> tuple[RigidCheck | None, list[Scenario]]:
    """The rigid-body flights ``vdva design`` adds to its verdict: the build's disturbed
    scenarios (:func:`~vdva_design.pipeline.build_options.build_options`) flown on the rigid
    body, when the CONFIG declares one (``[plant] model = "rigid-body"``, or a scenario's own
    ``plant``), with the scenarios; None when it declares none (``vdva build`` flies them in
    any case)."""
    raw = resolved.raw
    declared = [config_plant(raw), *(s.plant for s in scenarios_from_config(raw).values())]
    if not any(p is not None and p.model == "rigid-body" for p in declared):
        return None, []          # the other stages' tables are theirs to judge
    scenarios = [get_scenario(n, raw) for n in build_options(raw, resolved.config_given).scenarios]
    return rigid_body_flights(resolved, scenarios), scenarios
