"""One set of CLI conventions: ``-o, --out DIR`` on every command, a folder, by default the
command's folder of the build's layout in ``vdva-out/``; an option shared by several commands
has the same short form on each; a command writes under its folder and nowhere else."""

from __future__ import annotations

import re
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.cli._common import LAYOUT, OUT_ROOT, default_out

ROOT = Path(__file__).resolve().parents[1]
#: A design with no absorber: every stage of it is quick (derive ≈ 1 s).
PD_ONLY = "".join(f"[axes.{a}]\nabsorbers = []\n" for a in ("x", "y", "z", "phi", "theta", "psi"))


def _commands() -> dict[str, click.Command]:
    ctx = click.Context(main)
    return {name: main.get_command(ctx, name) for name in main.list_commands(ctx)}


def _options(command: click.Command) -> dict[str, click.Option]:
    return {max(p.opts, key=len): p for p in command.params if isinstance(p, click.Option)}


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


@pytest.mark.parametrize("name", list(_commands()))
def test_every_command_lists_out_dir(name):
    result = CliRunner().invoke(main, [name, "--help"])
    assert result.exit_code == 0, result.output
    assert "-o, --out DIR" in result.output, name


def test_an_option_has_one_short_form_on_every_command():
    seen: dict[str, dict[str, tuple[str, ...]]] = {}
    for name, command in _commands().items():
        for long, option in _options(command).items():
            shorts = tuple(sorted(o for o in option.opts if not o.startswith("--")))
            seen.setdefault(long, {})[name] = shorts
    for long, by_command in seen.items():
        assert len(set(by_command.values())) == 1, (long, by_command)
    assert all(s == ("-o",) for s in seen["--out"].values())


def test_the_default_folders_are_the_builds():
    """Each command's default ``--out`` is ``vdva-out/<folder>``, and the folders are those the
    README lists for ``vdva build`` (``compare`` has none in the build)."""
    commands = _commands()
    assert _options(commands["build"])["--out"].default == OUT_ROOT
    for name in ("derive", "codegen", "report", "robust", "compare"):
        assert _options(commands[name])["--out"].default == default_out(name), name
    for name in ("design", "simulate"):       # printed / named by the scenario: in the help
        assert _options(commands[name])["--out"].default is None
    assert set(LAYOUT) | {"build"} <= set(commands)
    readme = (ROOT / "README.md").read_text()
    section = re.search(r"## What `vdva build` leaves in `vdva-out/`\n(.*?)\n## ", readme, re.S).group(1)
    listed = {m.split("/")[0] for m in re.findall(r"^\| `([^`]+)` \|", section, re.M)}
    assert listed == set(LAYOUT.values()) - {"compare"}


@pytest.mark.parametrize(("name", "args", "files"), [
    ("design", [], ["design.json", "design.toml"]),
    ("derive", [], ["README.md"]),
    ("codegen", ["--prefix", "pd"], ["pd.c", "pd.h"]),
])
def test_a_command_writes_under_its_folder_only(tmp_path, monkeypatch, name, args, files):
    """``-o DIR`` nested two levels deep: DIR holds the output, nothing else appears."""
    (tmp_path / "pd.toml").write_text(PD_ONLY)
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, [name, "pd.toml", *args, "-o", "a/b"])
    assert result.exit_code == 0, result.output
    written = _files(tmp_path)
    assert set(written) - {"pd.toml"} == {f"a/b/{f}" for f in _files(tmp_path / "a" / "b")}
    assert {f"a/b/{f}" for f in files} <= set(written)


@pytest.mark.parametrize("name", ["derive", "codegen"])
def test_without_out_a_command_writes_its_build_folder(tmp_path, monkeypatch, name):
    (tmp_path / "pd.toml").write_text(PD_ONLY)
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, [name, "pd.toml"])
    assert result.exit_code == 0, result.output
    written = set(_files(tmp_path)) - {"pd.toml"}
    assert written and all(f.startswith(f"{OUT_ROOT}/{LAYOUT[name]}/") for f in written), written
