"""The API reference, ``docs/api.md``: the public names of :mod:`vdva_design`, from their docstrings.

One section per name of ``vdva_design.__all__`` (the functions first, in the order a script
uses them, then the data model), each with its signature and its docstring as written
(numpydoc). The file is generated, never edited: ``python3 -m vdva_design.pipeline.api_reference
> docs/api.md``, and a test keeps the committed file current.

Examples
--------
>>> text = api_reference()
>>> text.startswith("# API reference")
True
>>> "## `simulate(" in text and "## `Design`" in text
True
"""

from __future__ import annotations

import inspect
import re

import vdva_design

__all__ = ["API_ORDER", "api_reference"]

#: The public functions, in the order a script uses them; every other public name follows,
#: sorted.
API_ORDER = ("load", "design", "prove", "simulate", "generate", "compare", "robust", "build")


def _signature(obj) -> str:
    try:
        sig = str(inspect.signature(obj))
    except (TypeError, ValueError):
        return ""
    # postponed annotations, unquoted (``Config`` stays the alias it is written as)
    return re.sub(r"(: |-> )'([^']*)'", r"\1\2", sig)


def _section(name: str, obj) -> list[str]:
    doc = inspect.cleandoc(obj.__doc__ or "(undocumented)")
    if inspect.isclass(obj):
        head = f"## `{name}`"
        kind = "class"
    elif callable(obj):
        head = f"## `{name}{_signature(obj)}`"
        kind = "function"
    else:
        head, kind = f"## `{name}`", "constant"
        doc = f"`{name} = {obj!r}`"
    where = getattr(obj, "__module__", None) if kind != "constant" else None
    lines = [head, ""]
    if where:
        lines += [f"*{kind}, defined in `{where}`*", ""]
    return [*lines, "```text", doc, "```", ""]


def api_reference() -> str:
    """``docs/api.md``: the reference of every name of ``vdva_design.__all__`` (module notes).

    Returns
    -------
    str
        Markdown, ending in one newline.
    """
    names = [n for n in API_ORDER if n in vdva_design.__all__]
    names += sorted(n for n in vdva_design.__all__ if n not in API_ORDER)
    lines = ["# API reference", "",
             "Generated from the docstrings (`python3 -m vdva_design.pipeline.api_reference > "
             "docs/api.md`); the package's own notes:", "",
             "```text", inspect.cleandoc(vdva_design.__doc__ or ""), "```", "",
             "A CONFIG (`Config` below) is what the command line takes: `None` (the paper's "
             "design), a preset name (`\"paper\"`, `\"paper-2\"`), a TOML path, or what `load` "
             "returns.", "",
             "Contents: " + ", ".join(f"`{n}`" for n in names) + ".", ""]
    for name in names:
        lines += _section(name, getattr(vdva_design, name))
    return "\n".join(lines).rstrip("\n") + "\n"


if __name__ == "__main__":     # python3 -m vdva_design.pipeline.api_reference > docs/api.md
    print(api_reference(), end="")
