"""The hover loop of a design whose absorbers estimate their frequency is the fixed design's.

At hover the absorber's state is 0, so the estimated frequency has no first-order effect on
the loop, and the loop feeds the estimator one way only: the hover block's poles, and so the
lag the check says the design tolerates, are those of the same design with fixed absorbers.
(Kept in the block, the estimator's held states, eigenvalue 1, made it tolerate 0 ms.)
"""

from __future__ import annotations

import pytest

from vdva_design.analysis.hover_lag import hover_lag_radius
from vdva_design.config import design_from_dict

_FIXED = {"x": {"omega": 5.0, "mass": 0.49}, "phi": {"omega": 100.0, "mass": 0.002}}
_RANGE = {"x": {"omega_min": 3.5, "omega_max": 6.5}, "phi": {"omega_min": 70.0, "omega_max": 130.0}}


def _design(estimated: bool):
    axes = {a: {"absorbers": [{**ab, **({"source": "estimate", **_RANGE[a]} if estimated else {})}]}
            for a, ab in _FIXED.items()}
    return design_from_dict({"vehicle": {"motor_time_constant": 0.002}, "axes": axes})


@pytest.mark.parametrize("tau", [0.001, 0.002, 0.02])
def test_the_estimators_do_not_move_the_hover_loop(tau):
    fixed, estimated = _design(False), _design(True)
    assert hover_lag_radius(estimated, tau) == pytest.approx(hover_lag_radius(fixed, tau), rel=1e-9)
    assert hover_lag_radius(estimated, 0.002) < 1.0        # stable: not held at radius 1
