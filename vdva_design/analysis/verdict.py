"""One verdict for every command: the conjunction of everything a run knows.

A run of ``vdva design``, ``simulate``, ``compare``, ``robust``, ``report`` or ``build``
learns many things that can fail: the design check of every design it flies, the tuner's
constraints, the proofs, the generated C, each scenario, the rigid-body flights, the
Monte Carlo study, the controller's status bits. Each failure is a :class:`Finding` —
where it was found and its cause in one line — and the :class:`Verdict` of the run is
their conjunction: it holds iff no finding is left unexplained. The console summary, the
report's first lines and the exit code are all read from the same object, so they cannot
disagree.

A finding can be *expected*: a scenario that exists to show a failure (the paper's
Section 4.2 gains fall short of the time-scale separation the check requires; a
disturbance larger than the rotors can answer) declares it, with its reason
(:class:`~vdva_design.scenarios.scenario.ExpectedFailure`, in its preset or in the
CONFIG's scenario table). An expected
finding is listed with its reason and counted apart — never hidden, never counted as a
pass — and does not fail the exit code; anything else does.

Examples
--------
>>> v = Verdict("design `demo`", (Finding("design check", "x: unstable pole"),))
>>> v.ok, v.exit_code
(False, 1)
>>> v.headline()
'NOT READY: 1 failure — design check: x: unstable pole'
>>> rule = ExpectedFailure("separation", "the published gains, reproduced as given")
>>> w = Verdict("design `demo`", (Finding("design `paper-2`", "time-scale separation 4.23 (< 5)"),))
>>> w = w.expecting([rule])
>>> w.ok, w.exit_code, len(w.expected())
(True, 0, 1)
>>> w.headline()
'every proof and check holds, except 1 expected failure (declared, with its reason)'
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

from vdva_design.scenarios.scenario import ExpectedFailure

__all__ = ["Finding", "Verdict"]


@dataclass(frozen=True)
class Finding:
    """One thing that does not hold.

    Attributes
    ----------
    source : str
        The part of the run that found it: ``"design check"``, ``"tuning"``, ``"proof"``,
        ``"codegen"``, ``"scenario NAME"``, ``"rigid body NAME"``, ``"study"``, …
    message : str
        The failure and its cause, one line.
    expected : str
        The declared reason when the failure is expected; empty otherwise.
    """

    source: str
    message: str
    expected: str = ""

    def line(self) -> str:
        """``source: message`` with the expected reason appended."""
        text = f"{self.source}: {self.message}"
        return f"{text} — expected: {self.expected}" if self.expected else text

    def to_dict(self) -> dict:
        """``{"source", "message", "expected"}`` (``expected`` null when not expected)."""
        return {"source": self.source, "message": self.message, "expected": self.expected or None}


@dataclass(frozen=True)
class Verdict:
    """The conjunction of the findings of one run (see the module notes).

    Attributes
    ----------
    subject : str
        What is judged, e.g. ``"design `paper`"``.
    findings : tuple of Finding
        Every failure the run found, in the order found, duplicates removed.
    scope : str
        The headline when nothing fails: ``"every proof and check holds"`` (a build),
        ``"every check holds"`` (``vdva design``), …
    """

    subject: str
    findings: tuple[Finding, ...] = ()
    scope: str = "every proof and check holds"

    def __post_init__(self):
        seen, unique = set(), []
        for f in self.findings:
            key = (f.source, f.message)
            if key not in seen:
                seen.add(key)
                unique.append(f)
        object.__setattr__(self, "findings", tuple(unique))

    def add(self, source: str, messages: Iterable[str],
            expected: Sequence[ExpectedFailure] = ()) -> Verdict:
        """This verdict with a finding per message of ``source``, marked by ``expected``."""
        return self.extend(_mark(Finding(source, m), expected) for m in messages)

    def extend(self, findings: Iterable[Finding]) -> Verdict:
        """This verdict with ``findings`` (already marked expected or not) added."""
        return replace(self, findings=(*self.findings, *findings))

    def expecting(self, expected: Sequence[ExpectedFailure]) -> Verdict:
        """This verdict with every finding that a rule of ``expected`` covers marked expected."""
        return replace(self, findings=tuple(_mark(f, expected) for f in self.findings))

    def failures(self) -> list[Finding]:
        """The findings not declared expected: each one fails the run."""
        return [f for f in self.findings if not f.expected]

    def expected(self) -> list[Finding]:
        """The findings declared expected, with their reasons."""
        return [f for f in self.findings if f.expected]

    @property
    def ok(self) -> bool:
        """True iff every finding is declared expected (or there is none)."""
        return not self.failures()

    @property
    def exit_code(self) -> int:
        """0 when :attr:`ok`, else 1 (2 is bad input, raised before any verdict)."""
        return 0 if self.ok else 1

    def headline(self) -> str:
        """The top line: holds, holds except declared expected failures, or NOT READY with
        the first failure's cause."""
        fails, expected = self.failures(), self.expected()
        if fails:
            n = len(fails)
            more = f" (and {n - 1} more)" if n > 1 else ""
            return f"NOT READY: {n} failure{'s' * (n > 1)} — {fails[0].line()}{more}"
        if expected:
            n = len(expected)
            what = "1 expected failure (declared, with its reason)" if n == 1 else \
                f"{n} expected failures (declared, each with its reason)"
            return f"{self.scope}, except {what}"
        return self.scope

    def lines(self) -> list[str]:
        """One line per finding: ``FAIL …`` for failures, then ``EXPECTED …``."""
        return ([f"FAIL {f.line()}" for f in self.failures()]
                + [f"EXPECTED {f.line()}" for f in self.expected()])

    def to_dict(self) -> dict:
        """JSON-ready: ``subject``, ``ok``, ``headline``, ``failures``, ``expected``."""
        return {"subject": self.subject, "ok": self.ok, "headline": self.headline(),
                "failures": [f.to_dict() for f in self.failures()],
                "expected": [f.to_dict() for f in self.expected()]}


def _mark(finding: Finding, expected: Sequence[ExpectedFailure]) -> Finding:
    if finding.expected:
        return finding
    for rule in expected:
        if rule.covers(finding.message):
            return replace(finding, expected=rule.reason)
    return finding
