"""Why a Monte Carlo study's 5th percentile is where it is: the drawn parameter that drives it.

A study (:mod:`vdva_design.pipeline.robust_study`) keeps every run's drawn parameters beside
its per-axis attenuation. For each disturbed axis :func:`axis_verdicts` states the 5th
percentile of the attenuation over the bounded runs against the study's
``attenuation_target`` (dB, :class:`~vdva_design.pipeline.robust_spec.RobustSpec`) and,
below it, the *driver*: of the run's scalar draws that can act on the axis (:func:`features`),
the one whose Spearman rank correlation with the axis's attenuation is strongest in
magnitude, with its values in the runs below the target and in the rest. A relative error
enters both signed and as its magnitude (a detuning hurts either way: |ε| correlates where
ε does not). :func:`divergence_driver` does the same for the runs that did not stay bounded.

A rank correlation names what goes with the loss over these runs; it does not prove the
cause. Fixing the named parameter at its nominal value and running the study again does
(``tests/test_robust_drivers.py`` does it for the estimated absorbers of the 0.5 kg vehicle).

Examples
--------
>>> d = Driver("|mass_error|", -0.9, 12, (0.03, 0.1), (0.0, 0.02), "1")
>>> d.describe("the runs below the target")
'|mass_error| (Spearman ρ = −0.90): 3–10 % in the runs below the target, 0–2 % in the rest'
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import spearmanr

from vdva_design.design import AXES
from vdva_design.pipeline.robust_study import RunRecord, StudyContext, run_parameters

__all__ = ["Attribution", "AxisVerdict", "Driver", "attribute", "axis_verdicts",
           "divergence_driver", "features"]

#: Fewest runs for a driver (and at least one on each side: below the target and not, or
#: diverged and not).
MIN_RUNS = 5

_INERTIA = ("J_x", "J_y", "J_z")
_RELATIVE = ("mass_error", "arm_length_error")


@dataclass(frozen=True)
class Driver:
    """The drawn parameter that goes with a loss.

    Attributes
    ----------
    parameter : str
        Its label (``|·|``: the magnitude of the draw).
    spearman : float
        Rank correlation with the attenuation (or with having diverged), in [−1, 1].
    runs : int
        Runs it was computed over.
    worse, rest : tuple of float
        (least, greatest) value in the runs below the target (or diverged) and in the others;
        ``rest`` is None when every run is below the target (``worse`` then spans them all).
    unit : str
        ``"1"`` (a relative error, shown in %), ``"s"`` (shown in ms) or ``"periods"``.
    """

    parameter: str
    spearman: float
    runs: int
    worse: tuple[float, float]
    rest: tuple[float, float] | None
    unit: str

    def _span(self, lo: float, hi: float) -> str:
        scale, tail = {"1": (100.0, " %"), "s": (1e3, " ms"),
                       "periods": (1.0, " period" if hi <= 1 else " periods")}.get(
                           self.unit, (1.0, ""))
        lo, hi = lo * scale, hi * scale
        text = f"{lo:.2g}" if math.isclose(lo, hi) else f"{lo:.2g}–{hi:.2g}"
        return text.replace("-", "−") + tail

    def describe(self, worse: str) -> str:
        """``'NAME (Spearman ρ = R): SPAN in WORSE, SPAN in the rest'``."""
        rho = f"{self.spearman:+.2f}".replace("-", "−").replace("+", "")
        if self.rest is None:
            return f"{self.parameter} (Spearman ρ = {rho}; {self._span(*self.worse)} drawn)"
        return (f"{self.parameter} (Spearman ρ = {rho}): {self._span(*self.worse)} in {worse}, "
                f"{self._span(*self.rest)} in the rest")

    def to_dict(self) -> dict:
        """The JSON form."""
        return {"parameter": self.parameter, "spearman": self.spearman, "runs": self.runs,
                "worse": list(self.worse), "rest": None if self.rest is None else list(self.rest),
                "unit": self.unit}


def _value(name: str, value) -> str:
    """A drawn value as the report prints it (relative errors in %, τ_m in ms)."""
    if name == "delay_samples":
        return f"{value} period" + ("" if value == 1 else "s")
    if name == "motor_time_constant":
        return f"{1e3 * value:.3g} ms"
    values = value if isinstance(value, list | tuple) else [value]
    text = ", ".join(f"{100.0 * v:+.2g}" for v in values).replace("-", "−")
    return (f"({text}) %" if len(values) > 1 else f"{text} %")


@dataclass(frozen=True)
class Attribution:
    """The run at an axis's 5th percentile flown again with one of its draws at a time.

    Attributes
    ----------
    axis : str
    index : int
        The run (the bounded one whose attenuation is nearest the 5th percentile).
    attenuation : float
        Its attenuation, dB.
    alone : tuple
        (parameter, drawn value, attenuation in dB, or None when that run diverged or has
        none) for each of its draws not at its nominal (0), the others nominal.
    """

    axis: str
    index: int
    attenuation: float
    alone: tuple[tuple[str, object, float | None], ...]

    def culprits(self, target: float) -> list[str]:
        """The draws that alone keep the attenuation below ``target`` (dB)."""
        return [name for name, _v, att in self.alone if att is None or att < target]

    def sentence(self, target: float) -> str:
        """What flying the run again one draw at a time shows."""
        each = "; ".join(f"{name} {_value(name, v)}: "
                         + ("diverged" if att is None else f"{att:.1f} dB")
                         for name, v, att in self.alone)
        found = self.culprits(target)
        return (f"Run {self.index}, at the 5th percentile ({self.attenuation:.1f} dB), flown again "
                f"with one of its draws at a time, the rest nominal: {each}. "
                + (f"Alone below the target: {', '.join(found)}." if found else
                   "No draw alone takes it below the target: their combination does."))

    def to_dict(self) -> dict:
        """The JSON form."""
        return {"index": self.index, "attenuation_db": self.attenuation,
                "alone": [{"parameter": n, "value": v, "attenuation_db": a}
                          for n, v, a in self.alone]}


def attribute(ctx: StudyContext, records: Sequence[RunRecord],
              p5: dict[str, float | None]) -> dict[str, Attribution]:
    """:class:`Attribution` of each disturbed axis whose 5th percentile ``p5`` (dB) is below
    the study's target: one flight per draw of the run nearest the 5th percentile."""
    target = ctx.spec.attenuation_target
    out = {}
    for a in AXES:
        if p5.get(a) is None or not p5[a] < target:
            continue
        runs = [r for r in records if r.axes[a].bounded and r.axes[a].attenuation_db is not None]
        run = min(runs, key=lambda r: (abs(r.axes[a].attenuation_db - p5[a]), r.index))
        alone = []
        for name, value in run.parameters.items():
            if not any(np.atleast_1d(value)):          # drawn at its nominal: nothing to fly
                continue
            again = run_parameters(ctx, {name: value}, run.index).axes[a]
            alone.append((name, value, again.attenuation_db if again.bounded else None))
        out[a] = Attribution(axis=a, index=run.index, attenuation=run.axes[a].attenuation_db,
                             alone=tuple(alone))
    return out


