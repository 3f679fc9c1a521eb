"""The design check of absorbers that follow the rotor speed: the declared range proved and bounded."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vdva_design.analysis.adaptive_range import moving_failures, moving_ranges
from vdva_design.analysis.check_json import design_json
from vdva_design.analysis.checks import check_design
from vdva_design.analysis.frequency_range import _a, range_analysis
from vdva_design.design import AXES, Absorber, paper_design

W0 = 5.0


def _rotor(design, law="constant-ma", lo=0.7, hi=1.3, axes=AXES):
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(
        replace(ab, source="rotor", harmonic=ab.omega / W0, omega_min=lo * ab.omega,
                omega_max=hi * ab.omega, stiffness_law=law) if a in axes else ab
        for ab in design.axes[a].absorbers)) for a in AXES})


def test_fixed_designs_have_no_moving_range():
    check = check_design(paper_design())
    assert check.moving == () and "moving_range" not in design_json(paper_design(), check)["axes"]["x"]


@pytest.mark.parametrize("law", ["constant-ma", "constant-ka"])
def test_the_declared_range_is_proved_and_bounded(law):
    design = _rotor(paper_design(), law, lo=0.8, hi=1.25)
    ranges = moving_ranges(design)
    assert [m.axis for m in ranges] == list(AXES)
    for m in ranges:
        assert m.analysed and m.proved and m.law == law
        assert m.lambda_range == pytest.approx((0.8, 1.25))
        assert m.worst_decay > 0 and m.rate_bound > 0
        assert m.omega_rate_bounds() == pytest.approx((m.rate_bound * m.omegas[0],))
    assert moving_failures(ranges) == []
    js = design_json(design, check_design(design))["axes"]["psi"]["moving_range"]
    assert js["frozen_hurwitz_proved"] is True and js["law"] == law and js["rate_bound_per_s"] > 0


def test_the_normalised_realisation_has_the_frozen_loop_s_poles():
    d = paper_design()
    for lam in (0.7, 1.0, 1.3):
        a, b = (np.sort_complex(np.linalg.eigvals(_a(d, "theta", lam, "mass", r)))
                for r in ("rate", "normalised"))
        assert np.allclose(a, b, rtol=1e-9)
    rate = range_analysis(d, "x", 0.3, optimise=False, n_grid=21, n_margin=3)
    norm = range_analysis(d, "x", 0.3, optimise=False, n_grid=21, n_margin=3, realisation="normalised")
    assert norm.worst_decay == pytest.approx(rate.worst_decay, rel=1e-9)
    assert norm.rate_bound != pytest.approx(rate.rate_bound, rel=1e-3)   # the realisation matters


def test_absorbers_that_do_not_move_together_are_reported_not_analysed():
    d = paper_design()
    x = d.axes["x"]
    two = replace(x, absorbers=(*x.absorbers, Absorber(omega=8.0, mass=0.49)))
    together = _rotor(d.with_axes({**d.axes, "x": two}), axes=("x",))   # both follow: one λ
    (m,) = moving_ranges(together)
    assert m.analysed and m.proved and m.omegas == (5.0, 8.0)
    rotor_x = _rotor(d, axes=("x",)).axes["x"]
    beside = replace(rotor_x, absorbers=(*rotor_x.absorbers, Absorber(omega=8.0, mass=0.49)))
    (m,) = moving_ranges(d.with_axes({**d.axes, "x": beside}))
    assert not m.analysed and "fixed absorber beside a moving one" in m.reason
    (line,) = moving_failures((m,))                      # nothing proved is not a pass
    assert line.startswith("x: the moving absorbers' declared range") and m.reason in line
    failed = replace(m, analysed=True, proved=False)
    assert moving_failures((failed,))[0].startswith("x: the moving absorbers' declared range")
