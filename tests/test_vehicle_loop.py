"""The margins every verdict reports are the vehicle's loop's (analysis/vehicle_loop.py).

The design check (``AxisCheck.margins``, ``AxisCheck.disk``) and ``vdva compare``'s linear
comparison compute the margins of one loop by one function: the model's C(s)/(M s²) with
the stated motor lag 1/(τ_m s + 1) and the sample-and-hold's exact delay T/2. These tests
check that the two agree, that the delay enters as −ω_c T/2 at every gain crossover, that
python-control (an independent implementation, the delay by Padé) finds the same margins,
and that the disk margins are finite through the absorbers' poles on the jω axis.
"""

from __future__ import annotations

import math
from dataclasses import replace

import control as ct
import numpy as np
import pytest

from vdva_design.analysis.baseline_compare import VdvaAxis, linear_comparison
from vdva_design.analysis.checks import check_design
from vdva_design.analysis.disk_margins import NO_DISK, disk_gains, disk_phase
from vdva_design.analysis.margins import loop_margins, loop_polynomials, polynomial_margins
from vdva_design.analysis.vehicle_loop import (
    VehicleLoop,
    lagged_disk_margins,
    lagged_margins,
    vehicle_loop,
)
from vdva_design.config import design_from_dict
from vdva_design.design import AXES, paper_design
from vdva_design.tuning.resolve import resolve, resolve_loaded

PAPER = paper_design()
HALF = 0.5 / PAPER.controller.rate

#: A 1.2 kg vehicle with a 30 ms motor lag, tuned ``optimal`` (the lag matters on every axis).
V12 = {"name": "v12",
       "vehicle": {"mass": 1.2, "inertia": [0.012, 0.012, 0.022], "arm_length": 0.225,
                   "motor_time_constant": 0.03},
       "axes": {"x": {"absorbers": []}, "y": {"absorbers": []}, "psi": {"absorbers": []},
                "z": {"absorbers": [{"omega": 12.0}]}, "phi": {"absorbers": [{"omega": 40.0}]},
                "theta": {"absorbers": [{"omega": 40.0}]}},
       "tuning": {"method": "optimal"}}


def _lagged(design, tau_m):
    return replace(design, vehicle=replace(design.vehicle, motor_time_constant=tau_m))


def _vdva_row(design, axis):
    omega = None if design.axes[axis].absorbers else 1.0     # vdva's margins do not use Ω
    return linear_comparison(design, axis, controllers=[], omega=omega)[0]


def _assert_check_equals_compare(design, axes=AXES):
    chk = check_design(design)
    for a in axes:
        m, row = chk.axes[a].margins, _vdva_row(design, a)
        assert row.name == "vdva" and row.delay == 0.5 / design.controller.rate
        assert m.phase_margin == pytest.approx(row.phase_margin, abs=0.1), a      # the acceptance
        assert m.phase_margin == row.phase_margin, a                              # one function
        assert m.sensitivity_peak == row.sensitivity_peak, a
        assert (m.gain_margin_lower, m.gain_margin) == (row.gain_margin_lower, row.gain_margin), a
        if row.stable and chk.axes[a].delay_margin_left > 0:
            # the compare's delay margin is what the check's robustness leaves after T/2
            assert row.delay_margin == pytest.approx(chk.axes[a].delay_margin_left, rel=1e-6), a
    return chk


def test_check_and_compare_agree_with_a_motor_lag():
    _assert_check_equals_compare(_lagged(PAPER, 0.002))


def test_the_delay_is_a_phase_of_minus_omega_t_at_every_crossover():
    for axis in ("x", "psi"):
        lp = loop_polynomials(PAPER, axis)
        bare, held = polynomial_margins(lp), polynomial_margins(lp, HALF)
        assert held.crossovers == bare.crossovers                # |L| is unchanged
        for pm0, pm, w in zip(bare.phase_margins, held.phase_margins, bare.crossovers, strict=True):
            assert pm == pytest.approx(pm0 - math.degrees(w * HALF), abs=1e-9)
        assert held.stability_margin < bare.stability_margin
        assert held.delay_left == pytest.approx(bare.delay_left - HALF, rel=1e-12)


def test_the_papers_check_is_its_model_loop_with_the_hold_only():
    """τ_m = 0: the verdict keeps the model's figures except the T/2 of the hold."""
    chk = check_design(PAPER)
    assert vehicle_loop(PAPER) == VehicleLoop(motor_time_constant=0.0, hold_delay=HALF)
    for a in AXES:
        held = polynomial_margins(loop_polynomials(PAPER, a), HALF)   # another path to L
        m = chk.axes[a].margins
        assert m.phase_margin == pytest.approx(held.phase_margin, abs=1e-7), a
        assert m.stability_margin == pytest.approx(held.stability_margin, rel=1e-7), a
        bare = lagged_margins(VdvaAxis(PAPER, a), PAPER.vehicle.axis_inertia(a),
                              VehicleLoop(motor_time_constant=0.0, hold_delay=0.0))
        assert bare.phase_margin == pytest.approx(loop_margins(PAPER, a).phase_margin, abs=1e-7), a


