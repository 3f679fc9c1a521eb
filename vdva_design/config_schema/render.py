"""What is generated from the schema's declarations: the reference (Markdown) and a JSON Schema.

``docs/config.md`` is :func:`markdown_reference`; ``docs/vdva-config.schema.json`` is
:func:`json_schema` (draft 2020-12, the form TOML editors such as Taplo / Even Better TOML
read: point a CONFIG at it with ``#:schema ./docs/vdva-config.schema.json`` on its first
line). Both are written by ``python3 -m vdva_design.config_schema`` and tested current.

The JSON Schema holds what a key's declaration holds: types, choices, the static bounds
(a bound that depends on other keys, such as Nyquist at the controller's rate, is in the
description only), required keys and unknown keys (rejected). A file it accepts may still
fail the parsers' checks across keys.

Examples
--------
>>> schema = json_schema()
>>> schema["properties"]["vehicle"]["properties"]["mass"]["minimum"]
0.001
>>> sorted(schema["properties"]["axes"]["properties"])
['phi', 'psi', 'theta', 'x', 'y', 'z']
>>> markdown_reference().splitlines()[0]
'# The CONFIG reference'
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from vdva_design.config_schema.keys import Key, format_value
from vdva_design.config_schema.schema import KEYS, PLACEHOLDERS, TABLES, children

__all__ = ["child_table", "describe", "json_schema", "json_text", "markdown_reference"]

_DRAFT = "https://json-schema.org/draft/2020-12/schema"
_PARAMETER_RANGE = "the parameter's range"


def child_table(key: Key) -> str:
    """The declared path of the table whose keys ``key`` holds ("" for a key that holds none).

    >>> child_table(KEYS[[k.path for k in KEYS].index("axes.AXIS.absorbers")])
    'axes.AXIS.absorbers[]'
    """
    if key.type not in TABLES:
        return ""
    if key.type in ("float or table", "integer or table"):
        return ".".join([*key.path.split(".")[:-1], "PARAM"])
    if key.path.startswith("scenarios.NAME.plant"):
        return "plant"
    return key.path + "[]" if key.type in ("table[]", "table or table[]") else key.path


# --------------------------------------------------------------------------- Markdown

def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _default_text(key: Key) -> str:
    if key.required:
        return "required"
    if key.per_axis and key.default is not None:
        return "; ".join(f"{a}: {format_value(v)}" for a, v in key.default.items())
    return "—" if key.default is None else format_value(key.default)


def _table_title(path: str) -> str:
    """The TOML header of a table: ``[vehicle]``, ``[[axes.AXIS.absorbers]]``."""
    if not path:
        return "Top level"
    name = path.replace("[]", "")
    return f"[[{name}]]" if path.endswith("[]") else f"[{name}]"


def markdown_reference() -> str:
    """The reference of every key, one section per table, one row per key.

    Returns
    -------
    str
        Markdown: for each table its meaning, then key, type, unit, default, range, meaning.
    """
    lines = ["# The CONFIG reference", "",
             "Every key a vdva CONFIG (a TOML file) takes, generated from its declarations "
             "(`vdva_design/config_schema/`) by `python3 -m vdva_design.config_schema --markdown`. "
             "`AXIS` stands for x, y, z, phi, theta or psi; `REF_AXIS` for x, y, z or psi; `NAME` "
             "for a scenario's name; `PARAM` for an uncertain parameter of `[robust]`. A default "
             "is the paper's design's (Beltran-Carbajal et al. 2022: Table 1, Eq. 22, Section 4.1); "
             "\"—\" means the key is optional and its absence is described. On the angle axes a "
             "unit in N/m reads N·m/rad, kg reads kg·m². A range in brackets includes its end, in "
             "parentheses excludes it; what depends on other keys follows a semicolon. "
             "`vdva init` writes a commented starter CONFIG of every key; "
             "`docs/vdva-config.schema.json` is the same schema for TOML editors.", ""]
    tables = [("", "The name and the base design.")]
    tables += [(child_table(k), k.meaning) for k in KEYS
               if k.type in TABLES and not k.path.startswith("scenarios.NAME.plant")]
    seen = set()
    for path, meaning in tables:
        if path in seen:
            continue
        seen.add(path)
        if path.endswith("PARAM"):
            meaning = ("A distribution of an uncertain parameter: `PARAM = {dist = \"uniform\", "
                       "low = …, high = …}` (or a plain number: that value in every run).")
        rows = children(path)
        if not rows:
            continue
        lines += [f"## {_table_title(path)}", "", meaning, "",
                  "| key | type | unit | default | range | meaning |", "|---|---|---|---|---|---|"]
        for k in rows:
            unit = k.unit + (f" ({k.angle_unit} on angles)" if k.angle_unit else "")
            name = k.name + (f" ({', '.join(k.kinds)})" if k.kinds else "")
            lines.append("| " + " | ".join(_cell(c) for c in (
                f"`{name}`", k.type, unit or "—", _default_text(k), k.range_text() or "—",
                k.meaning)) + " |")
        lines.append("")
    lines += ["A scenario's `plant` table (`[scenarios.NAME.plant]`) takes the keys of `[plant]`, "
              "read key by key over the CONFIG's.", ""]
    return "\n".join(lines)


# --------------------------------------------------------------------------- JSON Schema

def _json_default(value: Any) -> Any:
    """``value`` if JSON can hold it (no inf, no NaN), else None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list | tuple):
        items = [_json_default(v) for v in value]
        return None if any(i is None for i in items) else items
    if isinstance(value, Mapping):
        items = {k: _json_default(v) for k, v in value.items()}
        return None if any(i is None for i in items.values()) else items
    return value


