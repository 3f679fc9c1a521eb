"""The ``[build]`` table of a CONFIG: which scenarios a build flies, and what it compares.

::

    [build]
    scenarios = ["paper-1-disturbed", "gusty"]   # default: the CONFIG's own, else paper-1-disturbed
    comparisons = ["feed-forward", "sampled"]    # default: both (COMPARISONS); [] for none
    compare_on = "paper-1-disturbed"             # the scenario they run on (the default)
    robust_runs = 32                             # the report's Monte Carlo study (0: none)
    plant_compare_on = "paper-1"                 # flown on Eq. 3 and the rigid body ("": none)
    ulog_rate = 250.0                            # each run also as run.ulg, a PX4 ULog (default 0: none)

Without CONFIG a build flies the paper's scenarios (:data:`PAPER_SCENARIOS`).
"""

from __future__ import annotations

from dataclasses import dataclass

from vdva_design.config import reject_unknown_keys
from vdva_design.design import ConfigError
from vdva_design.pipeline.plant_comparison import DEFAULT_PLANT_COMPARE_ON
from vdva_design.pipeline.robust_stage import BUILD_STUDY_RUNS, build_study_runs
from vdva_design.validation import check_value

__all__ = ["COMPARISONS", "DEFAULT_COMPARE_ON", "PAPER_SCENARIOS", "BuildOptions", "build_options",
           "configured_scenarios"]

#: The paper's scenarios run by a build without CONFIG (2.2 is 2.3's absorbers-off baseline).
PAPER_SCENARIOS = ("paper-1", "paper-1-disturbed", "paper-2.1", "paper-2.3", "paper-2.4")

#: Comparisons the report can show, each on one scenario: ``feed-forward`` (the φ̇*, θ̇*
#: command filter of Eq. 13 against zero feed-forward) and ``sampled`` (the continuous
#: controller against the sampled one the C implements). ``[build] comparisons`` picks them.
COMPARISONS = ("feed-forward", "sampled")

#: The scenario the comparisons run on unless ``[build] compare_on`` names another.
DEFAULT_COMPARE_ON = "paper-1-disturbed"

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
    ulog_rate : float
        Each run also written as a PX4 ULog (``run.ulg``) at this rate, Hz (0: none).
    """

    scenarios: list[str]
    comparisons: tuple[str, ...] = ()
    compare_on: str = ""
    compare_on_given: bool = False
    robust_runs: int = BUILD_STUDY_RUNS
    plant_compare_on: str = ""
    ulog_rate: float = 0.0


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
                                "plant_compare_on", "ulog_rate"}, "build")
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
                        plant_compare_on=plant_on if plant_on in names else "",
                        ulog_rate=float(check_value("build.ulog_rate", table.get("ulog_rate", 0.0))))
