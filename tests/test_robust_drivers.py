"""The Monte Carlo study's verdicts: each disturbed axis's 5th percentile against the target,
and the drawn parameter that drives it (vdva_design.pipeline.robust_drivers).

Fast: the verdicts of synthetic records (known attenuation laws), the [robust] keys
``attenuation_target`` and ``omega_error``, the shared Ω error. The flown property on the
0.5 kg vehicle is in tests/test_robust_adaptive.py (slow).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from vdva_design.design import AXES, ConfigError
from vdva_design.pipeline.robust import prepare_study
from vdva_design.pipeline.robust_drivers import Attribution, axis_verdicts, divergence_driver, features
from vdva_design.pipeline.robust_results import robust_json_text, robust_markdown, summarize
from vdva_design.pipeline.robust_spec import robust_spec_from_dict, sample_run
from vdva_design.pipeline.robust_study import AxisRun, RunRecord, _run_inputs
from vdva_design.tuning.resolve import resolve

#: z at 20 rad/s, ψ and φ at 30 (one shared Ω draw): the records are synthetic, never flown.
QUICK = {"base": "paper-1", "duration": 1.5, "metrics_window": [0.5, 1.5],
         "disturbances": [dict(zip(("axis", "amplitude", "omega"), d, strict=True))
                          for d in (("z", 1.0, 20.0), ("psi", 0.2, 30.0), ("phi", 0.05, 30.0))]}
TABLE = {"runs": 40, "seed": 5, "scenario": "quick", "attenuation_target": 30.0,
         "disturbance_omega_error": {"dist": "uniform", "low": -0.05, "high": 0.05},
         "disturbance_amplitude_error": {"dist": "uniform", "low": -0.2, "high": 0.2}}


@pytest.fixture(scope="module")
def ctx():
    resolved = replace(resolve(None), raw={"scenarios": {"quick": QUICK}, "robust": TABLE})
    return prepare_study(resolved, backend="vm")[0]


def _records(ctx, law, lost=lambda p: False):
    """Synthetic records: run k's draws as the study draws them, attenuation ``law(p, axis)``."""
    out = []
    for k in range(ctx.spec.runs):
        p = sample_run(ctx.spec, k, n_frequencies=len(ctx.frequencies),
                       n_disturbances=len(ctx.scenario.disturbances))
        down = lost(p)
        axes = {a: AxisRun(bounded=not down, peak=0.0, rms=1e-3, attenuation_db=law(p, a))
                for a in AXES}
        out.append(RunRecord(index=k, parameters=p, error="diverged" if down else None,
                             time_s=None, baseline_error=None, axes=axes))
    return out


def _detuned(p, axis):
    """z loses 800 dB per unit |ε| of its 20 rad/s; φ, ψ keep 50 dB; x, y, θ have none."""
    if axis == "z":
        return 60.0 - 800.0 * abs(p["disturbance_omega_error"][0])
    return 50.0 if axis in ("phi", "psi") else None


def test_the_verdict_names_the_detuning_and_its_ranges_are_true(ctx):
    records = _records(ctx, _detuned)
    result = summarize(ctx, records, "fp")
    verdicts = {v.axis: v for v in result.verdicts()}
    assert sorted(verdicts) == ["phi", "psi", "z"]          # the disturbed axes only
    assert verdicts["phi"].met and verdicts["psi"].met and verdicts["phi"].driver is None
    z = verdicts["z"]
    assert not z.met and math.isclose(z.p5, result.axes["z"].attenuation_db[0])
    d = z.driver
    assert d.parameter == "|disturbance_omega_error at 20 rad/s|" and d.spearman < -0.99
    eps = [abs(r.parameters["disturbance_omega_error"][0]) for r in records]
    below = [e for e, r in zip(eps, records, strict=True) if r.axes["z"].attenuation_db < 30.0]
    rest = [e for e in eps if e not in below]
    assert z.below == len(below) > 0 and rest
    assert d.worse == (min(below), max(below)) and d.rest == (min(rest), max(rest))
    assert min(below) > 0.0375 > max(rest)                 # 60 − 800 |ε| < 30 ⇔ |ε| > 3.75 %
    text = robust_markdown(result)
    assert "- z: 5th percentile" in text and "below the 30 dB target" in text
    assert "|disturbance_omega_error at 20 rad/s| (Spearman ρ = −1.00)" in text
    assert "- phi: 5th percentile 50.0 dB over 40 bounded runs, at or above" in text
    data = json.loads(robust_json_text(result))
    assert data["targets"]["z"]["met"] is False and data["targets"]["psi"]["met"] is True
    assert data["targets"]["z"]["driver"]["parameter"].startswith("|disturbance_omega_error")
    assert data["divergence_driver"] is None and "Not bounded" not in text


def test_a_study_on_target_names_no_driver(ctx):
    result = summarize(ctx, _records(ctx, lambda p, a: 45.0 if a == "z" else None), "fp")
    (z,) = result.verdicts()
    assert z.met and z.driver is None and "at or above the 30 dB target" in z.line()


