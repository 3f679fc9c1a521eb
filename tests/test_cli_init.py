"""``vdva init``: a commented starter CONFIG of every key that the other commands accept."""

from __future__ import annotations

import os
import tomllib

import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.config_schema.render import describe
from vdva_design.config_schema.schema import KEYS, TABLES, children
from vdva_design.design import paper_design
from vdva_design.tuning.resolve import design_fingerprint, resolve


def _run(*args, cwd):
    """``vdva ARGS`` run in the folder ``cwd`` (whatever a command writes by default lands there)."""
    here = os.getcwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(main, list(args), catch_exceptions=False)
    finally:
        os.chdir(here)


def test_the_starter_passes_vdva_design(tmp_path):
    result = _run("init", "demo", cwd=tmp_path)
    assert result.exit_code == 0, result.output
    raw = tomllib.loads((tmp_path / "demo.toml").read_text(encoding="utf-8"))
    assert raw["name"] == "demo" and raw["vehicle"]["mass"] == paper_design().vehicle.mass
    design = _run("design", "demo.toml", cwd=tmp_path)
    assert design.exit_code == 0, design.output


def test_the_starter_is_the_papers_design_through_resolve(tmp_path):
    """Every key it sets, at the paper's values, resolves to the paper's design (Table 1, Eq. 22)."""
    assert _run("init", "paper", "-o", ".", cwd=tmp_path).exit_code == 0
    resolved = resolve(tmp_path / "paper.toml")
    assert resolved.design == paper_design()
    assert resolved.fingerprint == design_fingerprint(paper_design())


def test_every_key_is_written_with_its_unit_and_meaning(tmp_path):
    result = _run("init", "q", "--out", "-", cwd=tmp_path)
    assert result.exit_code == 0, result.output
    text = result.stdout
    flat = " ".join(line.lstrip("# ").strip() for line in text.splitlines())
    for k in KEYS:
        if k.type in TABLES and not k.type.endswith("or table"):
            continue
        assert f"{k.name} = " in text, k.path
        assert describe(k).split(".")[0].replace("  ", " ") in flat, k.path
    assert not list(tmp_path.iterdir()), "--out - writes no file"


def test_the_options_are_the_schemas_keys_and_scale_the_paper_loop(tmp_path):
    helptext = _run("init", "--help", cwd=tmp_path).output
    for k in (*children("vehicle"), *children("controller")):
        assert "--" + k.name.replace("_", "-") in helptext, k.path
    result = _run("init", "big", "--mass", "1.96", "--rate", "500", "--precision", "float",
                  cwd=tmp_path)
    assert result.exit_code == 0, result.output
    raw = tomllib.loads((tmp_path / "big.toml").read_text(encoding="utf-8"))
    assert (raw["vehicle"]["mass"], raw["controller"]["rate"], raw["controller"]["precision"]) == \
        (1.96, 500.0, "float")
    paper = paper_design()
    # twice the mass: twice the x gains, absorber mass and thrust limit (the paper's loop, Eq. 17)
    assert raw["axes"]["x"]["beta0"] == 2 * paper.axes["x"].beta0
    assert raw["axes"]["x"]["absorbers"][0]["mass"] == 2 * paper.axes["x"].absorbers[0].mass
    assert raw["controller"]["max_thrust"] == 2 * paper.controller.max_thrust
    assert raw["axes"]["phi"]["beta0"] == paper.axes["phi"].beta0        # the inertia is the paper's


def test_an_existing_file_is_not_overwritten_without_force(tmp_path):
    target = tmp_path / "q.toml"
    target.write_text("# mine\n", encoding="utf-8")
    refused = _run("init", "q", cwd=tmp_path)
    assert refused.exit_code == 2
    assert len(refused.stderr.strip().splitlines()) == 1 and "--force" in refused.stderr
    assert target.read_text(encoding="utf-8") == "# mine\n"
    forced = _run("init", "q", "--force", cwd=tmp_path)
    assert forced.exit_code == 0, forced.output
    assert tomllib.loads(target.read_text(encoding="utf-8"))["name"] == "q"
    (tmp_path / "sub" / "q.toml").mkdir(parents=True)          # NAME.toml is a folder there
    assert _run("init", "q", "-o", "sub", "--force", cwd=tmp_path).exit_code == 2
    assert _run("init", "r", "-o", "sub", cwd=tmp_path).exit_code == 0
    assert (tmp_path / "sub" / "r.toml").is_file()


def test_a_bad_value_is_exit_2_naming_the_key(tmp_path):
    result = _run("init", "q", "--mass", "-1", cwd=tmp_path)
    assert result.exit_code == 2
    assert result.stderr.strip() == "error: vehicle.mass: must be in 0.001..10000 kg, got -1"
    heavy = _run("init", "q", "--mass", "5", "--max-thrust", "30", cwd=tmp_path)
    assert heavy.exit_code == 2 and "controller.max_thrust" in heavy.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_the_starter_builds(tmp_path):
    """The one end-to-end run (a build takes one to three minutes)."""
    assert _run("init", "demo", cwd=tmp_path).exit_code == 0
    result = _run("build", "demo.toml", "--out", "out", cwd=tmp_path)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out" / "reports" / "README.md").is_file()