@dataclass(frozen=True)
class AxisVerdict:
    """A disturbed axis's 5th percentile against the target, and its driver when below."""

    axis: str
    p5: float | None
    target: float
    runs: int
    below: int
    driver: Driver | None
    nominal: float | None = None
    attribution: Attribution | None = None

    @property
    def met(self) -> bool:
        """The 5th percentile is at least the target."""
        return self.p5 is not None and self.p5 >= self.target

    def line(self) -> str:
        """One Markdown bullet: the figure, and why it misses the target."""
        if self.p5 is None:
            return f"- {self.axis}: no bounded run with an attenuation: no 5th percentile."
        head = f"- {self.axis}: 5th percentile {self.p5:.1f} dB over {self.runs} bounded runs, "
        if self.met:
            return head + f"at or above the {self.target:g} dB target."
        head += (f"below the {self.target:g} dB target ({self.below} of {self.runs} runs below "
                 "it")
        if self.nominal is not None:
            head += (f"; the nominal run, nothing drawn, {self.nominal:.1f} dB"
                     + (": the design misses it before any spread" if self.nominal < self.target
                        else ""))
        head += ")"
        tail = "" if self.attribution is None else " " + self.attribution.sentence(self.target)
        if self.driver is None:
            return head + "; no drawn parameter separates the runs below it from the rest." + tail
        return (head + ". It goes with " + self.driver.describe("the runs below the target") + "."
                + tail)

    def to_dict(self) -> dict:
        """The JSON form."""
        return {"p5_db": self.p5, "target_db": self.target, "met": self.met, "runs": self.runs,
                "below": self.below, "nominal_db": self.nominal,
                "driver": None if self.driver is None else self.driver.to_dict(),
                "attribution": None if self.attribution is None else self.attribution.to_dict()}


