"""Writing output without ever leaving a half-written file (Ctrl-C, a failing stage), and
numbers in the form every JSON file of vdva holds them (a non-finite number is ``null``).

Examples
--------
>>> import tempfile, pathlib
>>> root = pathlib.Path(tempfile.mkdtemp())
>>> with atomic_dir(root / "out") as stage:
...     _ = (stage / "a.txt").write_text("done")
>>> sorted(p.name for p in (root / "out").iterdir())
['a.txt']
>>> json_number(float("inf")), json_number(2), json_ready({"a": (1.5, float("nan"))})
(None, 2.0, {'a': [1.5, None]})
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["LAYOUT", "atomic_dir", "atomic_write", "json_number", "json_ready"]

#: The folders of a build's output (``vdva build --out DIR``), by the command that writes each
#: alone: every writing command's default ``--out`` is its folder here inside ``vdva-out``
#: (``simulations/<scenario>/`` per scenario), so the commands run one by one leave what the
#: build leaves. ``compare`` has no folder in the build (the report carries the comparison).
LAYOUT = {"derive": "derivations", "design": "design", "codegen": "codegen", "report": "reports",
          "simulate": "simulations", "robust": "robust", "compare": "compare"}


@contextlib.contextmanager
def atomic_dir(out: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary folder; on success move its files into ``out``.

    Nothing is written to ``out`` if the body raises (bad input, Ctrl-C): files
    are staged beside it and each is moved in with an atomic rename, so no
    half-written file is ever visible there.
    """
    out = Path(out)
    parent = out.parent if out.parent != Path("") else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    try:
        yield stage
        out.mkdir(parents=True, exist_ok=True)
        for src in sorted(stage.rglob("*")):
            if src.is_file():
                dst = out / src.relative_to(stage)
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, dst)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def atomic_write(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def json_number(value) -> float | None:
    """``value`` as a JSON number: a float, or None (``null``) when it is None, NaN or ±∞."""
    return float(value) if value is not None and math.isfinite(value) else None


def json_ready(obj: Any) -> Any:
    """``obj`` (nested dicts, lists, tuples, numbers) as ``json.dumps`` takes it: every
    non-finite float ``null``, tuples as lists, NumPy booleans as bools, keys as strings."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return json_number(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
