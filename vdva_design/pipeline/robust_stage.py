"""The Monte Carlo study of ``vdva build``: run it, write it, hand the report its section.

``[build] robust_runs`` (default :data:`BUILD_STUDY_RUNS`; 0: no study) runs of the
CONFIG's ``[robust]`` table, or without one of the default distributions
(:func:`vdva_design.pipeline.robust_spec.default_distributions`). Unless the table names
its scenario, the study flies the build's first scenario with disturbances (a vehicle's
own disturbed scenario, not the paper's 0.98 kg one); a build without any disturbed
scenario has no study. The report gets the study's table, which names the plant, the
scenario and every distribution, and its figure; a full build also writes ``robust/``
(``robust.json``, ``robust.md``, ``robust.png``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vdva_design.design import ConfigError
from vdva_design.fileio import LAYOUT
from vdva_design.pipeline.robust import robust_study
from vdva_design.pipeline.robust_results import (
    robust_markdown,
    save_robust_figure,
    write_robust,
)
from vdva_design.scenarios.scenario import Scenario
from vdva_design.tuning.resolve import ResolvedDesign

__all__ = ["BUILD_STUDY_RUNS", "RobustSection", "build_study_runs", "robust_stage"]

#: Runs of the study a build includes: enough for the 5th and 95th percentiles to mean
#: something, few enough to keep a build within a minute or two.
BUILD_STUDY_RUNS = 32


@dataclass(frozen=True)
class RobustSection:
    """The study as the report shows it: Markdown lines and the figure's link."""

    lines: list[str]
    figure: str
    bounded_fraction: float


def build_study_runs(table: dict) -> int:
    """``[build] robust_runs``: an integer in [0, 10000] (0: no study)."""
    runs = table.get("robust_runs", BUILD_STUDY_RUNS)
    if isinstance(runs, bool) or not isinstance(runs, int) or not 0 <= runs <= 10_000:
        raise ConfigError("build.robust_runs", f"must be an integer in [0, 10000], got {runs!r}")
    return runs


def robust_stage(resolved: ResolvedDesign, runs: int, stage: Path, scenarios: list[Scenario], *,
                 write_data: bool) -> RobustSection | None:
    """Run the build's study into ``stage`` (``reports/figures/robust.png``; ``robust/``)."""
    table = resolved.raw.get("robust")
    named = isinstance(table, dict) and "scenario" in table
    disturbed = [s.name for s in scenarios if s.disturbances]
    if runs == 0 or not (named or disturbed):
        return None
    result = robust_study(resolved, None, runs=runs, scenario=None if named else disturbed[0])
    figures = stage / LAYOUT["report"] / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    save_robust_figure(result, figures / "robust.png")      # the report carries the table
    if write_data:
        write_robust(result, stage / LAYOUT["robust"], figure=False)
    md = robust_markdown(result).splitlines()
    md[0] = "#" + md[0]                       # the study's title becomes a report section
    return RobustSection(lines=md, figure="figures/robust.png",
                         bounded_fraction=result.bounded_fraction)
