"""The starter CONFIG of ``vdva init``: every key, with its unit and meaning, from the schema.

The keys of ``[vehicle]``, ``[controller]``, ``[axes.AXIS]`` and ``[tuning] method`` are set:
to the values given, else the paper's design (Table 1, Eq. 22, Section 4.1) carried over to
this vehicle. When the mass or the inertia differs from the paper's, each axis keeps the
paper's loop (Eq. 17 depends on β0/M, β1/M and m_a/M only): its β0, β1 and absorber masses,
and the thrust and torque limits not given, are the paper's times M/M_paper, so the loop
frequencies, the absorber ratio m_a = M/2 and the thrust-to-weight ratio are the paper's.
Every other key is written commented out, with its default or an example value, so the
file means what the tables it sets mean.

Examples
--------
>>> import tomllib
>>> text = starter_config("whoop", {"vehicle.mass": 0.49})
>>> raw = tomllib.loads(text)
>>> raw["name"], raw["axes"]["x"]["beta0"], raw["axes"]["x"]["absorbers"][0]["mass"]
('whoop', 12.5, 0.245)
>>> raw["controller"]["max_thrust"]        # the paper's 40 N × 0.49/0.98
20.0
>>> "# [plant]" in text and "plant" not in raw
True
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from typing import Any

from vdva_design.config_schema.keys import Key, format_value
from vdva_design.config_schema.render import child_table, describe
from vdva_design.config_schema.schema import PLACEHOLDERS, children, schema_key
from vdva_design.design import ANGLE_AXES, AXES, POSITION_AXES, Vehicle

__all__ = ["ACTIVE_TABLES", "EXAMPLE_NAMES", "init_options", "starter_config"]

#: Tables whose keys the starter sets (the others are written commented out).
ACTIVE_TABLES = ("", "vehicle", "controller", "axes", "axes.AXIS", "axes.AXIS.absorbers[]",
                 "tuning")
#: The name a placeholder takes in the starter's commented examples.
EXAMPLE_NAMES = {"AXIS": "x", "REF_AXIS": "z", "NAME": "my-scenario"}
_WIDTH = 96


def init_options() -> list[Key]:
    """The keys ``vdva init`` takes as options: every key of ``[vehicle]`` and ``[controller]``,
    and ``[tuning] method``."""
    return [*children("vehicle"), *children("controller"), schema_key("tuning.method")]


def _ratios(values: Mapping[str, Any]) -> dict[str, float]:
    """M/M_paper of every axis, M the m or J of the vehicle ``values`` state."""
    paper = Vehicle()
    mass = values.get("vehicle.mass", paper.mass)
    inertia = values.get("vehicle.inertia", paper.inertia)
    out = dict.fromkeys(POSITION_AXES, mass / paper.mass)
    out.update({a: inertia[i] / paper.inertia[i] for i, a in enumerate(ANGLE_AXES)})
    return out


def _values(values: Mapping[str, Any]) -> dict[str, Any]:
    """Concrete path → value of every key the starter sets."""
    ratio = _ratios(values)
    out: dict[str, Any] = {}
    for k in (*children("vehicle"), *children("controller")):
        out[k.path] = values.get(k.path, k.default)
    if "controller.max_thrust" not in values:
        out["controller.max_thrust"] = _scaled(out["controller.max_thrust"], ratio["x"])
    if "controller.max_torque" not in values:
        out["controller.max_torque"] = [_scaled(t, ratio[a])
                                        for t, a in zip(out["controller.max_torque"], ANGLE_AXES,
                                                        strict=True)]
    for a in AXES:
        for name in ("beta0", "beta1"):
            out[f"axes.{a}.{name}"] = _scaled(schema_key(f"axes.{a}.{name}").default[a], ratio[a])
        out[f"axes.{a}.absorbers"] = [{"omega": ab["omega"], "mass": _scaled(ab["mass"], ratio[a])}
                                      for ab in schema_key(f"axes.{a}.absorbers").default[a]]
    out["name"] = values.get("name", "my-quad")
    out["tuning.method"] = values.get("tuning.method", schema_key("tuning.method").default)
    return out


def _scaled(value: float, ratio: float) -> float:
    """``value × ratio`` rounded to 12 significant digits (exactly ``value`` at ratio 1)."""
    return value if ratio == 1.0 else float(f"{value * ratio:.12g}")


def _comment(k: Key) -> list[str]:
    kinds = f"({', '.join(k.kinds)}) " if k.kinds else ""
    return textwrap.wrap(kinds + describe(k), _WIDTH, initial_indent="# ", subsequent_indent="#   ")


def _concrete(path: str, names: Mapping[str, str]) -> str:
    return ".".join(names.get(p, p) for p in path.replace("[]", "").split("."))


_NESTED = ("table", "table[]", "table or table[]", "table or false")


def _is_table(k: Key) -> bool:
    return k.type in _NESTED or k.name in PLACEHOLDERS


def _emit(table: str, names: dict, values: dict, lines: list[str], entry=None) -> None:
    """Write the keys of declared table ``table`` (``entry``: one entry of an array of tables),
    then its tables. An axis after the first gets only the keys set, without comments."""
    on = table in ACTIVE_TABLES
    brief = names.get("AXIS", AXES[0]) != AXES[0] and table.startswith("axes.AXIS")
    for k in children(table):
        if _is_table(k):
            continue
        path = _concrete(k.path, names)
        at = names.get("AXIS")
        if entry is not None and k.name in entry:
            value, live = entry[k.name], True
        elif path in values:
            value, live = values[path], on
        else:
            value = k.value(at)
            live = on and k.default_at(at) is not None
        if brief and not live:
            continue
        lines += [] if brief else _comment(k)
        unit = k.unit_at(path)
        lines.append(f"{'' if live else '# '}{k.name} = "
                     f"{'…' if value is None else format_value(value, point=True)}"
                     + (f"{'':4}# {unit}" if brief and unit else ""))
    for k in children(table):
        if _is_table(k) and not (brief and k.name == "estimator"):
            _emit_table(k, names, values, lines)
    if table == "robust":               # the table form of an uncertain parameter
        first = next(k for k in children(table) if k.type.endswith("or table"))
        _emit_table(first, {**names, "PARAM": first.name}, values, lines)


def _emit_table(k: Key, names: dict, values: dict, lines: list[str]) -> None:
    """Write the table ``k`` holds, once per axis for ``axes.AXIS``, else at its example name."""
    if k.name in PLACEHOLDERS:
        allowed = PLACEHOLDERS[k.name]
        chosen = AXES if k.path == "axes.AXIS" else (EXAMPLE_NAMES.get(k.name) or allowed[0],)
        for value in chosen:
            _emit_one(k, {**names, k.name: value}, values, lines)
        return
    _emit_one(k, names, values, lines)


def _emit_one(k: Key, names: dict, values: dict, lines: list[str]) -> None:
    table = child_table(k)
    head = _concrete(k.path, names)
    on = table in ACTIVE_TABLES
    brief = names.get("AXIS", AXES[0]) != AXES[0]
    lines.append("")
    if not brief:
        lines += _comment(k)
    if table == "plant" and k.path != "plant":
        lines.append(f"# [{head}]")
        return
    array = k.type in ("table[]", "table or table[]")
    if array and on and values.get(head):
        for entry in values[head]:
            lines.append(f"[[{head}]]")
            _emit(table, names, values, lines, entry)
        return
    mark = "" if on else "# "
    lines.append(f"{mark}[[{head}]]" if array else f"{mark}[{head}]")
    _emit(table, names, values, lines)


def starter_config(name: str = "my-quad", values: Mapping[str, Any] | None = None) -> str:
    """The commented starter CONFIG of a vehicle called ``name``.

    Parameters
    ----------
    name : str
        The design's name.
    values : mapping, optional
        Declared path → value of keys of ``[vehicle]``, ``[controller]`` and
        ``tuning.method`` (:func:`init_options`); the others are the paper's.

    Returns
    -------
    str
        TOML text: every key of the schema with its unit, range and meaning in a comment.
    """
    given = {**(values or {}), "name": name}
    concrete = _values(given)
    lines = [f"# {name}: a vdva CONFIG, written by `vdva init`.", "#"]
    lines += textwrap.wrap(
        "Every key a CONFIG takes is below, with its unit, range and meaning; a key written "
        "commented out (#) is optional and shows its default or an example. Values not given to "
        "`vdva init` are the paper's design (Table 1, Eq. 22, Section 4.1); when the mass or the "
        "inertia differs from the paper's, the gains, absorber masses and limits are the paper's "
        "times M/M_paper, so each axis keeps the paper's loop. Reference: docs/config.md. Check "
        "with `vdva design FILE`, build with `vdva build FILE --out DIR`.", _WIDTH,
        initial_indent="# ", subsequent_indent="# ")
    lines.append("")
    _emit("", {}, concrete, lines)
    return "\n".join(lines).replace("\n\n\n", "\n\n") + "\n"
