"""The rate a moving absorber's frequency may move at (issue 24): the Floquet rate of the flown
triangle beside the slowly-varying bound, and a verdict line for every run that moves faster
than what is proved for its schedule (on main a 20 %/s ramp and a step were flown silently
past an 11.1 %/s bound)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla

from vdva_design.analysis.adaptive_range import moving_ranges
from vdva_design.analysis.frequency_range import _a, floquet_radius
from vdva_design.analysis.rate_bound import floquet_rate, laurent_loop, rate_findings, triangle_radius
from vdva_design.design import paper_design
from vdva_design.scenarios.moving import FrequencyStep, Ramp, Sweep
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.scenario import Disturbance, Scenario


def _x_estimated(law="constant-ma"):
    d = paper_design()
    x = d.axes["x"]
    return d.with_axes({**d.axes, "x": replace(x, absorbers=tuple(
        replace(ab, source="estimate", omega_min=0.7 * ab.omega, omega_max=1.3 * ab.omega,
                stiffness_law=law) for ab in x.absorbers))})


def test_the_triangle_radius_is_the_monodromy_of_the_ramp():
    """The Laurent-fitted loop and its batched exponentials give the radius of the direct
    product of matrix exponentials of the frozen loops, on the same midpoints of λ."""
    d = paper_design()
    loop = laurent_loop(d, "x", "mass")
    assert np.allclose(loop(1.1), _a(d, "x", 1.1, "mass", "normalised"), rtol=1e-9, atol=1e-9)
    steps, bounds = 40, (0.7, 1.3)
    mids = 0.7 + (np.arange(steps) + 0.5) * 0.6 / steps
    for rate in (0.2, 2.0):
        dt = 0.6 / steps / rate
        maps = [sla.expm(_a(d, "x", float(lam), "mass", "normalised") * dt) for lam in mids]
        phi = np.eye(maps[0].shape[0])
        for m in (*maps, *maps[::-1]):
            phi = m @ phi
        want = np.abs(np.linalg.eigvals(phi)).max()
        assert triangle_radius(loop, bounds, rate, steps=steps) == pytest.approx(want, rel=1e-8)
    # the realisation matters along a varying λ: (η, η̇) is unstable at 200 %/s, the step's not
    assert floquet_radius(d, "x", 0.3, 2.0, steps=400) > 1.0 > triangle_radius(loop, bounds, 2.0)


def test_the_floquet_rate_is_far_above_the_slowly_varying_bound():
    (m,) = moving_ranges(_x_estimated())
    assert m.proved and 0.0 < m.rate_bound < 0.2                   # 2.8 %/s, the sufficient bound
    assert m.floquet_rate >= 5.0 and m.floquet_unstable is None    # ≥ 500 %/s flown stable


def test_runs_faster_than_what_is_proved_are_named():
    ranges = moving_ranges(_x_estimated())
    assert rate_findings(get_scenario("paper-1-moving"), ranges) == []   # 20 %/s triangle
    def one(f):
        return Scenario(name="s", duration=10.0, disturbances=(Disturbance("x", 1.0, 5.0, 1.0, frequency=f),))
    (step,) = rate_findings(one(FrequencyStep(time=5.0, final=6.0)), ranges)
    assert "a step has no rate bound" in step
    (ramp,) = rate_findings(one(Ramp(start=2.0, rate=0.2, range=0.3)), ranges)  # one way: ρ*
    assert "moves at 20 %/s" in ramp and "any schedule" in ramp
    assert rate_findings(one(Sweep(start=2.0, stop=9.0, final=5.5)), ranges) == []   # 1.4 %/s
    fast = one(Ramp(start=2.0, rate=20.0, range=0.3, bounce=True, stop=9.0))
    (line,) = rate_findings(fast, ranges)
    assert "2e+03 %/s" in line and "Floquet" in line
    assert rate_findings(replace(fast, disturbances=tuple(replace(d, axis="y") for d in fast.disturbances)),
                         ranges) == []                             # y's absorbers are fixed


def test_the_scan_finds_a_parametric_resonance_where_there_is_one():
    """±70 % under constant m_a on the paper's x: the triangle turns unstable near 300 %/s."""
    rates = tuple(np.geomspace(0.01, 100.0, 41))
    good, bad = floquet_rate(paper_design(), "x", (0.3, 1.7), "mass", rates=rates)
    assert 2.0 < good < bad < 4.0
    loop = laurent_loop(paper_design(), "x", "mass")
    assert triangle_radius(loop, (0.3, 1.7), bad) >= 1.0 > triangle_radius(loop, (0.3, 1.7), good)