def features(ctx: StudyContext, record: RunRecord, axis: str | None) -> dict[str, tuple]:
    """The run's scalar draws that can act on ``axis`` (None: on any): label → (value, unit).

    The vehicle's draws (mass, each inertia, arm, τ_m, delay) act on every axis; the
    disturbance's only on the axes they push (their Ω error, as flown: shared when
    ``omega_error = "common"``, and their amplitude error).
    """
    p = record.parameters
    out: dict[str, tuple] = {}
    for name in _RELATIVE:
        if name in p:
            out[name] = (p[name], "1")
    for j, jname in enumerate(_INERTIA):
        if "inertia_error" in p:
            out[f"inertia_error {jname}"] = (p["inertia_error"][j], "1")
    if "motor_time_constant" in p:
        out["motor_time_constant"] = (p["motor_time_constant"], "s")
    if "delay_samples" in p:
        out["delay_samples"] = (float(p["delay_samples"]), "periods")
    drawn = p.get("disturbance_omega_error")
    if drawn and ctx.spec.omega_error == "common":
        drawn = [drawn[0]] * len(drawn)
    for i, w in enumerate(ctx.frequencies):
        if drawn and (axis is None or any(d.axis == axis and float(d.omega) == w
                                          for d in ctx.scenario.disturbances)):
            out[f"disturbance_omega_error at {w:g} rad/s"] = (drawn[i], "1")
    amps = p.get("disturbance_amplitude_error")
    for i, d in enumerate(ctx.scenario.disturbances):
        if amps and (axis is None or d.axis == axis):
            out[f"disturbance_amplitude_error of {d.axis} at {d.omega:g} rad/s"] = (amps[i], "1")
    for label, (value, unit) in list(out.items()):
        if unit == "1":
            out[f"|{label}|"] = (abs(value), unit)
    return out


def _driver(ctx: StudyContext, records: Sequence[RunRecord], axis: str | None,
            score: Sequence[float], worse: Sequence[bool]) -> Driver | None:
    """The feature with the strongest |Spearman ρ| against ``score``; None if none varies,
    there are fewer than :data:`MIN_RUNS` runs, or ``worse`` holds for none."""
    worse = np.asarray(worse, dtype=bool)
    if worse.size < MIN_RUNS or not worse.any():
        return None
    table = [features(ctx, r, axis) for r in records]
    best = None
    for label in table[0]:
        x = np.array([t[label][0] for t in table], dtype=float)
        if np.ptp(x) == 0.0:
            continue
        rho = float(spearmanr(x, score).statistic)
        if math.isfinite(rho) and (best is None or abs(rho) > abs(best[1]) + 1e-12):
            best = (label, rho, x)
    if best is None:
        return None
    label, rho, x = best
    return Driver(parameter=label, spearman=rho, runs=len(records),
                  worse=(float(x[worse].min()), float(x[worse].max())),
                  rest=(float(x[~worse].min()), float(x[~worse].max())) if (~worse).any() else None,
                  unit=table[0][label][1])


def axis_verdicts(ctx: StudyContext, records: Sequence[RunRecord],
                  p5: dict[str, float | None], nominal: RunRecord | None = None,
                  attributions: dict[str, Attribution] | None = None) -> list[AxisVerdict]:
    """Each disturbed axis's :class:`AxisVerdict`, in :data:`~vdva_design.design.AXES` order.

    ``p5``: axis → the 5th percentile of its attenuation over the bounded runs (dB), as
    :func:`vdva_design.pipeline.robust_results.summarize` computes it. ``nominal``: the run
    with nothing drawn (:func:`vdva_design.pipeline.robust_study.run_nominal`), whose
    attenuation says whether the design misses the target before any spread.
    ``attributions``: :func:`attribute`'s, when flown.
    """
    attributions = attributions or {}
    target = ctx.spec.attenuation_target
    out = []
    for a in AXES:
        if not any(d.axis == a for d in ctx.scenario.disturbances):
            continue
        runs = [r for r in records if r.axes[a].bounded and r.axes[a].attenuation_db is not None]
        if not runs and any(r.axes[a].bounded for r in records):
            continue             # no attenuation defined (a disturbance absent from the window)
        att = [r.axes[a].attenuation_db for r in runs]
        below = [v < target for v in att]
        driver = None
        if p5.get(a) is not None and p5[a] < target:
            driver = _driver(ctx, runs, a, att, below)
        nom = None if nominal is None else nominal.axes[a].attenuation_db
        out.append(AxisVerdict(axis=a, p5=p5.get(a), target=target, runs=len(runs),
                               below=int(sum(below)), driver=driver, nominal=nom,
                               attribution=attributions.get(a)))
    return out


def divergence_driver(ctx: StudyContext, records: Sequence[RunRecord]) -> Driver | None:
    """The drawn parameter that goes with the runs not bounded on every axis (None: too few
    of them, or of the others)."""
    lost = [not r.bounded for r in records]
    return _driver(ctx, records, None, [float(v) for v in lost], lost)
