"""MISRA C:2012 (cppcheck's addon, by rule number) on the generated C of every build.

Every finding must be of a rule in the documented deviation list
(:data:`vdva_design.codegen.misra.DEVIATIONS`, also in the generated README); a new
departure fails here. Needs cppcheck (Debian package ``cppcheck``): skips without it, fails
when ``CI`` is set. About 3 s a build.
"""

from __future__ import annotations

import pytest
from codegen_support import require_tool

from vdva_design.codegen.generate import generate, write_code
from vdva_design.codegen.misra import DEVIATIONS, deviation_table, misra_findings, undocumented
from vdva_design.design import paper_design

pytestmark = pytest.mark.tools

BUILDS = {
    "default": {},
    "float": {"precision": "float"},
    "specialised wrench-only float": {"precision": "float", "specialise": True, "rotors": False},
}


@pytest.mark.parametrize("build", sorted(BUILDS))
def test_generated_c_has_only_documented_misra_deviations(build, tmp_path):
    require_tool("cppcheck")
    code = generate(paper_design(), check=False, **BUILDS[build])
    write_code(code, tmp_path)
    findings = misra_findings(tmp_path / "vdva.c")
    assert findings, "the addon reported nothing: is it running?"
    assert undocumented(findings) == []
    assert "| 17.7 | Required |" in (tmp_path / "README.md").read_text(encoding="utf-8")


def test_the_check_fails_on_an_undocumented_departure(tmp_path):
    """A goto (rule 15.1, not deviated from) in the generated file is reported as undocumented."""
    require_tool("cppcheck")
    code = generate(paper_design(), check=False, precision="float", specialise=True, rotors=False)
    write_code(code, tmp_path)
    c = tmp_path / "vdva.c"
    c.write_text(c.read_text(encoding="utf-8")
                 + "\nint vdva_jump(int x);\nint vdva_jump(int x) {\n  if (x > 0) {\n    goto done;\n"
                   "  }\n  x = 1;\ndone:\n  return x;\n}\n", encoding="utf-8")
    assert "15.1" not in DEVIATIONS
    assert any(rule == "15.1" for rule, _ in undocumented(misra_findings(c)))


def test_deviation_table_lists_every_rule_with_a_category():
    table = deviation_table("q")
    assert all(cat in ("Required", "Advisory", "Mandatory") and why for cat, why in DEVIATIONS.values())
    assert all(f"| {rule} |" in table for rule in DEVIATIONS) and "<prefix>" not in table
