"""One resolution of a CONFIG to the design every command uses, and its fingerprint.

A CONFIG (a TOML file, a preset name, or nothing) is read by
:func:`vdva_design.config.resolve_design`, then tuned by its ``[tuning]`` table
(:func:`vdva_design.tuning.options.tuning_options` + :func:`vdva_design.tuning.tune.tune`), the
method overridable (``vdva design --method``). Every command — ``design``,
``derive``, ``simulate``, ``codegen``, ``report``, ``build`` — works on the TUNED
design this returns, so they all describe, check, simulate and generate the same
gains. A preset or no CONFIG has no ``[tuning]`` table and resolves with the method
``paper`` (the paper's gains, Eq. 22).

The fingerprint (:func:`design_fingerprint`) names a design in every artifact: the
C header, ``design.json``, ``design.toml``, every ``metrics.json``, the report and
``vdva design``'s output. Equal fingerprints mean equal designs to 12 significant
digits.

Examples
--------
>>> r = resolve(None)
>>> r.tuning.method, r.config_given, r.design.axes["x"].beta0     # Eq. 22: ω_n² = 25
('paper', False, 25.0)
>>> r.fingerprint == design_fingerprint(r.design)
True
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from vdva_design.config import design_to_dict, resolve_design
from vdva_design.design import AXES, PRESETS, ConfigError, Design
from vdva_design.scenarios.scenario import Scenario
from vdva_design.tuning.options import tuning_options
from vdva_design.tuning.result import TuningResult
from vdva_design.tuning.tune import tune

__all__ = [
    "FINGERPRINT_DIGITS",
    "ResolvedDesign",
    "design_fingerprint",
    "design_gains",
    "resolve",
    "resolve_loaded",
    "resolve_preset",
    "resolve_scenario",
]

#: Significant digits of every number hashed by :func:`design_fingerprint`.
FINGERPRINT_DIGITS = 12


@dataclass(frozen=True)
class ResolvedDesign:
    """A CONFIG resolved to the design every command uses.

    Attributes
    ----------
    design : Design
        The TUNED design (gains and absorbers as the ``[tuning]`` method chose them).
    tuning : TuningResult
        What tuning did per axis (method, notes, bounds, residuals).
    raw : dict
        The parsed TOML (empty for a preset or no CONFIG), for the tables of other
        stages (``[scenarios]``, ``[build]``, ``[tuning]``).
    fingerprint : str
        :func:`design_fingerprint` of ``design``.
    config_given : bool
        A CONFIG (file or preset) was given. Without one, each paper scenario runs
        the preset design it names (:func:`resolve_scenario`).
    """

    design: Design
    tuning: TuningResult
    raw: dict
    fingerprint: str
    config_given: bool

    @property
    def method(self) -> str:
        """The tuning method applied: ``paper``, ``place`` or ``optimal``."""
        return self.tuning.method


def _canonical(obj: Any) -> Any:
    """``obj`` with every number as a string of :data:`FINGERPRINT_DIGITS` significant digits."""
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, int | float):
        x = float(obj)
        return format(0.0 if x == 0.0 else x, f".{FINGERPRINT_DIGITS}g")
    if isinstance(obj, Mapping):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_canonical(v) for v in obj]
    raise TypeError(f"cannot fingerprint a {type(obj).__name__}")


def design_fingerprint(design: Design) -> str:
    """The first 12 hex digits of the SHA-256 of the design's canonical JSON.

    The JSON is :func:`vdva_design.config.design_to_dict` with sorted keys and every
    number (int or float, −0 as 0) written with 12 significant digits, so last-bit
    differences between machines do not change it; it holds no time stamp or path.

    Examples
    --------
    >>> from vdva_design.design import AxisLoop, paper_design
    >>> d = paper_design()
    >>> fp = design_fingerprint(d)
    >>> len(fp), set(fp) <= set("0123456789abcdef")
    (12, True)
    >>> x = d.axes["x"]
    >>> nudged = d.with_axes({**d.axes, "x": AxisLoop(x.beta0 * (1 + 1e-15), x.beta1, x.absorbers)})
    >>> design_fingerprint(nudged) == fp                  # a last-bit difference
    True
    >>> stiffer = d.with_axes({**d.axes, "x": AxisLoop(26.0, x.beta1, x.absorbers)})
    >>> design_fingerprint(stiffer) == fp
    False
    >>> design_fingerprint(paper_design(2)) == fp         # scenario 2's absorbers
    False
    """
    text = json.dumps(_canonical(design_to_dict(design)), sort_keys=True, ensure_ascii=True,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode("ascii")).hexdigest()[:12]


def design_gains(design: Design) -> dict[str, dict]:
    """Per axis: β0, β1 and the absorbers (Ω rad/s, m_a, k_a = m_a Ω²) of ``design``, JSON-ready.

    Units: β0 N/m or N·m/rad, β1 N·s/m or N·m·s/rad, m_a kg or kg·m², k_a N/m or N·m/rad.
    """
    return {a: {"beta0": design.axes[a].beta0, "beta1": design.axes[a].beta1,
                "absorbers": [{"omega": ab.omega, "mass": ab.mass, "stiffness": ab.stiffness}
                              for ab in design.axes[a].absorbers]}
            for a in AXES}


def resolve_loaded(design: Design, raw: Mapping, *, method: str | None = None,
                   config_given: bool = True) -> ResolvedDesign:
    """Tune an already-read ``design`` by the ``[tuning]`` table of ``raw`` (``method`` overrides).

    Raises
    ------
    ConfigError
        A bad ``[tuning]`` table or method (see :func:`vdva_design.tuning.options.tuning_options`).
    """
    raw = dict(raw)
    options = tuning_options(raw.get("tuning"))
    if method is not None:
        options["method"] = method
    result = tune(design, **options)
    return ResolvedDesign(design=result.design, tuning=result, raw=raw,
                          fingerprint=design_fingerprint(result.design), config_given=config_given)


def resolve(spec: str | Path | None, *, method: str | None = None) -> ResolvedDesign:
    """Resolve a CONFIG argument (``None``, a preset name or a TOML path) to its tuned design.

    Parameters
    ----------
    spec : str, Path or None
        ``None``: the paper's design; a preset name (``paper``, ``paper-2``); a TOML path.
    method : {"paper", "place", "optimal"}, optional
        Overrides the config's ``[tuning] method`` (default: it, else ``paper``).

    Returns
    -------
    ResolvedDesign

    Raises
    ------
    ConfigError
        Bad input anywhere in the config or its ``[tuning]`` table.
    """
    if method is None and (spec is None or (str(spec) in PRESETS and not Path(spec).is_file())):
        resolved = resolve_preset("paper" if spec is None else str(spec))
        return replace(resolved, config_given=spec is not None)
    design, raw = resolve_design(spec, method=method)
    return resolve_loaded(design, raw, method=method, config_given=spec is not None)


@functools.cache
def _preset(name: str) -> ResolvedDesign:
    design, raw = resolve_design(name)
    return resolve_loaded(design, raw, config_given=False)


def resolve_preset(name: str) -> ResolvedDesign:
    """A preset design (``paper``, ``paper-2``) resolved with the method ``paper``; cached."""
    if name not in PRESETS:
        raise ConfigError("design", f"unknown design preset {name!r}; allowed: {', '.join(PRESETS)}")
    return replace(_preset(name), raw={})


def resolve_scenario(scenario: Scenario, resolved: ResolvedDesign | None = None) -> ResolvedDesign:
    """The resolved design a scenario runs on.

    With a CONFIG (``resolved.config_given``) every scenario runs CONFIG's design;
    otherwise the preset the scenario names (scenario 2: ``paper-2``, absorbers at its
    disturbance frequencies), or the paper's design when it names none — resolved
    through :func:`resolve_preset`, the same path as ``vdva design PRESET``.

    Raises
    ------
    ConfigError
        ``scenarios.NAME.design`` names no preset.
    """
    if resolved is not None and resolved.config_given:
        return resolved
    name = scenario.design or "paper"
    if name not in PRESETS:
        raise ConfigError(f"scenarios.{scenario.name}.design",
                          f"unknown design preset {name!r}; allowed: {', '.join(PRESETS)}")
    return resolve_preset(name)
