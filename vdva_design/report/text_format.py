"""How the report writes numbers, verdicts and images: one formatter for every section.

>>> number(0.0043225), number(float("inf")), number(None), number(-2.5e-7)
('0.00432', '∞', '—', '−2.5·10⁻⁷')
>>> db_text(250.0), db_text(12.345), error_text(1e-12, "m")
('≥ 200', '12.3', '< 10⁻⁹ m')
"""

from __future__ import annotations

import math

__all__ = ["AXIS_NAMES", "EXACT_NOTCH_DB", "db_text", "error_text", "image", "number", "ok_text"]

#: Axis names as the report prints them.
AXIS_NAMES = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}


def number(x, digits: int = 3) -> str:
    """A number for reading: ``digits`` significant figures, ∞ and — for missing."""
    if x is None:
        return "—"
    x = float(x)
    if math.isnan(x):
        return "—"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    if x == 0:
        return "0"
    if 1e-3 <= abs(x) < 1e5:
        text = f"{x:.{digits}g}"
        if "e" in text:                      # e.g. 1e+03 for 1000 with 1 digit
            text = f"{x:.0f}"
        return text.replace("-", "−")
    text = f"{x:.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}·10{_superscript(int(exp))}"
    return text.replace("-", "−")


_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def _superscript(n: int) -> str:
    """``-9`` → ``⁻⁹``."""
    return str(n).translate(_SUPERSCRIPT)


def error_text(x, unit: str) -> str:
    """An error magnitude; below 10⁻⁹ it is integration round-off, shown as such."""
    if x is not None and abs(float(x)) < 1e-9:
        return f"< 10⁻⁹ {unit}"
    return f"{number(x)} {unit}"


#: Depths beyond this are an exact notch evaluated in floating point (|G(jΩ)| at round-off):
#: their digits depend on the machine's libm, so they print as "≥ 200".
EXACT_NOTCH_DB = 200.0


def db_text(x) -> str:
    """An attenuation in dB to 0.1, "≥ 200" for an exact notch, — for missing."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if x >= EXACT_NOTCH_DB:
        return f"≥ {EXACT_NOTCH_DB:.0f}"
    return f"{x:.1f}"


def ok_text(flag: bool) -> str:
    """``yes``, or a bold **NO**."""
    return "yes" if flag else "**NO**"


def image(caption: str, path: str) -> str:
    """A Markdown image."""
    return f"![{caption}]({path})"
