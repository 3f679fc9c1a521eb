"""Simulation scenarios as data: references, disturbances, noise, initial state, duration.

A :class:`Scenario` holds everything a closed-loop run needs besides the design:
the planned references of the offline axes x, y, z, ψ (the φ, θ references are
computed online, Eqs. 15–16), the harmonic disturbances of Eq. 3, the sensor
noise of Eq. 23, the initial state, the duration and the integration step.
The built-in presets reproduce the paper's Section 4; every choice the paper
leaves open is a named field (see :data:`PRESETS` and DESIGN.md, "Gaps and errata").

References are piecewise, built from the segments of :mod:`vdva_design.references`
(re-exported here): :class:`Constant`, :class:`Bezier` (Eqs. 19–20 with the
corrected polynomial), :class:`Cosine` (Eq. 21) and :class:`Lissajous` (Table 2).
Their first and second derivatives are derived by SymPy, never typed by hand.

A user's scenario is a ``[scenarios.NAME]`` table of the CONFIG (see
:func:`scenario_from_dict`), e.g.::

    [scenarios.gusty-hover]
    base = "paper-1"              # start from a preset (optional)
    design = "config"             # run CONFIG's design (or a preset: "paper", "paper-2")
    duration = 30.0               # s
    step = 0.001                  # s, RK4 step
    metrics_window = [25.0, 30.0] # s
    references.z = [{kind = "bezier", initial = 0.0, final = 5.0, t1 = 1.0, t2 = 6.0}]
    references.psi = [{kind = "constant", value = 0.0},
                      {kind = "cosine", amplitude = 0.2, omega = 0.5, start = 10.0}]
    disturbances = [{axis = "x", amplitude = 0.5, omega = 7.0, start = 12.0},
                    {axis = "psi", amplitude = 0.2, omega = 40.0, start = 15.0, phase = 0.0}]
    noise = {amplitude = 0.01, axes = ["phi", "theta"], seed = 1}

Examples
--------
>>> s = get_scenario("paper-2.3")
>>> s.design, s.absorbers, s.duration
('paper-2', True, 40.0)
>>> r = reference_values(s, [0.0, 30.0])        # x*, ẋ*, ẍ*, y*, …, ψ̈* (12 rows)
>>> r.shape
(12, 2)
>>> bezier_polynomial(1), bezier_polynomial(sp.Rational(1, 2))      # not symmetric
(1, 319/512)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from functools import lru_cache
from typing import Any

import numpy as np
import sympy as sp

from .config import AXES, ConfigError, reject_unknown_keys
from .references import (
    SEGMENT_KINDS,
    TIME,
    AxisReference,
    Bezier,
    Constant,
    Cosine,
    Lissajous,
    bezier_polynomial,
    segment_text,
)

__all__ = [
    "PRESETS",
    "REFERENCE_AXES",
    "TIME",
    "AxisReference",
    "Bezier",
    "Constant",
    "Cosine",
    "Disturbance",
    "Lissajous",
    "Noise",
    "Scenario",
    "bezier_polynomial",
    "describe_scenario",
    "disturbance_values",
    "get_scenario",
    "list_scenarios",
    "noise_samples",
    "reference_expressions",
    "reference_values",
    "scenario_from_dict",
    "scenarios_from_config",
    "validate_scenario",
]

#: Axes whose references are planned offline (φ*, θ* come from Eqs. 15–16).
REFERENCE_AXES: tuple[str, ...] = ("x", "y", "z", "psi")


@dataclass(frozen=True)
class Disturbance:
    """A harmonic disturbance of Eq. 3: A·sin(Ω t + phase) for t > ``start``.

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
    """

    axis: str
    amplitude: float
    omega: float
    start: float = 0.0
    phase: float = 0.0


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
        caller's. An explicit CONFIG replaces it (see :func:`vdva_design.simulate.scenario_design`).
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


@lru_cache(maxsize=64)
def reference_expressions(scenario: Scenario) -> tuple[sp.Expr, ...]:
    """(x*, ẋ*, ẍ*, y*, …, ψ*, ψ̇*, ψ̈*) as SymPy expressions of ``TIME``.

    The derivatives are SymPy's (segment by segment), which is how Table 2's
    sign slips are avoided.
    """
    out = []
    for axis in REFERENCE_AXES:
        out += scenario.reference(axis).derivatives(TIME, 2)
    return tuple(out)


@lru_cache(maxsize=64)
def _reference_function(scenario: Scenario):
    return sp.lambdify(TIME, list(reference_expressions(scenario)), modules="numpy")


def reference_values(scenario: Scenario, t) -> np.ndarray:
    """References on times ``t`` (s): array (12, len(t)) in the controller's ``r`` order."""
    t = np.asarray(t, dtype=float)
    vals = _reference_function(scenario)(t)
    return np.vstack([np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in vals])


