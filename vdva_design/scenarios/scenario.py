"""The :class:`Scenario` value and what it evaluates to: references, disturbances, noise.

A scenario holds everything a closed-loop run needs besides the design: the planned
references of the offline axes x, y, z, ψ (the φ, θ references are computed online,
Eqs. 15–16), the harmonic disturbances of Eq. 3, the sensor noise of Eq. 23, the
initial state, the duration and the integration step. Units: s, m, rad, N, N·m.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np
import sympy as sp

from vdva_design.design import AXES
from vdva_design.scenarios.moving import FrequencyStep, Ramp, Sweep, frequency_text, phase_values
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.references import TIME, AxisReference, segment_text

__all__ = [
    "REFERENCE_AXES",
    "Disturbance",
    "ExpectedFailure",
    "Noise",
    "Scenario",
    "describe_plant",
    "describe_scenario",
    "disturbance_values",
    "noise_samples",
    "reference_expressions",
    "reference_values",
]

#: Axes whose references are planned offline (φ*, θ* come from Eqs. 15–16).
REFERENCE_AXES: tuple[str, ...] = ("x", "y", "z", "psi")


@dataclass(frozen=True)
class Disturbance:
    """A harmonic disturbance of Eq. 3: A·sin(Ω t + phase) for t > ``start``.

    With a ``frequency`` profile its frequency moves: A·sin θ(t), θ the exact integral of
    the instantaneous frequency, equal to Ω t + phase until the profile begins
    (:mod:`vdva_design.scenarios.moving`).

    Attributes
    ----------
    axis : str
        Where it acts: a force f_x, f_y, f_z (N) on ``"x"``, ``"y"``, ``"z"``, a
        torque τ_φd, τ_θd, τ_ψd (N·m) on ``"phi"``, ``"theta"``, ``"psi"``.
    amplitude : float
        N or N·m.
    omega : float
        rad/s.
    start : float
        The disturbance is zero for t ≤ start (the paper's "for t > 20 s"), s.
    phase : float
        rad; t is absolute time (sin(5t), not sin(5(t − 20))).
    frequency : Ramp, FrequencyStep, Sweep or None
        How Ω moves (:mod:`vdva_design.scenarios.moving`); None: fixed at ``omega``.
    """

    axis: str
    amplitude: float
    omega: float
    start: float = 0.0
    phase: float = 0.0
    frequency: Ramp | FrequencyStep | Sweep | None = None


@dataclass(frozen=True)
class ExpectedFailure:
    """A failure a scenario declares expected, with its reason (the verdict lists it apart).

    A scenario that exists to show a failure — the paper's published gains short of a
    check, a disturbance beyond what the rotors can answer — declares it so the run's
    verdict (:mod:`vdva_design.analysis.verdict`) lists it as expected, never hidden and
    never counted as a pass.

    Attributes
    ----------
    match : str
        A failure is expected when this text occurs in its message (case-sensitive).
    reason : str
        One sentence: why the failure is expected, and what the run still shows.
    """

    match: str
    reason: str

    def covers(self, message: str) -> bool:
        """True iff :attr:`match` occurs in ``message``."""
        return self.match in message


@dataclass(frozen=True)
class Noise:
    """Sensor noise of Eq. 23: γ_n = γ + Γ[U(0,1) + sign(N(0,1)) − 0.5].

    One sample per controller evaluation (every integration step in continuous
    mode, every controller period in sampled mode), held in between.

    Attributes
    ----------
    amplitude : float
        Γ, rad on the angles (m if put on a position axis).
    axes : tuple of str
        Measured pose components that get noise (the paper: φ, θ, ψ).
    seed : int
        Seed of :func:`numpy.random.default_rng`; a run is reproducible from it.
    """

    amplitude: float = 0.25
    axes: tuple[str, ...] = ("phi", "theta", "psi")
    seed: int = 23


@dataclass(frozen=True)
class Scenario:
    """One closed-loop experiment.

    Attributes
    ----------
    name : str
    description : str
    design : str or None
        The design preset it runs on (``"paper"``, ``"paper-2"``); ``None``: the
        caller's. An explicit CONFIG replaces it (see :func:`vdva_design.sim.simulate.scenario_design`).
    absorbers : bool
        ``False`` removes every absorber from the design (case 2.2).
    duration : float
        s.
    step : float
        Integration step, s (1 ms as the paper's Section 4).
    references : tuple of AxisReference
        x*, y*, z*, ψ*; a missing axis is held at 0.
    disturbances : tuple of Disturbance
    noise : Noise or None
    initial_pose : tuple of 6 float or None
        (x, y, z, φ, θ, ψ) at t = 0 in m and rad; ``None``: the references at t = 0
        (φ = θ = 0).
    initial_rates : tuple of 6 float
        m/s and rad/s.
    metrics_window : tuple of 2 float or None
        [t0, t1] in s for the metrics; ``None``: the last 5 s (or the whole run if shorter).
    plant : PlantSpec or None
        The plant it flies (:mod:`vdva_design.scenarios.plant`); ``None``: the CONFIG's
        ``[plant]`` table when run from a CONFIG, else the ideal plant (Eq. 3 with the
        design's parameters).
    expected_failures : tuple of ExpectedFailure
        Failures this scenario exists to show, each with its reason (none by default).
    """

    name: str
    description: str = ""
    design: str | None = None
    absorbers: bool = True
    duration: float = 40.0
    step: float = 1e-3
    references: tuple[AxisReference, ...] = ()
    disturbances: tuple[Disturbance, ...] = ()
    noise: Noise | None = None
    initial_pose: tuple[float, ...] | None = None
    initial_rates: tuple[float, ...] = (0.0,) * 6
    metrics_window: tuple[float, float] | None = None
    plant: PlantSpec | None = None
    expected_failures: tuple[ExpectedFailure, ...] = ()

    def reference(self, axis: str) -> AxisReference:
        """The :class:`AxisReference` of ``axis`` (held at 0 when not given)."""
        for ref in self.references:
            if ref.axis == axis:
                return ref
        return AxisReference(axis)

    def window(self) -> tuple[float, float]:
        """The metrics window [t0, t1], s."""
        if self.metrics_window is not None:
            return self.metrics_window
        return (max(0.0, self.duration - 5.0), self.duration)

    def initial_state(self) -> np.ndarray:
        """The plant state (pose, rates) at t = 0, 12 entries."""
        return np.array(_initial_state(self))


# --------------------------------------------------------------------------- evaluation

@lru_cache(maxsize=64)
def _initial_state(scenario: Scenario) -> tuple[float, ...]:
    if scenario.initial_pose is not None:
        pose = [float(v) for v in scenario.initial_pose]
    else:
        r = reference_values(scenario, [0.0])[:, 0]
        pose = [float(r[0]), float(r[3]), float(r[6]), 0.0, 0.0, float(r[9])]
    return (*pose, *(float(v) for v in scenario.initial_rates))


def reference_expressions(scenario: Scenario) -> tuple[sp.Expr, ...]:
    """(x*, ẋ*, ẍ*, y*, …, ψ*, ψ̇*, ψ̈*) as SymPy expressions of ``TIME``.

    The derivatives are SymPy's (segment by segment), which is how Table 2's
    sign slips are avoided. Memoised by the references alone (a study's scenarios, the
    loop's structure and the initial state share one derivation).
    """
    return _reference_expressions(_axis_references(scenario))


def _axis_references(scenario: Scenario) -> tuple[AxisReference, ...]:
    """The :class:`AxisReference` of every axis of :data:`REFERENCE_AXES`: the memo key."""
    return tuple(scenario.reference(axis) for axis in REFERENCE_AXES)


@lru_cache(maxsize=64)
def _reference_expressions(references: tuple[AxisReference, ...]) -> tuple[sp.Expr, ...]:
    out = []
    for ref in references:
        out += ref.derivatives(TIME, 2)
    return tuple(out)


@lru_cache(maxsize=64)
def _reference_function(references: tuple[AxisReference, ...]):
    return sp.lambdify(TIME, list(_reference_expressions(references)), modules="numpy")


def reference_values(scenario: Scenario, t) -> np.ndarray:
    """References on times ``t`` (s): array (12, len(t)) in the controller's ``r`` order."""
    t = np.asarray(t, dtype=float)
    vals = _reference_function(_axis_references(scenario))(t)
    return np.vstack([np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in vals])


def disturbance_values(scenario: Scenario, t) -> np.ndarray:
    """(f_x, f_y, f_z, τ_φd, τ_θd, τ_ψd) on times ``t`` (s): array (6, len(t)), N and N·m."""
    t = np.asarray(t, dtype=float)
    out = np.zeros((6, t.size))
    for d in scenario.disturbances:
        theta = (d.omega * t + d.phase if d.frequency is None
                 else phase_values(d.frequency, d.omega, d.phase, t))
        out[AXES.index(d.axis)] += np.where(t > d.start, d.amplitude * np.sin(theta), 0.0)
    return out


def noise_samples(scenario: Scenario, count: int) -> np.ndarray:
    """Eq. 23 noise on the measured pose: array (6, count), seeded, zero without noise."""
    out = np.zeros((6, count))
    nz = scenario.noise
    if nz is None or nz.amplitude == 0.0:
        return out
    rng = np.random.default_rng(nz.seed)
    uniform = rng.random((len(nz.axes), count))
    normal = rng.standard_normal((len(nz.axes), count))
    vals = nz.amplitude * (uniform + np.sign(normal) - 0.5)
    for row, axis in zip(vals, nz.axes, strict=True):
        out[AXES.index(axis)] = row
    return out


# --------------------------------------------------------------------------- description

def describe_plant(plant: PlantSpec) -> str:
    """One line naming ``plant``'s model and every field that differs from the default.

    Examples
    --------
    >>> describe_plant(PlantSpec("rigid-body", mass_error=0.1, delay_samples=2))
    'rigid-body (mass_error = 0.1, delay_samples = 2)'
    >>> describe_plant(PlantSpec())
    'ideal'
    """
    default = PlantSpec(plant.model)
    diff = [f"{f.name} = {_plain(getattr(plant, f.name))}" for f in fields(PlantSpec)
            if f.name != "model" and getattr(plant, f.name) != getattr(default, f.name)]
    return plant.model + (f" ({', '.join(diff)})" if diff else "")


def _plain(value) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def describe_scenario(scenario: Scenario) -> str:
    """A Markdown table of every field of ``scenario``, for reports.

    Examples
    --------
    >>> from vdva_design.scenarios.presets import PRESETS
    >>> print(describe_scenario(PRESETS["paper-2.4"]).splitlines()[2])
    | design | paper-2 |
    """
    label = {"x": "x* (m)", "y": "y* (m)", "z": "z* (m)", "psi": "ψ* (rad)"}
    rows = [("design", scenario.design or "(the caller's)"),
            ("absorbers", "on" if scenario.absorbers else "removed"),
            ("duration, step", f"{scenario.duration:g} s, {scenario.step * 1e3:g} ms (RK4)")]
    for axis in REFERENCE_AXES:
        segs = scenario.reference(axis).segments
        parts = []
        for k, seg in enumerate(segs):
            text = segment_text(seg)
            parts.append(text if k == 0 else f"from {seg.start:.4g} s: {text}")
        rows.append((label[axis], "; ".join(parts)))
    rows.append(("φ*, θ*", "online, Eqs. 15–16"))
    if scenario.disturbances:
        dist = [f"{d.axis}: {d.amplitude:g}·sin({d.omega:g} t"
                + (f" + {d.phase:g}" if d.phase else "") + f") for t > {d.start:g} s"
                + ("" if d.frequency is None else f", Ω moving: {frequency_text(d.frequency)}")
                for d in scenario.disturbances]
        rows.append(("disturbances (N, N·m)", "; ".join(dist)))
    else:
        rows.append(("disturbances", "none"))
    nz = scenario.noise
    rows.append(("noise (Eq. 23)", "none" if nz is None else
                 f"Γ = {nz.amplitude:g} on {', '.join(nz.axes)}, seed {nz.seed}, one sample "
                 "per controller evaluation"))
    x0 = scenario.initial_state()
    rows.append(("initial pose", "the references at t = 0" if scenario.initial_pose is None
                 else ", ".join(f"{v:g}" for v in x0[:6])))
    t0, t1 = scenario.window()
    rows.append(("metrics window", f"[{t0:g}, {t1:g}] s"))
    if scenario.plant is not None:      # absent: the ideal plant (the committed reports)
        rows.append(("plant", describe_plant(scenario.plant)))
    lines = [f"| {scenario.name} | {scenario.description} |", "| --- | --- |"]
    lines += [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(lines)