@pytest.mark.parametrize("axis,tau", [("z", 0.03), ("psi", 0.002)])
def test_margins_agree_with_python_control_and_a_pade_delay(axis, tau):
    """Independent: python-control's margins of the loop with a 5th-order Padé delay (its
    phase error at the crossovers here is below 1e-9°)."""
    c, M = VdvaAxis(PAPER, axis), PAPER.vehicle.axis_inertia(axis)
    loop = VehicleLoop(motor_time_constant=tau, hold_delay=HALF)
    m, disk = lagged_margins(c, M, loop), lagged_disk_margins(c, M, loop)
    num, den = c.polynomials()
    L = ct.tf(num, np.polymul(np.polymul([M, 0.0, 0.0], den), [tau, 1.0])) * ct.tf(*ct.pade(HALF, 5))
    gm, pm, sm, _wpc, wgc, _wms = ct.stability_margins(L)
    assert m.phase_margin == pytest.approx(pm, abs=1e-6)
    assert m.crossover == pytest.approx(wgc, rel=1e-9)
    assert m.stability_margin == pytest.approx(sm, rel=1e-6)
    w = np.concatenate([np.geomspace(1e-2, 1e5, 2001), disk.frequency * np.linspace(0.99, 1.01, 2001)])
    alpha, _dgm, dpm = ct.disk_margins(L, np.sort(w))
    assert disk.alpha <= alpha * (1 + 1e-9)                  # ours is refined off the grid
    assert disk.alpha == pytest.approx(alpha, rel=1e-5)
    assert disk.phase == pytest.approx(dpm, rel=1e-5)
    if axis == "psi":                                        # a finite upper gain margin
        assert m.gain_margin == pytest.approx(gm, rel=1e-6)


def test_disk_margins_pass_the_absorber_poles_and_never_exceed_the_classical_ones():
    c, M = VdvaAxis(PAPER, "x"), PAPER.vehicle.axis_inertia("x")
    loop = vehicle_loop(PAPER)
    m, disk = lagged_margins(c, M, loop), lagged_disk_margins(c, M, loop)
    assert c.jw_frequencies == (5.0,) and 0.0 < disk.alpha < 2.0 and math.isfinite(disk.frequency)
    assert disk.phase <= m.phase_margin + 1e-9                # gain and phase at once: smaller
    assert m.gain_margin_lower <= disk.gain_lower < 1.0 < disk.gain_upper <= m.gain_margin
    # python-control on a grid through Ω itself: S = 0 there, no singularity either
    num, den = c.polynomials()
    L = ct.tf(num, np.polymul([M, 0.0, 0.0], den)) * ct.tf(*ct.pade(loop.delay, 5))
    w = np.unique(np.concatenate([np.geomspace(1e-2, 1e4, 2001), [5.0],
                                  disk.frequency * np.linspace(0.99, 1.01, 2001)]))
    alpha, _dgm, _dpm = ct.disk_margins(L, w)
    assert disk.alpha == pytest.approx(alpha, rel=1e-5)
    assert disk_gains(disk.alpha) == (disk.gain_lower, disk.gain_upper)
    assert disk_phase(2.0) == pytest.approx(90.0) and disk_gains(2.0) == (0.0, math.inf)


def test_an_unstable_vehicle_loop_has_no_disk_margin_and_fails_the_margin_check():
    chk = check_design(_lagged(PAPER, 0.005))                # beyond φ's 4.32 ms
    c = chk.axes["phi"]
    assert not c.lag_covered and c.disk == NO_DISK and not c.disk.stable
    assert c.margins.phase_margin < 0
    assert any(f.startswith("phi: no stability margin with the motor lag τ_m = 5 ms") for f in chk.failures())


def test_the_loop_is_named():
    assert vehicle_loop(_lagged(PAPER, 0.03)).describe() == (
        "the 30 ms motor lag and the 0.5 ms sample-and-hold (the design states no measurement delay)")
    assert vehicle_loop(PAPER, hold=False).describe() == (
        "no lag or delay (no motor lag stated; the design states no measurement delay)")
    with pytest.raises(ValueError):
        vehicle_loop(PAPER, motor_time_constant=-1.0)


@pytest.mark.slow
@pytest.mark.parametrize("config", ["v12", "examples/quad-500g.toml"])
def test_tuned_lagged_vehicles_check_equals_compare(config):
    """The acceptance: on tuned vehicles with a stated motor lag the verdict's phase margins
    are ``vdva compare``'s, to 0.1° (exactly: one function), on every axis."""
    design = (resolve_loaded(design_from_dict(V12), V12) if config == "v12" else resolve(config)).design
    assert design.vehicle.motor_time_constant > 0
    chk = _assert_check_equals_compare(design)
    # the lag is in the margins: they differ from the model's loop
    assert any(abs(chk.axes[a].margins.phase_margin - loop_margins(design, a).phase_margin) > 1.0
               for a in AXES)
