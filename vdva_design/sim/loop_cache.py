"""A disk cache of the closed loop's CasADi functions, keyed by the structure they build in.

Building a loop's step and reference functions goes through SymPy (Eq. 3, Eqs. 13–16, the
Bézier references and their derivatives): about a second for the paper's loop, in a fresh
process, before the compiled library (cached by :mod:`vdva_design.sim.compiler`) is even
looked up. Both functions depend only on the loop's structure
(:func:`~vdva_design.sim.closed_loop.loop_key`: the design, the scenario's references, step
and disturbance axes, the mode, the plant's structure) and on this package's code. So they
are kept in CasADi's own serialisation under ``cache_dir()/functions``, one file per loop,
named by the SHA-256 of

* the structure key (its exact ``repr``: frozen dataclasses of floats written in full),
* the text of every Python module of the package (any change of the code is a new entry),
* the CasADi, SymPy and NumPy versions.

A hit deserialises the functions (milliseconds); they are the same functions (the C text
they generate is identical, so the compiled library is the same file). A file that cannot be
read or is not a pair of CasADi functions is rebuilt; a cache that cannot be written is
skipped, silently, as the compiled library's is. ``VDVA_NO_FUNCTION_CACHE=1`` turns the cache
off (always build).

Examples
--------
>>> len(code_version())
64
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

from vdva_design.sim.compiler import cache_dir

__all__ = ["cached_functions", "code_version", "function_cache_dir"]

_PACKAGE = Path(__file__).resolve().parents[1]
_SEPARATOR = "\n--- vdva function ---\n"


@functools.cache
def code_version() -> str:
    """SHA-256 (hex) of every ``.py`` file of the package, by relative path, and the versions
    of CasADi, SymPy and NumPy: what the cached functions were built by."""
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(_PACKAGE).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    for version in (ca.__version__, sp.__version__, np.__version__):
        digest.update(version.encode() + b"\0")
    return digest.hexdigest()


def function_cache_dir() -> Path:
    """The folder of the serialised loop functions: ``cache_dir()/functions``."""
    return cache_dir() / "functions"


def _entry(key: tuple) -> Path:
    name = hashlib.sha256((repr(key) + "\0" + code_version()).encode()).hexdigest()[:24]
    return function_cache_dir() / f"loop-{name}.casadi"


def _read(path: Path) -> list[ca.Function] | None:
    """The functions of the entry ``path``, or None when it is missing or unreadable."""
    try:
        return [ca.Function.deserialize(p) for p in path.read_text().split(_SEPARATOR)]
    except (OSError, RuntimeError, ValueError, UnicodeDecodeError):
        return None


def _write(path: Path, functions: tuple[ca.Function, ...]) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=path.parent, prefix=".tmp-", delete=False) as f:
            f.write(_SEPARATOR.join(fn.serialize() for fn in functions))
        os.replace(f.name, path)    # atomic: a concurrent reader sees all or nothing
    except OSError:
        pass


def cached_functions(key: tuple, build: Callable[[], tuple[ca.Function, ...]]
                     ) -> tuple[ca.Function, ...]:
    """The functions ``build()`` returns for the loop structure ``key``, from the disk cache
    when this code has built them before.

    Parameters
    ----------
    key : tuple
        What the functions build in (:func:`~vdva_design.sim.closed_loop.loop_key`); its
        ``repr`` must be exact.
    build : callable
        Builds the functions (a fixed number of them) when the cache has no entry.

    Returns
    -------
    tuple of casadi.Function
    """
    if os.environ.get("VDVA_NO_FUNCTION_CACHE"):
        return tuple(build())
    path = _entry(key)
    hit = _read(path)
    if hit is not None:
        return tuple(hit)
    functions = tuple(build())
    _write(path, functions)
    return functions
