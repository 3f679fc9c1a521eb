"""Every key of the CONFIG (:data:`KEYS`) and its look-up from a concrete path.

A concrete path is a field as an error message names it: ``axes.phi.absorbers[0].omega``,
``scenarios.gusty.disturbances[1].frequency.rate``; an entry of an array-valued key
(``vehicle.inertia.Jx``, ``plant.bias[2]``) is the key itself.

Examples
--------
>>> schema_key("axes.phi.absorbers[0].omega").path
'axes.AXIS.absorbers[].omega'
>>> schema_key("vehicle.inertia.Jx").unit
'kg·m²'
>>> schema_key("vehicle.masss")
Traceback (most recent call last):
...
KeyError: 'vehicle.masss: not a key of the CONFIG schema'
>>> len(KEYS) > 100
True
"""

from __future__ import annotations

import functools
import re

from vdva_design.config_schema.design_keys import DESIGN_KEYS
from vdva_design.config_schema.keys import Key, split_path
from vdva_design.config_schema.scenario_keys import SCENARIO_KEYS
from vdva_design.config_schema.stage_keys import ROBUST_PARAMETERS, STAGE_KEYS
from vdva_design.design import AXES

__all__ = ["KEYS", "PLACEHOLDERS", "REFERENCE_AXES", "TABLES", "children", "path_matches",
           "schema_key"]

#: Axes whose references are planned offline (φ*, θ* come from Eqs. 15–16).
REFERENCE_AXES: tuple[str, ...] = ("x", "y", "z", "psi")

#: Placeholder segments of a path: the values each stands for (None: any name).
PLACEHOLDERS: dict[str, tuple[str, ...] | None] = {
    "AXIS": AXES, "REF_AXIS": REFERENCE_AXES, "NAME": None, "PARAM": tuple(ROBUST_PARAMETERS)}

#: Every key, tables first within their parent, in the order the reference lists them.
KEYS: tuple[Key, ...] = (*DESIGN_KEYS, *STAGE_KEYS, *SCENARIO_KEYS)

#: The types of a key that holds other keys.
TABLES = ("table", "table[]", "table or table[]", "float or table", "integer or table",
          "table or false")

_INDEX = re.compile(r"\[\d*\]$")


def path_matches(declared: str, concrete: str) -> bool:
    """True iff the concrete path (axis and scenario names, array indices) is ``declared``'s.

    >>> path_matches("axes.AXIS.absorbers[].omega", "axes.phi.absorbers[2].omega")
    True
    >>> path_matches("axes.AXIS.beta0", "axes.w.beta0"), path_matches("axes.AXIS.beta0", "axes.AXIS.beta0")
    (False, True)
    """
    want, got = split_path(declared), split_path(concrete)
    if len(want) != len(got):
        return False
    for w, g in zip(want, got, strict=True):
        if w.endswith("[]") != bool(_INDEX.search(g)):
            return False
        w, g = w.removesuffix("[]"), _INDEX.sub("", g)
        if w in PLACEHOLDERS and g != w:          # a declared path matches itself
            allowed = PLACEHOLDERS[w]
            if allowed is not None and g not in allowed:
                return False
        elif w != g:
            return False
    return True


@functools.cache
def _keys_of_length(parts: int) -> tuple[Key, ...]:
    """The keys whose declared path has ``parts`` parts, in :data:`KEYS` order (a path only
    matches one of its own length)."""
    return tuple(k for k in KEYS if len(split_path(k.path)) == parts)


@functools.lru_cache(maxsize=1024)
def schema_key(path: str, kind: str | None = None) -> Key:
    """The :class:`Key` a concrete ``path`` is (of ``kind`` in a table with kinds).

    Raises
    ------
    KeyError
        No key of the schema has this path.
    """
    parts = split_path(path)
    if len(parts) > 3 and parts[0] == "scenarios" and parts[2] == "plant":
        path = ".".join(parts[2:])             # a scenario's plant table has [plant]'s keys
    for candidate in (path, ".".join(split_path(path)[:-1]), _INDEX.sub("", path)):
        found = [k for k in _keys_of_length(len(split_path(candidate)) if candidate else 0)
                 if candidate and path_matches(k.path, candidate)
                 and (kind is None or not k.kinds or kind in k.kinds)]
        if found and (candidate == path or found[0].type.endswith("]")):
            return found[0]
    raise KeyError(f"{path}: not a key of the CONFIG schema")


def children(table: str) -> list[Key]:
    """The keys directly in the table of declared path ``table`` ("": the top level), in order.

    >>> [k.name for k in children("controller")][:3]
    ['rate', 'precision', 'attitude_reference']
    """
    return [k for k in KEYS if k.table == table]
