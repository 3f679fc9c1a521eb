"""The derivation pages, ``derivations/``: their one writer (``vdva derive`` and ``vdva build``).

The pages themselves are rendered by :func:`vdva_design.proofs.markdown.render_derivations`;
this writes them, UTF-8 with ``\\n`` line ends whatever the platform's locale, so the two
commands write the same bytes.

Examples
--------
>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> write_derivations({"README.md": "# Proofs — ψ\\n"}, folder)
['README.md']
>>> (folder / "README.md").read_bytes().decode("utf-8")
'# Proofs — ψ\\n'
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

__all__ = ["write_derivations"]


def write_derivations(pages: Mapping[str, str], folder: str | Path) -> list[str]:
    """Write ``pages`` (file name → Markdown, :func:`~vdva_design.proofs.markdown.render_derivations`)
    into ``folder`` (created); return the names written, sorted."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in pages.items():
        with open(folder / name, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
    return sorted(pages)
