"""What the report is made of: the results of every stage (:class:`ReportInputs`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vdva_design.analysis.checks import DesignCheck
from vdva_design.design import Design
from vdva_design.proofs.design_proofs import DesignProofs

__all__ = [
    "CodeSummary",
    "ReportInputs",
    "ScenarioRun",
]


@dataclass
class ScenarioRun:
    """One simulated scenario as the report shows it.

    Attributes
    ----------
    name, description, mode : str
    design_name : str
        The design it ran (scenario 2 runs ``paper-2``).
    design_passed : bool
        That design's check verdict.
    design_failures : list of str
        Its failed checks, when it is not the report's own design.
    metrics : Metrics or None
        With attenuation against the absorbers-off baseline when there is one.
    error : str
        Why the run stopped early (empty when it completed).
    figures : list of (caption, relative path)
    note : str
    """

    name: str
    description: str
    mode: str
    design_name: str
    design_passed: bool
    design_failures: list[str] = field(default_factory=list)
    metrics: object | None = None
    error: str = ""
    figures: list[tuple[str, str]] = field(default_factory=list)
    note: str = ""


@dataclass
class CodeSummary:
    """What the report says about the generated C.

    Attributes
    ----------
    link : str
        Relative link to the generated folder.
    prefix, precision : str
    rate : float
        Hz.
    files : list of str
    operations : int
        Elementary operations of the CasADi step (SX instructions).
    arm : dict or None
        Cortex-M4F float build: ``text`` and ``data`` (data + bss) of the object,
        ``flash`` of a minimal firmware with libm, ``stack`` of ``<prefix>_step``,
        bytes; None when the cross compiler is absent.
    instructions, instructions_own : int or None
        Host instructions of one step (valgrind callgrind), libm included / the
        step's own code only, rounded to 2 significant figures so the text does not
        change with the last digits of libm.
    builds : list of BuildCost
        The step's cost in each build (:data:`vdva_design.codegen.build_costs.BUILDS`),
        empty when not measured.
    notes : list of str
    """

    link: str
    prefix: str
    precision: str
    rate: float
    files: list[str]
    operations: int
    arm: dict | None = None
    instructions: int | None = None
    instructions_own: int | None = None
    forced: bool = False
    builds: list = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass
class ReportInputs:
    """Everything the report shows."""

    design: Design
    proofs: DesignProofs
    check: DesignCheck
    tuning: object | None = None
    runs: list[ScenarioRun] = field(default_factory=list)
    comparisons: list[tuple[str, tuple[str, object], tuple[str, object]]] = field(default_factory=list)
    code: CodeSummary | None = None
    design_figures: dict[str, str] = field(default_factory=dict)
    #: The Monte Carlo study (``lines``: Markdown naming its plant and uncertainty;
    #: ``figure``: a relative link), or None.
    robust: object | None = None
    #: Markdown lines of the ideal-against-rigid-body comparison, or None.
    plant_comparison: list[str] | None = None
    #: Failures of the build's flights beyond its scenario runs, one line each: the rigid
    #: body diverging in that comparison. They fail the verdict.
    flight_failures: list[str] = field(default_factory=list)
    #: Markdown lines of the comparison with the usual controllers (issue 14;
    #: :func:`vdva_design.pipeline.baseline_stage.baseline_section`), or None.
    baseline_comparison: list[str] | None = None
    #: The run's verdict (:class:`vdva_design.analysis.verdict.Verdict`): the report's first
    #: lines; None: the design check and the proofs alone.
    verdict: object | None = None
