"""The declaration of one CONFIG key (:class:`Key`), the placeholders of its path, the limits
several keys share.

A path is the key's dotted TOML name: ``vehicle.mass``, ``axes.AXIS.absorbers[].omega``.
A placeholder segment (``AXIS``, ``REF_AXIS``, ``NAME``, ``PARAM``:
:data:`vdva_design.config_schema.schema.PLACEHOLDERS`) stands for any of its values;
``absorbers[]`` marks the entries of an array of tables.

Examples
--------
>>> k = Key("axes.AXIS.beta0", "float", unit="N/m", angle_unit="N·m/rad", low=0.0, low_open=True)
>>> k.unit_at("axes.psi.beta0"), k.range_text()
('N·m/rad', '> 0')
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from vdva_design.design import ANGLE_AXES, AXES

__all__ = ["FREQUENCY_MAX", "FREQUENCY_MIN", "TYPES", "Key", "format_value", "split_path"]

#: rad/s: the slowest meaningful loop, absorber or filter frequency.
FREQUENCY_MIN = 1e-3
#: rad/s (16 kHz): the fastest loop, absorber or filter frequency.
FREQUENCY_MAX = 1e5

#: The types a key may have (TOML terms): ``T[n]`` is an array of n values, ``T[]`` of any
#: number; ``table[]`` an array of tables; ``pole[]`` a list of numbers or [re, im] pairs;
#: ``float or table`` (``integer or table``) a number or a distribution table; ``table or
#: false`` a table or false; ``table or table[]`` one table or an array of them.
TYPES = ("string", "float", "integer", "boolean", "float[2]", "float[3]", "float[6]",
         "string[]", "pole[]", "table", "table[]", "table or table[]", "float or table",
         "integer or table", "table or false")


@dataclass(frozen=True)
class Key:
    """One key of the CONFIG.

    Attributes
    ----------
    path : str
        Dotted path with placeholders (:data:`PLACEHOLDERS`), ``[]`` after an array of tables.
    type : str
        One of :data:`TYPES`.
    unit : str
        SI unit ("" for a ratio or a name); on the angle axes ``angle_unit`` when given.
    default : any
        The value when the key is absent (the paper's design's where it has one); a mapping
        axis → value when it differs per axis; None when absence means something the meaning
        states (derived, or off).
    low, high : float or None
        The range the parsers enforce whatever the rest of the CONFIG (None: unbounded); for a
        string, its length. ``low_open``/``high_open``: the bound itself is excluded.
    choices : tuple of str
        The allowed values of a string (or of each entry of a ``string[]``).
    meaning : str
        One sentence.
    bound : str
        The part of the range that depends on other keys (e.g. ``< min(π·rate, 1e5)``).
    angle_unit : str or None
        The unit on φ, θ, ψ when it is not ``unit``.
    inf_ok : bool
        ``inf`` is allowed (and means "no limit").
    required : bool
        The table it is in needs it.
    kinds : tuple of str
        In a table with a ``kind`` or ``dist`` key: the kinds this key belongs to.
    example : any
        A valid value for a key without a default (the starter CONFIG and the tests use it).
    max_items : int or None
        Most entries of an array.
    """

    path: str
    type: str
    unit: str = ""
    default: Any = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    meaning: str = ""
    bound: str = ""
    angle_unit: str | None = None
    inf_ok: bool = False
    required: bool = False
    kinds: tuple[str, ...] = ()
    example: Any = None
    max_items: int | None = None

    def __post_init__(self):
        if self.type not in TYPES:
            raise ValueError(f"{self.path}: unknown type {self.type!r}")

    @property
    def name(self) -> str:
        """The last segment of the path (the TOML key), without ``[]``."""
        return split_path(self.path)[-1].removesuffix("[]")

    @property
    def table(self) -> str:
        """The path of the table the key is in ("" at the top level)."""
        return ".".join(split_path(self.path)[:-1])

    def unit_at(self, path: str = "") -> str:
        """The unit of this key at the concrete ``path`` (the angle unit on φ, θ, ψ)."""
        parts = split_path(path)
        if self.angle_unit is not None and len(parts) > 1 and parts[0] in ("axes", "tuning") \
                and any(p in ANGLE_AXES for p in parts[1:3]):
            return self.angle_unit
        return self.unit

    @property
    def per_axis(self) -> bool:
        """The default (or the example) differs per axis: a mapping axis → value."""
        return _by_axis(self.default) or (self.default is None and _by_axis(self.example))

    def default_at(self, placeholder: str | None = None) -> Any:
        """The default, at one value of the path's placeholder when it differs per axis."""
        if _by_axis(self.default):
            return None if placeholder is None else self.default.get(placeholder)
        return self.default

    def value(self, placeholder: str | None = None) -> Any:
        """A valid value of this key: the default, else the example, else the first choice."""
        default = self.default_at(placeholder)
        if default is not None:
            return default
        if _by_axis(self.example):
            return None if placeholder is None else self.example.get(placeholder)
        if self.example is None and self.choices:
            return self.choices[0]
        return self.example

    def range_text(self) -> str:
        """The allowed range or choices, as the reference prints it."""
        if self.choices:
            text = ", ".join(f'"{c}"' for c in self.choices)
        elif self.type == "string":
            text = ("" if self.low is None else "non-empty" if self.high is None
                    else f"{format_value(self.low)}..{format_value(self.high)} characters")
        else:
            text = _interval(self.low, self.high, self.low_open, self.high_open)
            if self.inf_ok:
                text += ", or inf"
        if self.max_items is not None:
            text = "; ".join(t for t in (text, f"at most {self.max_items}") if t)
        return "; ".join(t for t in (text, self.bound) if t)


def _by_axis(value: Any) -> bool:
    return isinstance(value, Mapping) and bool(value) and set(value) <= set(AXES)


def _interval(low, high, low_open: bool, high_open: bool) -> str:
    if low is not None and high is not None:
        return (f"{'(' if low_open else '['}{format_value(low)}, {format_value(high)}"
                f"{')' if high_open else ']'}")
    if low is not None:
        return f"{'>' if low_open else '≥'} {format_value(low)}"
    if high is not None:
        return f"{'<' if high_open else '≤'} {format_value(high)}"
    return ""


def format_value(value: Any, point: bool = False) -> str:
    """A value as TOML writes it (``inf``, ``"text"``, ``[1, 2]``, ``true``), numbers by ``g``;
    with ``point`` a float keeps its point (``1000.0``: TOML reads it back as a float).

    >>> format_value(0.01245), format_value(1e-15), format_value([5.0, 5.0]), format_value(math.inf)
    ('0.01245', '1e-15', '[5, 5]', 'inf')
    >>> format_value(1e7), format_value(-1e5), format_value(2.5e-4), format_value([1000.0, 2], point=True)
    ('1e7', '-1e5', '2.5e-4', '[1000.0, 2]')
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if value != 0.0 and not 1e-3 <= abs(value) < 1e5:        # 1e7, not 10000000
            mantissa, exponent = f"{value:.11e}".split("e")
            return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
        text = f"{value:.12g}"
        return text + ".0" if point and text.lstrip("-").isdigit() else text
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)          # a TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(format_value(v, point) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {format_value(v, point)}" for k, v in value.items()) + "}"
    return str(value)


def split_path(path: str) -> list[str]:
    """The segments of a dotted path (``a.b[].c`` → ``["a", "b[]", "c"]``).

    >>> split_path("axes.x.absorbers[1].estimator.k")
    ['axes', 'x', 'absorbers[1]', 'estimator', 'k']
    """
    return [p for p in path.split(".") if p] if path else []