def disturbance_values(scenario: Scenario, t) -> np.ndarray:
    """(f_x, f_y, f_z, τ_φd, τ_θd, τ_ψd) on times ``t`` (s): array (6, len(t)), N and N·m."""
    t = np.asarray(t, dtype=float)
    out = np.zeros((6, t.size))
    for d in scenario.disturbances:
        out[AXES.index(d.axis)] += np.where(t > d.start,
                                            d.amplitude * np.sin(d.omega * t + d.phase), 0.0)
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

def describe_scenario(scenario: Scenario) -> str:
    """A Markdown table of every field of ``scenario``, for reports.

    Examples
    --------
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
    lines = [f"| {scenario.name} | {scenario.description} |", "| --- | --- |"]
    lines += [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(lines)


# --------------------------------------------------------------------------- presets

#: Scenario 1 timings the paper leaves vague ("in 10 and 15 s", "near 19 s"):
#: z rises on [1, 7] s; x reaches 5 m at 10 s and y 6 m at 15 s, both starting
#: at 7 s; ψ goes 0.5 → 0 on [7, 6π] s, where 0.5 cos(0.25 t) = 0, then Eq. 21.
_S1_YAW_SWITCH = 6.0 * math.pi


def _scenario_1(name: str, disturbed: bool) -> Scenario:
    refs = (
        AxisReference("x", (Bezier(0.0, 5.0, 7.0, 10.0),)),
        AxisReference("y", (Bezier(0.0, 6.0, 7.0, 15.0),)),
        AxisReference("z", (Bezier(0.0, 10.0, 1.0, 7.0),)),
        AxisReference("psi", (Bezier(0.5, 0.0, 7.0, _S1_YAW_SWITCH),
                              Cosine(0.5, 0.25, start=_S1_YAW_SWITCH))),
    )
    dist = ()
    if disturbed:   # Section 4.1; forces from t > 20 s (DESIGN.md)
        dist = (Disturbance("x", 1.0, 5.0, 20.0), Disturbance("y", 1.0, 5.0, 20.0),
                Disturbance("z", 1.0, 20.0, 20.0), Disturbance("phi", 0.3, 100.0, 5.0),
                Disturbance("theta", 0.3, 80.0, 20.0), Disturbance("psi", 1.0, 30.0, 16.0))
    desc = ("Scenario 1 (Section 4.1): hover, " +
            ("with the harmonic forces and torques of Figs. 6–7" if disturbed
             else "no disturbance (Figs. 3–5)"))
    return Scenario(name=name, description=desc, design="paper", references=refs,
                    disturbances=dist)


_S2_DISTURBANCES = (   # Section 4.2.2
    Disturbance("x", 0.5, 5.0, 20.0), Disturbance("y", 0.5, 5.0, 20.0),
    Disturbance("z", 1.0, 10.0, 20.0), Disturbance("phi", 0.3, 30.0, 5.0),
    Disturbance("theta", 0.5, 50.0, 20.0), Disturbance("psi", 1.0, 40.0, 16.0),
)


def _scenario_2(case: int) -> Scenario:
    refs = (
        AxisReference("x", (Constant(0.0), Lissajous(component="cos"))),
        AxisReference("y", (Constant(0.0), Lissajous(component="sin"))),
        AxisReference("z", (Bezier(0.0, 10.0, 1.0, 7.0),)),
        AxisReference("psi", (Bezier(0.0, 0.72, 1.0, 7.0),)),
    )
    text = {1: "unperturbed (Figs. 8–10)", 2: "disturbed, absorbers off (Figs. 11–13)",
            3: "disturbed, absorbers on (Figs. 14–18)",
            4: "disturbed, absorbers on, noisy angles, Eq. 23 (Fig. 19)"}[case]
    return Scenario(name=f"paper-2.{case}",
                    description="Scenario 2 (Section 4.2), Lissajous tracking, "
                                f"case 2.{case}: {text}",
                    design="paper-2", absorbers=case != 2, references=refs,
                    disturbances=() if case == 1 else _S2_DISTURBANCES,
                    noise=Noise() if case == 4 else None)


#: Built-in scenarios by name.
PRESETS: dict[str, Scenario] = {
    "paper-1": _scenario_1("paper-1", False),
    "paper-1-disturbed": _scenario_1("paper-1-disturbed", True),
    **{f"paper-2.{k}": _scenario_2(k) for k in (1, 2, 3, 4)},
}


# --------------------------------------------------------------------------- validation

def _finite(where: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(where, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(where, f"must be finite, got {value!r}")
    if positive and value <= 0.0:
        raise ConfigError(where, f"must be > 0, got {value:g}")
    if nonneg and value < 0.0:
        raise ConfigError(where, f"must be ≥ 0, got {value:g}")
    return value


def validate_scenario(s: Scenario, where: str | None = None) -> Scenario:
    """Check every field of ``s``; raise :class:`ConfigError` naming the first bad one.

    Duration and step > 0 and finite, step ≤ duration; every amplitude, time and
    frequency finite; Bézier t1 < t2; segment starts increasing; references only
    on x, y, z, ψ; disturbances on one of the six axes; metrics window inside
    [0, duration].

    Returns
    -------
    Scenario
        The same scenario, for chaining.
    """
    w = where or f"scenarios.{s.name}"
    duration = _finite(f"{w}.duration", s.duration, positive=True)
    step = _finite(f"{w}.step", s.step, positive=True)
    if step > duration:
        raise ConfigError(f"{w}.step", f"{step:g} s is larger than the duration {duration:g} s")
    if s.design is not None and not isinstance(s.design, str):
        raise ConfigError(f"{w}.design", f"must be a design preset name, got {s.design!r}")
    seen = set()
    for ref in s.references:
        if ref.axis not in REFERENCE_AXES:
            raise ConfigError(f"{w}.references.{ref.axis}",
                              "no planned reference on this axis; allowed: "
                              f"{', '.join(REFERENCE_AXES)}"
                              " (φ*, θ* are computed online, Eqs. 15–16)")
        if ref.axis in seen:
            raise ConfigError(f"{w}.references.{ref.axis}", "given twice")
        seen.add(ref.axis)
        if not ref.segments:
            raise ConfigError(f"{w}.references.{ref.axis}", "needs at least one segment")
        last = -math.inf
        for k, seg in enumerate(ref.segments):
            sw = f"{w}.references.{ref.axis}[{k}]"
            for f in fields(seg):
                if f.name != "component":
                    _finite(f"{sw}.{f.name}", getattr(seg, f.name))
            if seg.start <= last:
                raise ConfigError(f"{sw}.start", "segment starts must increase")
            last = seg.start
            if isinstance(seg, Bezier) and not seg.t1 < seg.t2:
                raise ConfigError(f"{sw}.t2", f"must be > t1 = {seg.t1:g} s, got {seg.t2:g}")
            if isinstance(seg, Lissajous) and seg.component not in ("cos", "sin"):
                raise ConfigError(f"{sw}.component",
                                  f"must be 'cos' or 'sin', got {seg.component!r}")
    for k, d in enumerate(s.disturbances):
        dw = f"{w}.disturbances[{k}]"
        if d.axis not in AXES:
            raise ConfigError(f"{dw}.axis", f"must be one of {', '.join(AXES)}, got {d.axis!r}")
        _finite(f"{dw}.amplitude", d.amplitude)
        _finite(f"{dw}.omega", d.omega, nonneg=True)
        _finite(f"{dw}.start", d.start)
        _finite(f"{dw}.phase", d.phase)
    if s.noise is not None:
        _finite(f"{w}.noise.amplitude", s.noise.amplitude, nonneg=True)
        if isinstance(s.noise.seed, bool) or not isinstance(s.noise.seed, int) or s.noise.seed < 0:
            raise ConfigError(f"{w}.noise.seed", f"must be an integer ≥ 0, got {s.noise.seed!r}")
        for a in s.noise.axes:
            if a not in AXES:
                raise ConfigError(f"{w}.noise.axes",
                                  f"unknown axis {a!r}; allowed: {', '.join(AXES)}")
    for name, vec in (("initial_pose", s.initial_pose), ("initial_rates", s.initial_rates)):
        if vec is None:
            continue
        if len(vec) != 6:
            raise ConfigError(f"{w}.{name}", "must be six numbers (x, y, z, phi, theta, psi)")
        for a, val in zip(AXES, vec, strict=True):
            _finite(f"{w}.{name}.{a}", val)
    pose = s.initial_pose
    if pose is not None and max(abs(pose[3]), abs(pose[4])) >= math.pi / 2:
        raise ConfigError(f"{w}.initial_pose", "|phi| and |theta| must be < π/2")
    if s.metrics_window is not None:
        if len(s.metrics_window) != 2:
            raise ConfigError(f"{w}.metrics_window", "must be [t0, t1] in s")
        t0, t1 = (_finite(f"{w}.metrics_window", v) for v in s.metrics_window)
        if not 0.0 <= t0 < t1 <= duration:
            raise ConfigError(f"{w}.metrics_window",
                              f"must satisfy 0 ≤ t0 < t1 ≤ duration = {duration:g} s, "
                              f"got [{t0:g}, {t1:g}]")
    return s


# --------------------------------------------------------------------------- TOML

_SCENARIO_KEYS = {f.name for f in fields(Scenario)} | {"base"}


def _segment_from_dict(data: Any, where: str):
    if not isinstance(data, Mapping):
        raise ConfigError(where, "must be a table {kind = ..., ...}")
    data = dict(data)
    kind = data.pop("kind", None)
    if kind not in SEGMENT_KINDS:
        raise ConfigError(f"{where}.kind",
                          f"must be one of {', '.join(SEGMENT_KINDS)}, got {kind!r}")
    cls = SEGMENT_KINDS[kind]
    allowed = {f.name for f in fields(cls)}
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{where}.{key}",
                              f"unknown key for {kind}; allowed: {', '.join(sorted(allowed))}")
    try:
        return cls(**data)
    except TypeError:
        missing = [f.name for f in fields(cls) if f.name not in data]
        raise ConfigError(f"{where}.{missing[0] if missing else kind}", "is required") from None


def scenario_from_dict(name: str, data: Mapping[str, Any], *,
                       base: Scenario | None = None) -> Scenario:
    """Build and validate a :class:`Scenario` from a ``[scenarios.NAME]`` TOML table.

    Keys are the :class:`Scenario` fields plus ``base`` (a preset to start from).
    ``references`` maps an axis to a list of segment tables with a ``kind``
    (``constant``, ``bezier``, ``cosine``, ``lissajous``); ``disturbances`` is a
    list of {axis, amplitude, omega, start, phase}; ``noise`` a table
    {amplitude, axes, seed} (or ``false``).

    Examples
    --------
    >>> s = scenario_from_dict("hop", {"base": "paper-1", "duration": 8.0,
    ...     "references": {"z": [{"kind": "bezier", "initial": 0, "final": 2, "t1": 1, "t2": 3}]}})
    >>> s.duration, s.reference("z").segments[0].final, s.reference("x").segments[0].final
    (8.0, 2, 5.0)
    """
    w = f"scenarios.{name}"
    if not isinstance(data, Mapping):
        raise ConfigError(w, "must be a table")
    reject_unknown_keys(data, _SCENARIO_KEYS, w)
    if "base" in data:
        if data["base"] not in PRESETS:
            raise ConfigError(f"{w}.base", f"unknown scenario {data['base']!r}; "
                              f"presets: {', '.join(PRESETS)}")
        base = PRESETS[data["base"]]
    changes: dict[str, Any] = {"name": name}
    if "base" in data:
        changes["description"] = f"based on {data['base']}: {base.description}"
    base = base or Scenario(name=name, design=None)
    for key in ("description", "design", "absorbers", "duration", "step"):
        if key in data:
            changes[key] = data[key]
    if "design" in data and data["design"] in ("config", ""):
        changes["design"] = None
    if "absorbers" in data and not isinstance(data["absorbers"], bool):
        raise ConfigError(f"{w}.absorbers", "must be true or false")
    if "references" in data:
        refs_raw = data["references"]
        if not isinstance(refs_raw, Mapping):
            raise ConfigError(f"{w}.references", "must be a table axis = [segments]")
        refs = {r.axis: r for r in base.references}
        for axis, segs in refs_raw.items():
            if isinstance(segs, Mapping):
                segs = [segs]
            if not isinstance(segs, list):
                raise ConfigError(f"{w}.references.{axis}", "must be a list of segment tables")
            refs[axis] = AxisReference(axis, tuple(
                _segment_from_dict(sg, f"{w}.references.{axis}[{k}]") for k, sg in enumerate(segs)))
        changes["references"] = tuple(refs.values())
    if "disturbances" in data:
        raw = data["disturbances"]
        if not isinstance(raw, list):
            raise ConfigError(f"{w}.disturbances", "must be a list of tables")
        dist = []
        allowed = {f.name for f in fields(Disturbance)}
        for k, d in enumerate(raw):
            dw = f"{w}.disturbances[{k}]"
            if not isinstance(d, Mapping):
                raise ConfigError(dw, "must be a table {axis, amplitude, omega, start, phase}")
            reject_unknown_keys(d, allowed, dw)
            for key in ("axis", "amplitude", "omega"):
                if key not in d:
                    raise ConfigError(f"{dw}.{key}", "is required")
            dist.append(Disturbance(**d))
        changes["disturbances"] = tuple(dist)
    if "noise" in data:
        raw = data["noise"]
        if raw is False:
            changes["noise"] = None
        elif isinstance(raw, Mapping):
            allowed = {f.name for f in fields(Noise)}
            reject_unknown_keys(raw, allowed, f"{w}.noise")
            kw = dict(raw)
            if "axes" in kw:
                if not isinstance(kw["axes"], list):
                    raise ConfigError(f"{w}.noise.axes", "must be a list of axis names")
                kw["axes"] = tuple(kw["axes"])
            changes["noise"] = Noise(**kw)
        else:
            raise ConfigError(f"{w}.noise", "must be a table {amplitude, axes, seed} or false")
    for key in ("initial_pose", "initial_rates", "metrics_window"):
        if key in data:
            if not isinstance(data[key], list):
                raise ConfigError(f"{w}.{key}", "must be a list of numbers")
            changes[key] = tuple(data[key])
    return validate_scenario(replace(base, **changes), w)


def scenarios_from_config(raw: Mapping[str, Any] | None) -> dict[str, Scenario]:
    """The user's scenarios of a parsed TOML config (its ``[scenarios.NAME]`` tables)."""
    table = (raw or {}).get("scenarios", {})
    if not isinstance(table, Mapping):
        raise ConfigError("scenarios", "must be a table of [scenarios.NAME] tables")
    return {name: scenario_from_dict(name, data) for name, data in table.items()}


def list_scenarios(raw: Mapping[str, Any] | None = None) -> dict[str, Scenario]:
    """Every scenario available: the presets, then (overriding) the config's own."""
    return {**PRESETS, **scenarios_from_config(raw)}


def get_scenario(name: str, raw: Mapping[str, Any] | None = None, **overrides) -> Scenario:
    """The scenario ``name`` (a preset or one of the config's), with field ``overrides``.

    Raises
    ------
    ConfigError
        Unknown name, or an override that makes the scenario invalid.
    """
    available = list_scenarios(raw)
    if name not in available:
        raise ConfigError("scenario",
                          f"unknown scenario {name!r}; available: {', '.join(available)}")
    s = available[name]
    changes = {k: v for k, v in overrides.items() if v is not None}
    if changes:
        s = replace(s, **changes)
    return validate_scenario(s, "scenario")
