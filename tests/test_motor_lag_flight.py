"""The verdict predicts the vehicle: motor lag on the rigid-body plant (issue 11 acceptance).

A 0.5 kg vehicle (``examples/quad-500g.toml``: absorbers on x at 5 rad/s, z at
12 rad/s, φ at 60 rad/s), flown on the independent rigid-body plant with a first-order
motor lag τ_m:

* the linear analysis's largest τ_m (:func:`~vdva_design.analysis.robustness.axis_robustness`)
  and the simulated onset of divergence agree within 20 %, on the safe side; the flight
  hovers at the yaw the check assumes (``THRESHOLDS.lag_yaw_max``: with the paper's
  attitude law the rigid body mixes φ and θ by ψ, :mod:`vdva_design.analysis.hover_lag`);
* for τ_m = 5, 10, 20, 50 ms the design check fails exactly the designs that diverge;
* the tuner, given τ_m, returns a design that flies at that τ_m with ≥ 40 dB at every tuned
  frequency; where no design exists (50 ms: a 5 rad/s absorber on x needs attitude loops
  faster than such a motor allows; 20 ms when the vehicle's hover loop, with the yaw
  mixing φ and θ, does not tolerate it) it says so and the check fails.
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from vdva_design.analysis.checks import check_design
from vdva_design.analysis.robustness import axis_robustness
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import AXES
from vdva_design.pipeline.scenario_run import run_scenario
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.references import AxisReference, Constant
from vdva_design.scenarios.scenario import Disturbance, Scenario
from vdva_design.sim.simulate import SimulationError, simulate
from vdva_design.tuning.resolve import resolve

QUAD = Path(__file__).resolve().parents[1] / "examples" / "quad-500g.toml"
TAUS = (0.005, 0.010, 0.020, 0.050)           # s

pytestmark = pytest.mark.slow


def _config(tmp_path: Path, tau_m: float) -> str:
    raw = tomllib.loads(QUAD.read_text())
    raw = copy.deepcopy(raw)
    raw["vehicle"]["motor_time_constant"] = tau_m
    path = tmp_path / f"quad-{tau_m * 1e3:g}ms.toml"
    path.write_text(tomli_w.dumps(raw))
    return str(path)


def _growth(design, tau_m: float) -> float:
    """max |φ| over [2.5, 3] s / over [0.5, 1] s from a 1e-5 rad φ offset (linear regime),
    hovering at ψ = ψ* = ``THRESHOLDS.lag_yaw_max``."""
    yaw = THRESHOLDS.lag_yaw_max
    s = Scenario(name="hover", duration=3.0, initial_pose=(0.0, 0.0, 0.0, 1e-5, 0.0, yaw),
                 references=(AxisReference("psi", (Constant(yaw),)),))
    try:
        r = simulate(design, s, "sampled", plant=PlantSpec("rigid-body", motor_time_constant=tau_m))
    except SimulationError:
        return np.inf
    phi = np.abs(r.state[:, 3])
    return phi[r.t >= 2.5].max() / phi[(r.t >= 0.5) & (r.t < 1.0)].max()


@pytest.fixture(scope="module")
def unaware(tmp_path_factory):
    """quad-500g tuned without a stated motor lag (τ_m = 0)."""
    return resolve(_config(tmp_path_factory.mktemp("cfg"), 0.0)).design


def test_predicted_limit_matches_the_simulated_onset(unaware):
    """Bisection on τ_m of the rigid-body flight against the linear loop's limit."""
    limits = {a: axis_robustness(unaware, a).tau_limit for a in AXES}
    weakest = min(limits, key=limits.get)
    predicted = limits[weakest]
    lo, hi = 0.5 * predicted, 1.5 * predicted
    assert _growth(unaware, lo) < 1.0 < _growth(unaware, hi)
    for _ in range(6):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _growth(unaware, mid) < 1.0 else (lo, mid)
    onset = 0.5 * (lo + hi)
    assert 0.8 * onset <= predicted <= onset, (weakest, predicted, onset)


def test_the_check_fails_every_design_that_diverges(unaware):
    """The same gains on vehicles of τ_m = 5 … 50 ms: check passes ⇔ the flight is stable."""
    for tau_m in TAUS:
        design = replace(unaware, vehicle=replace(unaware.vehicle, motor_time_constant=tau_m))
        flies = _growth(unaware, tau_m) < 1.0
        assert check_design(design).passed == flies, tau_m


def _disturbed_hover(tau_m: float) -> Scenario:
    """20 s of hover with the tuned disturbances on, flown on the rigid body with lag τ_m."""
    return Scenario(name="hover-disturbed", duration=20.0, metrics_window=(15.0, 20.0),
                    disturbances=(Disturbance("x", 0.3, 5.0, start=2.0),
                                  Disturbance("z", 0.3, 12.0, start=2.0),
                                  Disturbance("phi", 0.02, 60.0, start=2.0)),
                    plant=PlantSpec("rigid-body", motor_time_constant=tau_m))


@pytest.mark.parametrize("tau_m", TAUS, ids=[f"{t * 1e3:g}ms" for t in TAUS])
def test_the_tuner_given_tau_m_returns_a_design_that_flies(tmp_path, tau_m):
    resolved = resolve(_config(tmp_path, tau_m))
    check = check_design(resolved.design)
    if tau_m >= 0.05:
        assert not check.passed
    if not check.passed:
        # No design (50 ms: the separation; 20 ms: the vehicle's hover loop, the yaw mixing
        # φ and θ): the tuner says so, naming the binding constraint, and the check fails.
        assert tau_m >= 0.02 and resolved.tuning.failures()
        assert any("separation" in n or "motor time constant" in n for n in resolved.tuning.notes())
        return
    outcome = run_scenario(resolved, _disturbed_hover(tau_m), "sampled")
    assert outcome.completed, outcome.error
    assert outcome.baseline is not None
    for axis in ("x", "z", "phi"):
        omega = resolved.design.axes[axis].absorbers[0].omega
        att = outcome.metrics.axes[axis].attenuation_db[omega]
        assert att >= 40.0, (axis, omega, att)
