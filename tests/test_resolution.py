"""One design everywhere: every command resolves a CONFIG to the same tuned design.

Through the CLI, for a config tuned ``optimal`` (the paper's vehicle) and one tuned
``place`` on a vehicle of its own: the gains in ``vdva codegen``'s C, in ``vdva
simulate``'s ``metrics.json``, in ``vdva report``'s README and in ``vdva design
--format json`` agree, under one fingerprint. And ``vdva simulate`` on a design that
fails its checks says so first and exits 1.
"""

from __future__ import annotations

import json
import re

import pytest
from click.testing import CliRunner

from vdva_design.cli import main
from vdva_design.design import AXES, paper_design
from vdva_design.scenarios.parse import get_scenario
from vdva_design.tuning.resolve import design_fingerprint, resolve, resolve_scenario

#: Both configs carry a 2 s scenario so that ``vdva report`` (which simulates
#: the configured scenarios) stays short.
_SHORT = """
[scenarios.short]
base = "paper-1-disturbed"
duration = 2.0
[build]
scenarios = ["short"]
"""

CONFIGS = {
    "optimal": '[tuning]\nmethod = "optimal"\n' + _SHORT,
    "place": """
name = "heavy"
[vehicle]
mass = 1.5
inertia = [0.02, 0.02, 0.04]
arm_length = 0.3
[tuning]
method = "place"
[tuning.place.x]
omega_n = 4.0
zeta = 0.9
[tuning.place.z]
omega_n = 20.0
zeta = 1.0
""" + _SHORT,
}

#: A C parameter literal of vdva.c's initialiser: ``25.0 /* beta0_x */,``.
_C_LITERAL = re.compile(r"^\s*([-+0-9.eE]+)\s*/\*\s*(\w+)\s*\*/,?\s*$", re.M)
_FINGERPRINT = re.compile(r"design fingerprint: `?([0-9a-f]{12})`?", re.I)
_REPORT_NAMES = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}


def _cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module", params=sorted(CONFIGS))
def outputs(request, tmp_path_factory):
    """``vdva design --format json``, ``vdva codegen`` and ``vdva simulate`` on one config."""
    tmp = tmp_path_factory.mktemp(request.param)
    cfg = tmp / "config.toml"
    cfg.write_text(CONFIGS[request.param])
    design = _cli("design", cfg, "--format", "json")
    assert design.exit_code == 0, design.output
    code = _cli("codegen", cfg, "--out", tmp / "c")
    assert code.exit_code == 0, code.output
    sim = _cli("simulate", cfg, "--scenario", "short", "--no-plots", "--no-baseline",
               "--out", tmp / "sim")
    assert sim.exit_code == 0, sim.output
    return {"method": request.param, "config": cfg, "tmp": tmp,
            "design": json.loads(design.stdout),
            "header": (tmp / "c" / "vdva.h").read_text(),
            "source": (tmp / "c" / "vdva.c").read_text(),
            "metrics": json.loads((tmp / "sim" / "metrics.json").read_text())}


def _gains_of_design_json(js) -> dict:
    return {a: (js["axes"][a]["beta0"], js["axes"][a]["beta1"],
                [(ab["omega"], ab["stiffness"]) for ab in js["axes"][a]["absorbers"]])
            for a in AXES}


def _gains_of_c(source: str) -> dict:
    values = {name: float(v) for v, name in _C_LITERAL.findall(source)}
    out = {}
    for a in AXES:
        n = len([k for k in values if re.fullmatch(rf"omega_{a}_\d+", k)])
        out[a] = (values[f"beta0_{a}"], values[f"beta1_{a}"],
                  [(values[f"omega_{a}_{k}"], values[f"ka_{a}_{k}"]) for k in range(n)])
    return out


def _gains_of_metrics(metrics) -> dict:
    axes = metrics["design"]["axes"]
    return {a: (axes[a]["beta0"], axes[a]["beta1"],
                [(ab["omega"], ab["stiffness"]) for ab in axes[a]["absorbers"]]) for a in AXES}


def _assert_same_gains(got: dict, want: dict, rel: float) -> None:
    for a in AXES:
        b0, b1, abs_got = got[a]
        w0, w1, abs_want = want[a]
        assert b0 == pytest.approx(w0, rel=rel), a
        assert b1 == pytest.approx(w1, rel=rel), a
        assert len(abs_got) == len(abs_want), a
        for (om, ka), (wom, wka) in zip(abs_got, abs_want, strict=True):
            assert om == pytest.approx(wom, rel=rel) and ka == pytest.approx(wka, rel=rel), a


