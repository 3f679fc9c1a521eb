"""Every baseline the comparison flies is stable (issue 14): the fairness rule's tuning, or the
nearest stable member of its family (:mod:`vdva_design.analysis.baseline_retune`)."""

from __future__ import annotations

import numpy as np
import pytest

from vdva_design.analysis.baseline_compare import comparison_table, linear_comparison
from vdva_design.analysis.baseline_designs import BASELINES, tune_pid_notch
from vdva_design.analysis.baseline_retune import (
    RETUNE_MS,
    RETUNE_RATIO,
    closed_polynomials,
    is_stable,
    sensitivity_peak,
    stable_baselines,
)
from vdva_design.design import AXES, paper_design
from vdva_design.model.baseline_law import discrete_axis_law, sampled_radius
from vdva_design.sim.baseline_flight import flight_controller


@pytest.mark.parametrize("axis", AXES)
def test_every_flown_baseline_is_stable_continuous_and_sampled(axis):
    """With the vehicle's lag in continuous time (independent check: numpy roots of the
    characteristic polynomial) and sampled at the controller rate (spectral radius < 1)."""
    design = paper_design()
    omega = design.axes[axis].absorbers[0].omega
    M, T = design.vehicle.axis_inertia(axis), 1.0 / design.controller.rate
    for name, r in stable_baselines(design, axis, omega).items():
        assert r.stable, (axis, name, r.reason)
        char = closed_polynomials(r.controller, M, design.vehicle.motor_time_constant)[2]
        assert np.roots(char).real.max() < 0, (axis, name)
        law = discrete_axis_law(*r.controller.polynomials(), T, omega)
        assert sampled_radius(law, M, T) < 1.0, (axis, name)
    rows = linear_comparison(design, axis)
    assert all(row.stable for row in rows), [(row.name, row.max_real) for row in rows]


def test_the_fair_tuning_is_kept_when_it_works_and_the_nearest_stable_one_otherwise():
    """PID is kept everywhere (factor 1); the measurement notch on φ is unstable at the fair
    scale and the flown scale is the nearest stable one with M_s ≤ RETUNE_MS: one step nearer
    the fair scale is unstable or has a larger M_s."""
    design = paper_design()
    M, T = design.vehicle.axis_inertia("phi"), 1.0 / design.controller.rate
    for axis in AXES:
        r = stable_baselines(design, axis, design.axes[axis].absorbers[0].omega)
        assert r["pid"].factor == 1.0 and r["pid"].reason == ""
        assert r["pr"].factor == 1.0 and r["pid-peak"].factor == 1.0
    notch = stable_baselines(design, "phi", 100.0)["pid-notch"]
    assert notch.factor < 1.0 and "unstable in continuous time" in notch.reason
    assert not is_stable(tune_pid_notch(design, "phi", 100.0), M, 0.0, T, 100.0)[0]
    nearer = tune_pid_notch(design, "phi", 100.0, factor=notch.factor * RETUNE_RATIO)
    assert (not is_stable(nearer, M, 0.0, T, 100.0)[0]
            or sensitivity_peak(nearer, M, 0.0, 100.0, 0.5 * T) > RETUNE_MS)
    flown = tune_pid_notch(design, "phi", 100.0, factor=notch.factor)
    assert is_stable(flown, M, 0.0, T, 100.0)[0]
    assert sensitivity_peak(flown, M, 0.0, 100.0, 0.5 * T) <= RETUNE_MS


def test_a_notch_far_below_the_crossover_forces_a_much_slower_pid():
    """ψ: Ω = 30 rad/s under a 1.6·10³ rad/s crossover: the measurement notch is only usable
    with the PID slowed by about 60× (crossover below Ω) — reported, not hidden."""
    design = paper_design()
    r = stable_baselines(design, "psi", 30.0)["pid-notch"]
    assert r.stable and r.factor < 0.05
    assert next(x for x in linear_comparison(design, "psi") if x.name == "pid-notch").crossover < 30.0
    assert not is_stable(tune_pid_notch(design, "psi", 30.0), design.vehicle.axis_inertia("psi"),
                         0.0, 1e-3, 30.0)[0]


def test_the_flown_laws_are_the_retuned_ones_and_the_table_says_so():
    design = paper_design()
    law = flight_controller(design, "pid-notch").laws["phi"]
    want = discrete_axis_law(*stable_baselines(design, "phi", 100.0)["pid-notch"].controller.polynomials(),
                             1e-3, 100.0)
    assert law == want
    table = comparison_table(linear_comparison(design, "phi"))
    assert "pid-notch ¹" in table and "nearest stable" in table
    assert "no: base crossover ×0.157 of ωc" in table          # and it breaks the equal crossover
    assert set(stable_baselines(design, "x", 5.0)) == set(BASELINES)
