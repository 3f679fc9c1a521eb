"""The vehicle-level tuner on the four example vehicles, 25 g to 5 kg (examples/*.toml).

Each config gives only the vehicle, the controller limits and the absorber frequencies
(several axes, two absorbers on one axis, an attitude absorber below 50 rad/s); the
``optimal`` method chooses every gain. The design must pass every check, keep the
cascade's time-scale separation, and not depend on round-off: perturbing every input
by 1e-12 (relative) gives the same design to 1e-6 — or, where no design meets the
check (:data:`NO_DESIGN`), the tuner must say so. The slow test runs ``vdva build``
on each example: its exit code is the verdict (:data:`EXPECTED_EXIT`, with the reason), and
where it flies, the attenuation at every tuned frequency is read from ``metrics.json``.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from vdva_design.analysis.checks import check_design
from vdva_design.cli import main
from vdva_design.cli._common import LAYOUT
from vdva_design.config import resolve_design
from vdva_design.design import AXES, Absorber
from vdva_design.tuning.cascade import SEPARATION_MIN
from vdva_design.tuning.resolve import resolve

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
VEHICLES = sorted(EXAMPLES.glob("*.toml"))
NAMES = [p.stem for p in VEHICLES]

#: Vehicles no design of ``optimal`` flies, and why: their x, y absorbers need φ, θ poles at or
#: above s_min·Ω (the separation), and at their motor lag no such attitude loop keeps the
#: vehicle's hover loop stable with the yaw mixing φ and θ (the paper's attitude law; the
#: rigid body flips there too). The tuner must say so, naming the binding constraint.
NO_DESIGN = {"quad-500g": "hover loop at τ_m = 20 ms: 15.5 ms allowed",
             "heavy-5kg": "hover loop at τ_m = 40 ms: 9.67 ms allowed"}
#: Vehicles whose design passes the check but whose disturbed flight the rigid body cannot
#: fly: quad-1500g's yaw disturbance (0.2 N·m) asks for nearly all of the rotors' yaw authority
#: (about 0.24 N·m), which the check's lag limit does not model. The build's rigid-body flight
#: finds it, so the build fails with the cause.
RIGID_FAILS = {"quad-1500g"}
#: ``vdva build``'s exit code on each example, and why.
EXPECTED_EXIT = {
    "whoop-25g": (0, "the design passes every check and the rigid body flies its scenario"),
    "quad-500g": (1, f"no design: {NO_DESIGN['quad-500g']}"),
    "heavy-5kg": (1, f"no design: {NO_DESIGN['heavy-5kg']}"),
    "quad-1500g": (1, "the rigid body diverges: the yaw disturbance (0.2 N·m) nearly exhausts the "
                      "rotors' yaw authority (about 0.24 N·m)"),
}


#: The examples whose optimal tuning takes 10–15 s each: their design tests are slow ones
#: (quad-500g stays in the quick tier).
_HEAVY = ("heavy-5kg", "quad-1500g", "whoop-25g")


@pytest.fixture(scope="module", ids=NAMES, params=[
    pytest.param(p, marks=pytest.mark.slow) if p.stem in _HEAVY else p for p in VEHICLES])
def resolved(request):
    return resolve(str(request.param))


def test_every_example_is_described():
    """examples/README.md names every example, and the build's exit code is known for each."""
    readme = (EXAMPLES / "README.md").read_text()
    assert set(EXPECTED_EXIT) == set(NAMES)
    assert {n for n, (code, _) in EXPECTED_EXIT.items() if code} == set(NO_DESIGN) | RIGID_FAILS
    for name in NAMES:
        assert f"`{name}.toml`" in readme, name


def test_the_vehicles_span_the_range():
    designs = [resolve_design(str(p))[0] for p in VEHICLES]
    masses = sorted(d.vehicle.mass for d in designs)
    assert len(designs) >= 4 and masses[0] <= 0.025 and masses[-1] >= 5.0
    assert any(max(d.absorber_counts()) >= 2 for d in designs)      # two absorbers on one axis
    assert any(ab.omega < 50.0 for d in designs for a in ("phi", "theta")
               for ab in d.axes[a].absorbers)                       # a slow attitude absorber


def test_optimal_designs_every_vehicle(resolved):
    """A design that passes every check, or the tuner says it cannot, naming the binding
    constraint — never a failing design called passing."""
    design = resolved.design
    check = check_design(design)
    if design.name in NO_DESIGN:
        fails = resolved.tuning.failures()
        assert not check.passed and fails, NO_DESIGN[design.name]
        assert all("binding: motor_lag" in f or "hover loop" in f for f in fails), fails
        assert {f.split(":")[0] for f in fails} <= {"phi", "theta"}
        return
    assert check.passed, check.failures()
    assert resolved.tuning.failures() == []
    assert check.separation >= SEPARATION_MIN
    for axis in AXES:
        t = resolved.tuning.axes[axis]
        assert "separation" not in t.binding
        if not design.axes[axis].absorbers:
            # a PD axis sits inside the cascade, critically damped — not at its β1 ceiling
            poles = t.poles
            assert np.all(poles.real < 0) and t.damping == pytest.approx(1.0, abs=1e-3)
            assert t.loop.beta1 < 0.5 * t.bounds.beta1_max


