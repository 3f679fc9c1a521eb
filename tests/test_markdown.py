"""The committed Markdown renders as GitHub would show it: tables, math, images, links.

Parsed with markdown-it-py (CommonMark + GFM tables) and its dollar-math plugin, the
same syntax GitHub renders: every ``$…$``/``$$…$$`` closes, every image and relative
link points at a file. Table widths are counted on the source lines, as GFM splits
them (the parser pads a short row and drops a long row's extra cells, so its tokens
cannot show a missing or extra cell): every row has as many cells as its header.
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


def row_cells(line: str) -> list[str]:
    """The cells of a GFM table row: split on every ``|`` not escaped by a backslash.

    GFM splits a row before any inline parsing, so a ``|`` inside a code span or
    ``$…$`` math splits the cell too unless written ``\\|``; the optional leading and
    trailing pipes open and close the row.
    """
    text = line.strip()
    cells, cell, escaped = [], [], False
    for ch in text:
        if ch == "|" and not escaped:
            cells.append("".join(cell))
            cell = []
        else:
            cell.append(ch)
        escaped = ch == "\\" and not escaped
    cells.append("".join(cell))
    if text.startswith("|"):
        cells = cells[1:]
    if len(cells) > 1 and text.endswith("|") and not cell:
        cells = cells[:-1]
    return [c.strip() for c in cells]


def source_tables(text: str) -> list[list[tuple[int, str]]]:
    """Each table of the page as its (line number, line) rows: the header, the delimiter
    row and every line up to the next blank line (GFM continues a table until one); a table
    indented inside a list item counts too."""
    lines = [*text.splitlines(), ""]
    tables = []
    for k, (a, b) in enumerate(itertools.pairwise(lines)):
        if a.lstrip().startswith("|") and re.match(r"\s*\|\s*:?-{3,}", b):
            end = next(j for j in range(k + 2, len(lines)) if not lines[j].strip())
            tables.append([(j + 1, lines[j]) for j in range(k, end)])
    return tables


def test_row_cells_sees_a_missing_or_an_extra_cell():
    """The width check can fail: rows one cell short or long are counted as such."""
    assert len(row_cells("| a | b | c |")) == 3
    assert len(row_cells("| a | b |")) == 2
    assert len(row_cells("| a | b | c | d |")) == 4
    assert len(row_cells("a | b | c")) == 3                     # pipes at the ends optional
    assert row_cells(r"| `--method paper\|place` | x |") == [r"`--method paper\|place`", "x"]
    assert len(row_cells("| `a|b` | $|x|$ |")) == 5             # GFM splits these too
    assert len(row_cells("| a | |")) == 2                         # an empty last cell counts
    broken = "| a | b | c |\n|---|---|---|\n| 1 | 2 | 3 |\n| 1 | 2 |\n"
    (table,) = source_tables(broken)
    assert [len(row_cells(line)) for _, line in table] == [3, 3, 3, 2]
    (indented,) = source_tables("- item\n\n  | a | b |\n  |---|---|\n  | 1 | 2 |\n")
    assert [len(row_cells(line)) for _, line in indented] == [2, 2, 2]


def _walk(tokens):
    for tok in tokens:
        yield tok
        if tok.children:
            yield from _walk(tok.children)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_page_renders(page):
    text = page.read_text()
    tokens = list(_walk(_parser().parse(text)))
    # tables: one table token per source table, every source row as wide as its header
    tables = source_tables(text)
    assert sum(t.type == "table_open" for t in tokens) == len(tables)
    for table in tables:
        (_, header), *rows = table
        width = len(row_cells(header))
        for number, line in rows:
            assert len(row_cells(line)) == width, (
                f"{page.name}:{number}: a row of {len(row_cells(line))} cells under a header of {width}")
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