def test_divergence_driver_names_the_draw_that_goes_with_it(ctx):
    def lost(p):
        return p["disturbance_amplitude_error"][2] > 0.1      # φ's disturbance 10 % too strong
    records = _records(ctx, _detuned, lost)
    d = divergence_driver(ctx, records)
    assert d.parameter == "disturbance_amplitude_error of phi at 30 rad/s" and d.spearman > 0.8
    assert d.worse[0] > 0.1 >= d.rest[1]
    text = robust_markdown(summarize(ctx, records, "fp"))
    n = sum(map(lost, (r.parameters for r in records)))
    assert f"- Not bounded on every axis: {n} of 40 runs. They go with disturbance_amplitude" in text


def test_features_act_on_the_axes_they_push(ctx):
    p = sample_run(ctx.spec, 0, n_frequencies=2, n_disturbances=3)
    rec = RunRecord(index=0, parameters=p, error=None, time_s=None, baseline_error=None, axes={})
    z = features(ctx, rec, "z")
    assert set(z) == {"disturbance_omega_error at 20 rad/s", "|disturbance_omega_error at 20 rad/s|",
                      "disturbance_amplitude_error of z at 20 rad/s",
                      "|disturbance_amplitude_error of z at 20 rad/s|"}
    assert len(features(ctx, rec, None)) == 2 * (2 + 3)
    common = replace(ctx, spec=replace(ctx.spec, omega_error="common"))
    assert features(common, rec, "psi")["disturbance_omega_error at 30 rad/s"][0] == \
        p["disturbance_omega_error"][0]


def test_common_omega_error_scales_every_frequency_alike(ctx):
    assert ctx.spec.omega_error == "per-frequency"       # a fixed design's default
    common = replace(ctx, spec=replace(ctx.spec, omega_error="common"))
    p = sample_run(ctx.spec, 3, n_frequencies=2, n_disturbances=3)
    z, psi, phi = _run_inputs(common, p)[0].disturbances
    e = p["disturbance_omega_error"][0]
    assert math.isclose(z.omega, 20.0 * (1 + e)) and math.isclose(psi.omega, 30.0 * (1 + e))
    assert phi.omega == psi.omega


def test_rotor_driven_designs_share_the_omega_error(tmp_path):
    config = tmp_path / "rotor.toml"
    config.write_text('name = "rotor"\n[axes.z]\nabsorbers = [{ omega = 20.0, mass = 0.49, '
                      'source = "rotor", harmonic = 1.0, omega_min = 16.0, omega_max = 24.0 }]\n'
                      '[scenarios.quick]\nbase = "paper-1"\nduration = 1.5\n'
                      'disturbances = [{ axis = "z", amplitude = 1.0, omega = 20.0 }]\n'
                      '[robust]\nscenario = "quick"\n', encoding="utf-8")
    resolved = resolve(config)
    assert prepare_study(resolved, backend="vm")[0].spec.omega_error == "common"
    table = {"scenario": "quick", "omega_error": "per-frequency"}
    assert prepare_study(resolved, table, backend="vm")[0].spec.omega_error == "per-frequency"


@pytest.mark.parametrize(("table", "field"), [
    ({"attenuation_target": -1.0}, "robust.attenuation_target"),
    ({"attenuation_target": 500.0}, "robust.attenuation_target"),
    ({"attenuation_target": "30"}, "robust.attenuation_target"),
    ({"omega_error": "both"}, "robust.omega_error"),
])
def test_bad_keys_name_the_field(table, field):
    with pytest.raises(ConfigError, match=f"^{field.replace('.', '[.]')}: "):
        robust_spec_from_dict(table)


def test_defaults_and_json_form():
    spec = robust_spec_from_dict(None)
    assert spec.attenuation_target == 20.0 and spec.omega_error is None
    assert robust_spec_from_dict({"omega_error": "common"}).to_dict()["omega_error"] == "common"


def test_attribution_sentence():
    at = Attribution(axis="z", index=7, attenuation=11.9,
                     alone=(("mass_error", -0.086, 14.5), ("delay_samples", 1, None),
                            ("disturbance_omega_error", [0.02, -0.01], 79.7)))
    assert at.culprits(30.0) == ["mass_error", "delay_samples"]
    text = at.sentence(30.0)
    assert text.startswith("Run 7, at the 5th percentile (11.9 dB)")
    assert "mass_error −8.6 %: 14.5 dB; delay_samples 1 period: diverged; " \
           "disturbance_omega_error (+2, −1) %: 79.7 dB." in text
    assert text.endswith("Alone below the target: mass_error, delay_samples.")
    at = replace(at, alone=(("mass_error", 0.05, 40.0),))
    assert at.sentence(30.0).endswith("their combination does.")


def test_verdicts_without_bounded_runs(ctx):
    records = _records(ctx, _detuned, lambda p: True)
    verdicts = axis_verdicts(ctx, records, {"z": None, "phi": None, "psi": None})
    assert all(v.p5 is None and not v.met for v in verdicts)
    assert "no bounded run" in verdicts[0].line()
