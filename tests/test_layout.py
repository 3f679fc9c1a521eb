"""The package layout shows the pipeline (issue 10): stages in order, small modules, no hidden imports.

These tests read the source only (``ast``); they import nothing of vdva.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "vdva_design"

#: The stages in dependency order: a module may import from its own stage and earlier ones.
#: ``design``/``validation``/``config``/``fileio``/``scenarios`` are the inputs; then the model,
#: its proofs, the numeric analysis, tuning, the C, simulation, the report, the pipeline
#: and the command line (ARCHITECTURE.md).
STAGES = ("design", "config_schema", "validation", "config", "fileio", "scenarios", "model", "proofs",
          "analysis", "tuning", "codegen", "sim", "identify", "report", "pipeline", "cli")

#: Largest module, lines (the issue's "about 400").
MAX_LINES = 420

#: Imports allowed inside functions: optional dependencies only.
OPTIONAL = ("matplotlib", "dask", "distributed")


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _stage(path: Path) -> str | None:
    rel = path.relative_to(PACKAGE)
    head = rel.parts[0].removesuffix(".py")
    return head if head in STAGES else None


def _imported_stage(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "vdva_design" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in STAGES else None


def _ids(paths):
    return [str(p.relative_to(PACKAGE)) for p in paths]


MODULES = _modules()


def test_every_module_belongs_to_a_stage():
    loose = [p for p in MODULES if _stage(p) is None
             and p.relative_to(PACKAGE).name not in ("__init__.py", "__main__.py")]
    assert not loose, f"modules outside the stages {STAGES}: {_ids(loose)}"


@pytest.mark.parametrize("path", MODULES, ids=_ids(MODULES))
def test_module_is_small(path):
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES, f"{path.name}: {n} lines > {MAX_LINES}; split it by what it holds"


@pytest.mark.parametrize("path", MODULES, ids=_ids(MODULES))
def test_imports_follow_the_stages(path):
    tree = ast.parse(path.read_text())
    own = _stage(path)
    if own is None:
        return
    late = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path.name}:{node.lineno}: relative import"
            target = _imported_stage(node.module or "")
        elif isinstance(node, ast.Import):
            target = next((_imported_stage(a.name) for a in node.names
                           if _imported_stage(a.name)), None)
        else:
            continue
        if target is not None and STAGES.index(target) > STAGES.index(own):
            late.append(f"line {node.lineno}: {own} imports from the later stage {target}")
    assert not late, "\n".join(late)


@pytest.mark.parametrize("path", MODULES, ids=_ids(MODULES))
def test_no_function_local_imports(path):
    tree = ast.parse(path.read_text())
    local = []
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            if not all(n.split(".")[0] in OPTIONAL for n in names):
                local.append(f"line {node.lineno}: {', '.join(names)} in {fn.name}()")
    assert not local, "\n".join(local)


@pytest.mark.parametrize("path", [p for p in MODULES if p.name not in ("__init__.py", "__main__.py")],
                         ids=_ids([p for p in MODULES if p.name not in ("__init__.py", "__main__.py")]))
def test_all_lists_only_what_the_module_defines(path):
    """No re-exports: ``__all__`` names what this module defines, nothing it imports."""
    tree = ast.parse(path.read_text())
    defined, public = set(), None
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            defined.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if isinstance(t, ast.Name):
                    if t.id == "__all__":
                        public = ast.literal_eval(node.value)
                    defined.add(t.id)
    assert public is not None, f"{path.name} has no __all__"
    foreign = sorted(set(public) - defined)
    assert not foreign, f"{path.name} re-exports {foreign}"