def _bounds(schema: dict, low, high, low_open: bool, high_open: bool, inf_ok: bool) -> dict:
    if low is not None and math.isfinite(low):
        schema["exclusiveMinimum" if low_open else "minimum"] = low
    if high is not None and math.isfinite(high) and not inf_ok:
        schema["exclusiveMaximum" if high_open else "maximum"] = high
    return schema


def _scalar(kind: str, k: Key, limits: tuple | None) -> dict:
    if kind == "string":
        out: dict = {"type": "string"}
        if k.choices:
            out["enum"] = list(k.choices)
        if k.low is not None:
            out["minLength"] = k.low
        if k.high is not None:
            out["maxLength"] = k.high
        return out
    if kind == "boolean":
        return {"type": "boolean"}
    out = {"type": "number" if kind == "float" else "integer"}
    if limits is not None and _PARAMETER_RANGE in k.bound:
        return _bounds(out, limits[0], limits[1], False, False, False)
    return _bounds(out, k.low, k.high, k.low_open, k.high_open, k.inf_ok)


def describe(k: Key) -> str:
    """The key's meaning, unit and range in sentences (a comment, a JSON description)."""
    parts = [k.meaning]
    if k.unit:
        parts.append(f"Unit: {k.unit}" + (f" ({k.angle_unit} on angles)." if k.angle_unit else "."))
    if k.range_text():
        parts.append(f"Range: {k.range_text()}.")
    return " ".join(parts)


def _key_schema(k: Key, at: str | None, limits: tuple | None = None) -> dict:
    t = k.type
    if t in ("float", "integer", "string", "boolean"):
        out = _scalar(t, k, limits)
    elif t.endswith("]") and t.split("[")[0] in ("float", "string") and t != "pole[]":
        item = _scalar(t.split("[")[0], k, limits)
        out = {"type": "array", "items": item}
        n = t.split("[")[1].rstrip("]")
        if n:
            out["minItems"] = out["maxItems"] = int(n)
    elif t == "pole[]":
        pair = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
        out = {"type": "array", "items": {"anyOf": [{"type": "number"}, pair]}}
    elif t == "table":
        out = _object(child_table(k), at)
    elif t == "table[]":
        out = {"type": "array", "items": _object(child_table(k), at)}
    elif t == "table or table[]":
        item = _object(child_table(k), at)
        out = {"anyOf": [item, {"type": "array", "items": item}]}
    elif t == "table or false":
        out = {"anyOf": [{"const": False}, _object(child_table(k), at)]}
    else:                                   # a number, or a distribution table in its range
        number = _scalar(t.split()[0], k, None)
        out = {"anyOf": [number, _object(child_table(k), at, limits=(k.low, k.high))]}
    if k.max_items is not None:
        out["maxItems"] = k.max_items
    default = _json_default(k.default_at(at))
    if default is not None:
        out["default"] = default
    return {"description": describe(k), **out}


def _object(table: str, at: str | None, limits: tuple | None = None) -> dict:
    """The object schema of the table of declared path ``table``."""
    keys = children(table)
    tag = next((k for k in keys if k.name in ("kind", "dist") and k.choices), None)
    if tag is not None and any(k.kinds for k in keys):
        branches = []
        for kind in tag.choices:
            members = [k for k in keys if not k.kinds or kind in k.kinds]
            branch = _plain_object([k for k in members if k is not tag], at, limits)
            branch["properties"] = {tag.name: {"description": describe(tag), "const": kind},
                                    **branch["properties"]}
            branch["required"] = [tag.name, *branch.get("required", [])]
            branches.append(branch)
        return {"type": "object", "oneOf": branches}
    return _plain_object(keys, at, limits)


def _plain_object(keys: list[Key], at: str | None, limits: tuple | None) -> dict:
    props: dict = {}
    out: dict = {"type": "object", "properties": props, "additionalProperties": False}
    for k in keys:
        allowed = PLACEHOLDERS.get(k.name, ())
        if k.name in PLACEHOLDERS and allowed is None:
            out["additionalProperties"] = _key_schema(k, at, limits)
        elif k.name in PLACEHOLDERS:
            for value in allowed:
                props[value] = _key_schema(k, value if k.name == "AXIS" else at, limits)
        else:
            props[k.name] = _key_schema(k, at, limits)
    required = [k.name for k in keys if k.required]
    if required:
        out["required"] = required
    return out


def json_schema() -> dict:
    """The JSON Schema (draft 2020-12) of a CONFIG, from the same declarations."""
    return {"$schema": _DRAFT, "title": "vdva CONFIG",
            "description": "A vdva CONFIG: the design, its tuning, scenarios and studies "
                           "(reference: docs/config.md).",
            **_object("", None)}


def json_text() -> str:
    """:func:`json_schema` as the committed file's text (indented, UTF-8, a final newline)."""
    return json.dumps(json_schema(), indent=2, ensure_ascii=False) + "\n"
