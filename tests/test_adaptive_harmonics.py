"""Several estimated harmonics on one axis (issue 24): refused by the design check, never passed
silently as "not analysed"."""

from __future__ import annotations

from dataclasses import replace

from vdva_design.analysis.adaptive_range import moving_failures, moving_ranges
from vdva_design.analysis.checks import check_design
from vdva_design.design import Absorber, paper_design


def _two_estimated(second_source="estimate"):
    """The paper's design with 1× (5 rad/s) and 2× (10 rad/s) absorbers on x, ±30 %, the first
    estimated, the second ``second_source``."""
    d = paper_design()
    one = Absorber(5.0, 0.49, "estimate", omega_min=3.5, omega_max=6.5, stiffness_law="constant-ka")
    two = Absorber(10.0, 0.2, second_source, omega_min=7.0, omega_max=13.0, stiffness_law="constant-ka",
                   **({"harmonic": 2.0} if second_source == "rotor" else {}))
    return d.with_axes({**d.axes, "x": replace(d.axes["x"], absorbers=(one, two))})


def test_two_estimated_absorbers_on_one_axis_fail_the_design_check():
    """On main the range was "not analysed … estimated apart" and every check passed."""
    design = _two_estimated()
    (m,) = moving_ranges(design)
    assert not m.analysed and "2 estimated absorbers on one axis" in m.reason
    failures = check_design(design).failures()
    assert any(f.startswith("x: the moving absorbers' declared range") and "estimate one per axis" in f
               for f in failures)


def test_an_estimated_absorber_beside_a_driven_one_is_not_a_pass():
    (m,) = moving_ranges(_two_estimated("rotor"))
    assert not m.analysed and "an estimated one beside a driven one" in m.reason
    assert len(moving_failures((m,))) == 1