def test_codegen_and_simulate_use_the_tuned_design(outputs):
    js = outputs["design"]
    assert js["tuning"]["method"] == outputs["method"] and js["passed"] is True
    want = _gains_of_design_json(js)
    # the C literals are repr() of the doubles: equal to 1e-15
    _assert_same_gains(_gains_of_c(outputs["source"]), want, rel=1e-15)
    _assert_same_gains(_gains_of_metrics(outputs["metrics"]), want, rel=0.0)
    # the tuned gains, not the untuned [axes] numbers (the paper's): x's β1 is 1.0 there
    assert js["axes"]["x"]["beta1"] > 2.0 * paper_design().axes["x"].beta1


def test_one_fingerprint_in_every_artifact(outputs):
    fp = outputs["design"]["fingerprint"]
    assert re.fullmatch(r"[0-9a-f]{12}", fp)
    assert _FINGERPRINT.findall(outputs["header"]) == [fp]
    m = outputs["metrics"]
    assert m["design_fingerprint"] == fp and m["design_passed"] is True and m["design_failures"] == []
    assert m["design"]["method"] == outputs["method"]
    assert resolve(outputs["config"]).fingerprint == fp


def test_design_toml_is_a_config_of_the_same_design(outputs):
    out = outputs["tmp"] / "design.toml"
    res = _cli("design", outputs["config"], "--out", out)
    assert res.exit_code == 0, res.output
    text = out.read_text()
    fp = outputs["design"]["fingerprint"]
    assert _FINGERPRINT.findall(text) == [fp]
    again = json.loads(_cli("design", out, "--format", "json").stdout)   # re-tuned: the same
    assert again["fingerprint"] == fp


@pytest.mark.slow
def test_report_states_the_same_gains_and_fingerprint(outputs):
    out = outputs["tmp"] / "report"
    res = _cli("report", outputs["config"], "--out", out)
    assert res.exit_code == 0, res.output
    text = (out / "README.md").read_text()
    fp = outputs["design"]["fingerprint"]
    top = "\n".join(text.splitlines()[:5])
    assert f"Design fingerprint: `{fp}`" in top
    want = _gains_of_design_json(outputs["design"])
    for a in AXES:
        row = re.search(rf"^\| {_REPORT_NAMES[a]} \| ([^|]+) \| ([^|]+) \| ([^|]+) \|$", text, re.M)
        assert row, a
        cells = [c.strip() for c in row.groups()]
        b0, b1, _ = want[a]
        assert float(cells[0]) == pytest.approx(b0, rel=5e-4), a        # 4 significant digits
        assert float(cells[1]) == pytest.approx(b1, rel=5e-4), a
        omegas = [float(part.split(",")[0]) for part in cells[2].split(";")]
        assert omegas == pytest.approx([om for om, _ in want[a][2]], rel=5e-3), a  # 3 digits


def test_simulate_on_a_failing_design_exits_1_and_says_why_first(tmp_path):
    cfg = tmp_path / "slow.toml"
    cfg.write_text("[controller]\nrate = 40.0\nfilter_omega = 100.0\n")
    out = tmp_path / "run"
    res = CliRunner().invoke(main, ["simulate", str(cfg), "--duration", "2", "--no-plots",
                                    "--out", str(out)])
    assert res.exit_code == 1, res.output
    assert "error: design fails its checks:" in res.stderr
    assert "theta: sampled loop unstable" in res.stderr
    said = res.output.index("error: design fails its checks:")
    assert said < res.output.index(": wrote ")              # before any result is printed
    metrics = json.loads((out / "metrics.json").read_text())  # the run is still written
    assert metrics["status"] == "ok"
    assert metrics["design_passed"] is False
    assert any("theta: sampled loop unstable" in f for f in metrics["design_failures"])
    assert metrics["design_fingerprint"] == resolve(cfg).fingerprint


def test_presets_and_scenario_designs_resolve_with_the_paper_method():
    none, paper2 = resolve(None), resolve("paper-2")
    assert none.tuning.method == "paper" and not none.config_given and paper2.config_given
    assert none.design == paper_design() and paper2.design == paper_design(2)
    assert none.fingerprint == design_fingerprint(paper_design())
    own = resolve_scenario(get_scenario("paper-2.1"))          # names the paper-2 preset
    assert own.design == paper_design(2) and own.fingerprint == paper2.fingerprint
    assert resolve_scenario(get_scenario("paper-1")).fingerprint == none.fingerprint
    # without CONFIG a scenario runs its own preset; with one (paper-2 here), CONFIG's design
    assert resolve_scenario(get_scenario("paper-2.1"), none).fingerprint == paper2.fingerprint
    assert resolve_scenario(get_scenario("paper-1"), paper2) is paper2
