"""The committed Markdown renders as GitHub would show it: tables, math, images, links.

Parsed with markdown-it-py (CommonMark + GFM tables) and its dollar-math plugin, the
same syntax GitHub renders: every table has as many cells per row as its header, every
``$…$``/``$$…$$`` closes, every image and relative link points at a file.
"""

import itertools
import re
from pathlib import Path

import pytest
from markdown_it import MarkdownIt
from mdit_py_plugins.dollarmath import dollarmath_plugin

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "reports").glob("*.md"),
                *(ROOT / "derivations").glob("*.md"), *(ROOT / "codegen").glob("*.md")])


def _parser() -> MarkdownIt:
    return MarkdownIt("commonmark").enable("table").use(dollarmath_plugin, double_inline=True)


def _walk(tokens):
    for tok in tokens:
        yield tok
        if tok.children:
            yield from _walk(tok.children)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_page_renders(page):
    text = page.read_text()
    tokens = list(_walk(_parser().parse(text)))
    # tables: one table token per source table, rows as wide as the header
    lines = text.splitlines()
    source_tables = sum(1 for a, b in itertools.pairwise(lines)
                        if a.startswith("|") and re.match(r"\|\s*:?-{3,}", b))
    assert sum(t.type == "table_open" for t in tokens) == source_tables
    header = width = None
    for tok in tokens:
        if tok.type == "table_open":
            header = None
        elif tok.type == "tr_open":
            width = 0
        elif tok.type in ("th_open", "td_open"):
            width += 1
        elif tok.type == "tr_close":
            if header is None:
                header = width
            assert width == header, f"{page.name}: a row of {width} cells under a header of {header}"
    # math: no stray dollar left in the text once math is parsed
    for tok in tokens:
        if tok.type == "text":
            assert "$" not in tok.content, f"unbalanced math near: {tok.content[:80]!r}"
    if page.parent.name in ("derivations", "reports"):
        assert any(t.type.startswith("math") for t in tokens)
    # images and relative links resolve
    for tok in tokens:
        target = tok.attrs.get("src") or tok.attrs.get("href") if tok.attrs else None
        if target and not target.startswith(("http", "#", "mailto:")):
            assert (page.parent / target.split("#")[0]).exists(), f"{page.name}: {target}"
