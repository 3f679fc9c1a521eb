"""`vdva derive` end to end: outputs, exit codes, bad input, reproducibility."""

from pathlib import Path

import pytest
from click.testing import CliRunner

from vdva_design.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def derived(tmp_path_factory):
    out = tmp_path_factory.mktemp("deriv") / "d"
    result = CliRunner().invoke(main, ["derive", "--out", str(out)])
    return result, out


def test_derive_paper_design_exit_0(derived):
    result, out = derived
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["01-feedback-linearisation.md", "02-error-polynomial.md", "03-hurwitz.md",
                     "04-lyapunov.md", "05-rejection.md", "06-internal-model.md",
                     "07-resonant-equivalence.md", "README.md"]
    index = (out / "README.md").read_text()
    assert "every proof holds" in index and "FAILED" not in index
    assert "$$" in (out / "02-error-polynomial.md").read_text()


def test_committed_derivations_are_current(derived):
    """derivations/ is exactly what `vdva derive --out derivations` writes now."""
    _, out = derived
    committed = ROOT / "derivations"
    assert committed.is_dir(), "derivations/ missing: run `vdva derive --out derivations`"
    fresh = {p.name: p.read_bytes() for p in out.iterdir()}
    old = {p.name: p.read_bytes() for p in committed.iterdir() if p.is_file()}
    assert fresh.keys() == old.keys()
    for name in fresh:
        assert fresh[name] == old[name], f"derivations/{name} is stale: regenerate it"


def test_flipped_coupling_exits_1_and_says_which(tmp_path):
    out = tmp_path / "bad"
    result = CliRunner().invoke(main, ["derive", "--flip-coupling", "--out", str(out)])
    assert result.exit_code == 1
    assert "FAILED: Routh–Hurwitz stability [x]" in result.output
    assert "FAILED" in (out / "README.md").read_text()


@pytest.mark.parametrize(("toml", "field"), [
    ("[vehicle]\nmass = -1.0\n", "vehicle.mass"),
    ("[vehicle]\ninertia = [0.01, 0.0, 0.02]\n", "vehicle.inertia.Jy"),
    ("[axes.x]\nbeta0 = 0.0\nbeta1 = 1.0\n", "axes.x.beta0"),
    ("[axes.z]\nomega_n = 10.0\nzeta = -0.5\n", "axes.z.zeta"),
    ("[axes.psi]\nbeta0 = 1.0\nbeta1 = 1.0\nabsorbers = [{omega = -3.0, mass = 0.01}]\n",
     "axes.psi.absorbers[0].omega"),
    ("[axes.y]\nbeta0 = 1.0\nbeta1 = 1.0\nabsorbers = [{omega = 3.0, mass = 0.0}]\n",
     "axes.y.absorbers[0].mass"),
    ("[axes.y]\nbeta0 = 1.0\nbeta1 = 1.0\n"
     "absorbers = [{omega = 3.0, mass = 1.0}, {omega = 3.0, mass = 2.0}]\n",
     "axes.y.absorbers[1].omega"),
    ("[vehicle]\nmasss = 1.0\n", "vehicle.masss"),
    ("[controller]\nrate = 10.0\n", "controller.filter_omega"),
    ("not toml = = =\n", "bad.toml"),
])
def test_bad_config_exit_2_names_field_writes_nothing(tmp_path, toml, field):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml)
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["derive", str(cfg), "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert field in result.output
    assert result.output.startswith("error: ") and result.output.count("\n") == 1
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_missing_config_file_exit_2(tmp_path):
    result = CliRunner().invoke(main, ["derive", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "no such file or preset" in result.output


@pytest.mark.parametrize("command", ["derive", "design", "build", "simulate"])
@pytest.mark.parametrize("kind, words", [("directory", "is a directory"), ("binary", "is not a text file")])
def test_directory_or_binary_config_exit_2_in_one_line(tmp_path, command, kind, words):
    if kind == "directory":
        config = tmp_path / "configs"
        config.mkdir()
    else:
        config = tmp_path / "vehicle.toml"
        config.write_bytes(bytes(range(256)))
    out = tmp_path / "o"
    result = CliRunner().invoke(main, [command, str(config), "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert result.output.startswith("error: CONFIG: ") and words in result.output
    assert result.output.count("\n") == 1 and not out.exists()


def test_preset_name_is_a_config(tmp_path):
    result = CliRunner().invoke(main, ["derive", "paper-2", "--out", str(tmp_path / "o")])
    assert result.exit_code == 0, result.output
    assert "Design **paper-2**" in (tmp_path / "o" / "README.md").read_text()
