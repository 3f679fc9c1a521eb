"""The TOML and dict form of a :class:`~vdva_design.design.Design`: read, write, resolve a name.

A CONFIG is a TOML file with the tables ``[vehicle]``, ``[controller]`` and one
``[axes.AXIS]`` per axis (gains as ``beta0``/``beta1`` or ``omega_n``/``zeta``, absorbers
as a list of ``{omega, mass}``, a moving one with ``source = "rotor"``, ``harmonic``,
``omega_min``, ``omega_max`` and optionally ``stiffness_law``, or ``source = "estimate"``,
``omega_min``, ``omega_max`` and optionally an ``estimator`` table); ``[scenarios]``, ``[build]``
and ``[tuning]`` belong to later stages and pass through. Every number is validated
(:func:`vdva_design.validation.validate_design`); an unknown key or a bad value raises
:class:`~vdva_design.design.ConfigError` naming the field. SI units throughout.

Examples
--------
>>> from vdva_design.design import paper_design
>>> d = design_from_dict(design_to_dict(paper_design()))
>>> d == paper_design()                  # the dict form round-trips
True
>>> design_from_dict({"vehicle": {"mass": -1.0}})
Traceback (most recent call last):
    ...
vdva_design.design.ConfigError: vehicle.mass: must be in 0.001..10000 kg, got -1
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import tomli_w

from vdva_design.design import (
    AXES,
    PRESETS,
    TUNING_METHODS,
    Absorber,
    AxisLoop,
    ConfigError,
    ControllerSettings,
    Design,
    EstimatorSettings,
    Vehicle,
    paper_design,
)
from vdva_design.validation import MAX_ABSORBERS, check_value, validate_design

__all__ = [
    "design_from_dict",
    "design_to_dict",
    "design_to_toml",
    "load_config",
    "load_design",
    "reject_unknown_keys",
    "resolve_design",
]

#: Top-level TOML tables that belong to other stages and are passed through.
_PASS_THROUGH = ("scenarios", "build", "tuning", "plant", "robust")


# --------------------------------------------------------------------------- TOML

_VEHICLE_KEYS = set(Vehicle.__dataclass_fields__)
#: Keys of an absorber table beyond ``omega`` and ``mass``: its frequency source (issue 13).
_ADAPTIVE_KEYS = ("source", "harmonic", "omega_min", "omega_max", "stiffness_law")
_CONTROLLER_KEYS = set(ControllerSettings.__dataclass_fields__)


def _table(data: Any, name: str) -> dict:
    if not isinstance(data, dict):
        raise ConfigError(name, f"must be a table, got {type(data).__name__}")
    return data


def reject_unknown_keys(table: Mapping, allowed, where: str = "") -> None:
    """Raise :class:`ConfigError` ``WHERE.KEY: unknown key; allowed: …`` for a key not in ``allowed``.

    Examples
    --------
    >>> reject_unknown_keys({"mass": 1.0, "masss": 2.0}, {"mass"}, "vehicle")
    Traceback (most recent call last):
    ...
    vdva_design.design.ConfigError: vehicle.masss: unknown key; allowed: mass
    """
    for key in table:
        if key not in allowed:
            raise ConfigError(f"{where}.{key}" if where else str(key),
                              f"unknown key; allowed: {', '.join(sorted(allowed))}")


def _merge_table(base_obj, data: Mapping, name: str, allowed, triples: Mapping[str, str]):
    """``base_obj`` with the fields of table ``data[name]``; ``triples`` are 3-number lists."""
    kwargs = dict(_table(data.get(name, {}), name))
    reject_unknown_keys(kwargs, allowed, name)
    for key, what in triples.items():
        if key in kwargs:
            value = kwargs[key]
            if not isinstance(value, list) or len(value) != 3:
                raise ConfigError(f"{name}.{key}", f"must be three numbers {what}")
            kwargs[key] = tuple(value)
    return replace(base_obj, **kwargs)


def _axis_from_dict(axis: str, data: dict, *, placeholder: AxisLoop, M: float, method: str,
                    placeholders: set[str]) -> AxisLoop:
    """The :class:`AxisLoop` of table ``[axes.AXIS]``.

    β0 and β1 not given are ``placeholder``'s (the base design's gains, Eq. 22; with
    ``method`` ``"place"`` or ``"optimal"`` the tuner's starting point, which it
    overwrites). With ``"place"`` or ``"optimal"`` the tuner also chooses every m_a, so
    it may be omitted (m_a = M/2 stands in); with ``"paper"`` an absorber's mass is
    required: no design has a value for a frequency the config chooses. The names of the
    fields not given are added to ``placeholders``.
    """
    where = f"axes.{axis}"
    reject_unknown_keys(data, {"beta0", "beta1", "omega_n", "zeta", "absorbers"}, where)
    chosen = method in ("place", "optimal")
    why = (f"required with [tuning] method = {method!r}; 'place' and 'optimal' choose it")
    has_beta = "beta0" in data or "beta1" in data
    has_natural = "omega_n" in data or "zeta" in data
    if has_beta and has_natural:
        raise ConfigError(where, "give either beta0 and beta1, or omega_n and zeta, not both")
    absorbers_raw = data.get("absorbers", [])
    if not isinstance(absorbers_raw, list):
        raise ConfigError(f"{where}.absorbers", "must be a list of {omega, mass} tables")
    if len(absorbers_raw) > MAX_ABSORBERS:
        raise ConfigError(f"{where}.absorbers", f"at most {MAX_ABSORBERS} absorbers per axis, "
                          f"got {len(absorbers_raw)}")
    absorbers = []
    for k, ab in enumerate(absorbers_raw):
        at = f"{where}.absorbers[{k}]"
        ab = _table(ab, at)
        reject_unknown_keys(ab, {"omega", "mass", "estimator", *_ADAPTIVE_KEYS}, at)
        if "omega" not in ab:
            raise ConfigError(f"{at}.omega", "is required")
        if "mass" not in ab and not chosen:
            raise ConfigError(f"{at}.mass", f"is {why}")
        omega = check_value(f"{at}.omega", ab["omega"], ranged=False)
        if "mass" in ab:
            mass = check_value(f"{at}.mass", ab["mass"], ranged=False)
        else:
            mass = M / 2.0
            placeholders.add(f"{at}.mass")
        extra = {key: ab[key] for key in _ADAPTIVE_KEYS if key in ab}
        if "estimator" in ab:
            extra["estimator"] = _estimator(ab["estimator"], f"{at}.estimator")
        absorbers.append(Absorber(omega=omega, mass=mass, **extra))
    if has_natural:
        for key in ("omega_n", "zeta"):
            if key not in data:
                raise ConfigError(f"{where}.{key}", "is required with " +
                                  ("zeta" if key == "omega_n" else "omega_n"))
        # Eq. 22 is raw (β0 = ω_n², not M·ω_n²): the schema's ranges only keep the squares
        # finite; validate_design bounds the loop frequencies √(β0/M), β1/M.
        omega_n = check_value(f"{where}.omega_n", data["omega_n"])
        zeta = check_value(f"{where}.zeta", data["zeta"])
        return AxisLoop.from_natural(omega_n, zeta, absorbers)
    if not has_beta:
        # not given: the base design's gains (the paper's, Eq. 22), or the tuner's placeholders
        placeholders.update({f"{where}.beta0", f"{where}.beta1"})
        return AxisLoop(beta0=placeholder.beta0, beta1=placeholder.beta1,
                        absorbers=tuple(absorbers))
    for key, other in (("beta0", "beta1"), ("beta1", "beta0")):
        if key not in data:
            raise ConfigError(f"{where}.{key}", f"is required with {other}")
    # finite numbers here; validate_design bounds them (the loop frequencies √(β0/M), β1/M)
    return AxisLoop(beta0=check_value(f"{where}.beta0", data["beta0"], ranged=False),
                    beta1=check_value(f"{where}.beta1", data["beta1"], ranged=False),
                    absorbers=tuple(absorbers))


def design_from_dict(data: Mapping[str, Any], *, base: Design | None = None,
                     method: str | None = None) -> Design:
    """Build and validate a :class:`Design` from a parsed TOML mapping.

    Missing vehicle and controller fields, and missing axes, default to ``base``
    (the paper's design when not given); unknown keys are errors. The tables
    ``scenarios`` and ``build`` belong to other stages and are ignored; of
    ``tuning`` only ``method`` is read here (the rest is
    :func:`vdva_design.tuning.options.tuning_options`).

    When ``[tuning] method`` is ``"place"`` or ``"optimal"`` the tuner chooses β0,
    β1 and every absorber mass, so an ``[axes.NAME]`` table may give only
    ``absorbers = [{omega = …}, …]``: the design then holds placeholders, which
    the tuner overwrites: ``base``'s gains scaled by M/M_base (the same loop
    frequencies β0/M, β1/M on this vehicle; ``base``'s gains themselves on the
    paper's vehicle) and m_a = M/2. Axes not given at all get ``base``'s loop,
    scaled likewise. With ``"paper"`` (the default) absorber masses are required;
    axes, and an axis's gains, not given keep ``base``'s as they are (Eq. 22).

    Examples
    --------
    >>> d = design_from_dict({"tuning": {"method": "optimal"},
    ...                       "axes": {"x": {"absorbers": [{"omega": 3.0}]}}})
    >>> d.axes["x"].beta0, d.axes["x"].absorbers[0].mass       # placeholders
    (25.0, 0.49)
    """
    base = base or paper_design()
    data = _table(data, "CONFIG")
    reject_unknown_keys(data, {"name", "preset", "vehicle", "controller", "axes", *_PASS_THROUGH})
    if "preset" in data:
        preset = data["preset"]
        if not isinstance(preset, str) or preset not in PRESETS:
            raise ConfigError("preset", f"unknown preset {preset!r}; allowed: {', '.join(PRESETS)}")
        base = PRESETS[preset]()
    name = data.get("name", base.name)
    if not isinstance(name, str) or not 0 < len(name) <= 200:
        raise ConfigError("name", f"must be a string of 1..200 characters, got {name!r}")
    tuning = _table(data.get("tuning", {}), "tuning")
    where = "tuning.method" if method is None else "--method"
    method = tuning.get("method", base.tuning) if method is None else method
    if not isinstance(method, str) or method not in TUNING_METHODS:
        raise ConfigError(where, f"unknown method {method!r}; allowed: {', '.join(TUNING_METHODS)}")
    vehicle = _merge_table(base.vehicle, data, "vehicle", _VEHICLE_KEYS,
                           {"inertia": "[Jx, Jy, Jz] in kg·m²"})
    controller = _merge_table(base.controller, data, "controller", _CONTROLLER_KEYS,
                              {"max_torque": "[phi, theta, psi] in N·m"})
    axes_raw = _table(data.get("axes", {}), "axes")
    reject_unknown_keys(axes_raw, set(AXES), "axes")
    placeholders: set[str] = set()
    axes = {}
    for a in AXES:
        M = _axis_inertia_or_nan(vehicle, a)
        placeholder = base.axes[a]
        if method in ("place", "optimal"):
            # the tuner overwrites these: keep base's loop frequencies on this vehicle
            placeholder = _scaled(placeholder, M / base.vehicle.axis_inertia(a))
        if a in axes_raw:
            axes[a] = _axis_from_dict(a, _table(axes_raw[a], f"axes.{a}"), placeholder=placeholder,
                                      M=M, method=method, placeholders=placeholders)
        else:
            axes[a] = placeholder
            placeholders.add(f"axes.{a}")
    design = Design(name=name, vehicle=vehicle, axes=axes, controller=controller, tuning=method)
    try:
        return validate_design(design)
    except ConfigError as exc:
        if not any(exc.field == p or exc.field.startswith((p + ".", p + "["))
                   for p in placeholders):
            raise
        table = ".".join(exc.field.split(".")[:2]).split("[")[0]
        raise ConfigError(exc.field, f"{exc.message} (this config does not set it; the value "
                          f"is the {base.name!r} design's: set it in [{table}])") from None


def _scaled(loop: AxisLoop, ratio: float) -> AxisLoop:
    """``loop`` with β0, β1 and every m_a times ``ratio`` (same poles on M·ratio)."""
    return AxisLoop(beta0=loop.beta0 * ratio, beta1=loop.beta1 * ratio,
                    absorbers=tuple(replace(a, mass=a.mass * ratio) for a in loop.absorbers))


def _axis_inertia_or_nan(vehicle: Vehicle, axis: str) -> float:
    """M of ``axis`` as a float, NaN when the vehicle is invalid (validation then names it)."""
    try:
        M = float(vehicle.axis_inertia(axis))
    except (TypeError, ValueError, IndexError):
        return math.nan
    return M


def design_to_dict(design: Design) -> dict[str, Any]:
    """The TOML-ready mapping of ``design`` (gains as β0, β1; a valid CONFIG)."""
    v = design.vehicle
    vehicle = {
        "mass": v.mass, "inertia": list(v.inertia), "arm_length": v.arm_length, "g": v.g,
        "rotor_inertia": v.rotor_inertia, "rotor_speed": v.rotor_speed,
        "drag_coefficient": v.drag_coefficient, "motor_time_constant": v.motor_time_constant,
    }
    if math.isfinite(v.max_rotor_force):
        vehicle["max_rotor_force"] = v.max_rotor_force
    c = design.controller
    controller = {k: getattr(c, k) for k in ControllerSettings.__dataclass_fields__}
    controller["max_torque"] = list(c.max_torque)
    if c.attitude_model == "paper":   # the default: omitted, so older designs keep their fingerprint
        del controller["attitude_model"]
    axes = {}
    for a in AXES:
        loop = design.axes[a]
        axes[a] = {"beta0": loop.beta0, "beta1": loop.beta1,
                   "absorbers": [_absorber_dict(ab) for ab in loop.absorbers]}
    return {"name": design.name, "tuning": {"method": design.tuning}, "vehicle": vehicle,
            "controller": controller, "axes": axes}


def _estimator(data: Any, where: str) -> EstimatorSettings:
    """The ``estimator`` table of an ``"estimate"`` absorber (its keys: the fields of
    :class:`~vdva_design.design.EstimatorSettings`; the values are checked by the validation)."""
    data = _table(data, where)
    reject_unknown_keys(data, set(EstimatorSettings.__dataclass_fields__), where)
    return EstimatorSettings(**data)


def _absorber_dict(ab: Absorber) -> dict[str, Any]:
    """An absorber's table: ``{omega, mass}``, plus its source fields when its frequency moves
    (a fixed absorber's table is unchanged, so older designs keep their fingerprint)."""
    out: dict[str, Any] = {"omega": ab.omega, "mass": ab.mass}
    if ab.adaptive:
        out.update({key: getattr(ab, key) for key in _ADAPTIVE_KEYS if getattr(ab, key) is not None})
    if ab.estimator is not None:
        out["estimator"] = {key: getattr(ab.estimator, key)
                            for key in EstimatorSettings.__dataclass_fields__
                            if getattr(ab.estimator, key) is not None}
    return out


def design_to_toml(design: Design) -> str:
    """The design as TOML text that :func:`load_design` reads back to an equal design."""
    return tomli_w.dumps(design_to_dict(design))


def load_config(path: str | Path) -> dict[str, Any]:
    """Parse a TOML config file; a syntax error, a directory, a binary or unreadable file is a
    :class:`ConfigError` on the file (one line, exit 2 from the command line)."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError("CONFIG", f"no such file or preset: {str(path)!r} "
                          f"(presets: {', '.join(PRESETS)})") from None
    except IsADirectoryError:
        raise ConfigError("CONFIG", f"{str(path)!r} is a directory, not a TOML file") from None
    except PermissionError:
        raise ConfigError("CONFIG", f"{str(path)!r} cannot be read (permission denied)") from None
    except UnicodeDecodeError:
        raise ConfigError("CONFIG", f"{str(path)!r} is not a text file (not UTF-8): a CONFIG is "
                          "a TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), f"not valid TOML: {exc}") from None


def load_design(path: str | Path) -> Design:
    """Read and validate a design from a TOML file."""
    return design_from_dict(load_config(path))


def resolve_design(spec: str | Path | None, *, method: str | None = None) -> tuple[Design, dict[str, Any]]:
    """A design from a CONFIG argument: ``None`` (the paper's), a preset name, or a TOML path.

    ``method`` overrides the config's ``[tuning] method`` (``vdva design --method``), also
    for which gains the config must give (none with ``place`` or ``optimal``).

    Returns
    -------
    design : Design
    raw : dict
        The parsed TOML (empty for a preset), for the stages that read their own tables.
    """
    if spec is None:
        return validate_design(paper_design()), {}
    if str(spec) in PRESETS and not Path(spec).is_file():
        return validate_design(PRESETS[str(spec)]()), {}
    raw = load_config(spec)
    return design_from_dict(raw, method=method), raw
