"""The public API is documented: docs/api.md is the reference generated from the docstrings."""

from pathlib import Path

import vdva_design
from vdva_design.pipeline.api_reference import api_reference

ROOT = Path(__file__).resolve().parents[1]


def test_committed_api_reference_is_current():
    """Regenerate with ``python3 -m vdva_design.pipeline.api_reference > docs/api.md``."""
    assert (ROOT / "docs" / "api.md").read_text() == api_reference()


def test_every_public_name_has_a_documented_section():
    text = api_reference()
    for name in vdva_design.__all__:
        assert f"## `{name}" in text, name
        obj = getattr(vdva_design, name)
        assert not callable(obj) or (obj.__doc__ or "").strip(), name
    assert "../" not in text