def _perturbed(design, eps: float):
    v = design.vehicle
    vehicle = replace(v, mass=v.mass * (1 + eps), arm_length=v.arm_length * (1 - eps),
                      inertia=tuple(j * (1 + eps * (k + 1)) for k, j in enumerate(v.inertia)))
    axes = {a: replace(design.axes[a], absorbers=tuple(
        Absorber(omega=ab.omega * (1 - eps), mass=ab.mass) for ab in design.axes[a].absorbers))
        for a in AXES}
    controller = replace(design.controller, rate=design.controller.rate * (1 + eps))
    return replace(design, vehicle=vehicle, controller=controller, axes=axes)


def test_the_design_does_not_depend_on_round_off(resolved):
    """Every input × (1 ± 1e-12) → the same design.

    Where the optimum sits on bounds that are vertices of the programme (pole bounds,
    closed-form designs) the gains agree to 1e-6. With a stated motor time constant the
    attitude optimum lies on a smooth constraint surface (the sampled loop's spectral radius
    with the lag), which SLSQP reaches only to its tolerance, and the position axes inherit
    it through ω_att: there the property is the optimum itself, the same decay rate and gains
    to 1e-3, and both designs pass the check.
    """
    from vdva_design.analysis.checks import check_design
    from vdva_design.tuning.options import tuning_options
    from vdva_design.tuning.tune import tune

    base = resolved.design
    again = tune(_perturbed(base, 1e-12), **tuning_options(resolved.raw.get("tuning")))
    for axis in AXES:
        a, b = base.axes[axis], again.design.axes[axis]
        rel = 1e-3 if base.vehicle.motor_time_constant > 0 else 1e-6
        assert again.axes[axis].decay_rate == pytest.approx(
            resolved.tuning.axes[axis].decay_rate, rel=rel), axis
        assert b.beta0 == pytest.approx(a.beta0, rel=rel), axis
        assert b.beta1 == pytest.approx(a.beta1, rel=rel), axis
        for x, y in zip(a.absorbers, b.absorbers, strict=True):
            assert y.mass == pytest.approx(x.mass, rel=rel), axis
    assert check_design(again.design).passed == (base.name not in NO_DESIGN)


@pytest.mark.slow
@pytest.mark.parametrize("path", VEHICLES, ids=NAMES)
def test_build_flies_every_example(path, tmp_path, monkeypatch):
    """``vdva build EXAMPLE --out tmp``: the exit code of :data:`EXPECTED_EXIT`, with its reason;
    ≥ 40 dB at every tuned frequency where it is 0; nothing written outside ``tmp``.

    A full build (``--reference`` computes the same and writes less: no ``metrics.json``)."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "tmp"
    result = CliRunner().invoke(main, ["build", str(path), "--out", str(out)])
    code, why = EXPECTED_EXIT[path.stem]
    assert result.exit_code == code, (why, result.output)
    assert [p.name for p in tmp_path.iterdir()] == ["tmp"]
    if path.stem in NO_DESIGN:
        assert "FAIL tuning: " in result.output, result.output
        return
    if path.stem in RIGID_FAILS:
        assert "FAIL rigid body hover-disturbed" in result.output and "negative force" in result.output
        assert "FAIL design check" not in result.output and "FAIL tuning" not in result.output
        return
    # the build's folders are the commands' default folders (vdva_design.cli._common.LAYOUT)
    assert {p.name for p in out.iterdir()} == set(LAYOUT.values()) - {"compare"}
    design = resolve(str(path)).design
    tuned = {a: [ab.omega for ab in design.axes[a].absorbers] for a in AXES}
    runs = sorted((out / "simulations").iterdir())
    assert runs
    for run in runs:
        metrics = json.loads((run / "metrics.json").read_text())
        for axis, omegas in tuned.items():
            for omega in omegas:
                att = _attenuation_at(metrics, axis, omega)
                assert att is not None and att >= 40.0, (run.name, axis, omega, att)


def _attenuation_at(metrics: dict, axis: str, omega: float) -> float | None:
    """The attenuation (dB, against the absorbers-off run) of ``axis`` at ``omega`` rad/s."""
    return metrics["axes"][axis]["attenuation_db_at_rad_s"].get(f"{omega:g}")
