"""The check's limits come from one table; the figures draw computed results only."""

import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from vdva_design.analysis.checks import NOTCH_CAP_DB, check_design
from vdva_design.analysis.responses import design_responses
from vdva_design.analysis.thresholds import THRESHOLDS
from vdva_design.design import AXES, paper_design
from vdva_design.report.figures import DESIGN_FIGURES
from vdva_design.tuning.cascade import SEPARATION_MIN

PAPER = paper_design()


@pytest.fixture(scope="module")
def paper_check():
    return check_design(PAPER)


def test_the_cascade_and_the_check_share_the_separation(paper_check):
    assert SEPARATION_MIN == THRESHOLDS.separation_min == paper_check.separation_min
    assert paper_check.rejection_min_db == THRESHOLDS.rejection_min_db


def test_the_check_applies_the_table_it_is_given(paper_check):
    # the paper design has phase-margin and decay notes at the defaults (test_checks.py)
    assert any(": phase margin" in w for w in paper_check.warnings())
    lax = replace(THRESHOLDS, phase_margin_min_deg=0.0, stability_margin_min=0.0,
                  damping_min=0.0, decay_fraction_min=0.0)
    strict = replace(THRESHOLDS, separation_min=2.0 * paper_check.separation)
    notes = check_design(PAPER, thresholds=lax).warnings()     # τ_m not stated: one note
    assert len(notes) == 1 and notes[0].startswith("vehicle.motor_time_constant is not stated")
    failures = check_design(PAPER, thresholds=strict).failures()
    assert paper_check.passed and len(failures) == 1 and "time-scale separation" in failures[0]


def test_figures_draw_the_responses_they_are_given(paper_check):
    responses = design_responses(PAPER, paper_check)
    k = int(np.flatnonzero(responses.ratios == 1.0)[0])
    for a in AXES:
        r, c = responses.axes[a], paper_check.axes[a]
        np.testing.assert_array_equal(r.poles, c.poles)
        # at Ω_d = ω_a the mistuning curve is the check's rejection depth (capped alike)
        assert min(r.mistuning_db[k], NOTCH_CAP_DB) == pytest.approx(c.rejection_db[0], rel=1e-9)
    for name, draw in DESIGN_FIGURES.items():
        assert draw(responses).axes, name


def test_figure_modules_switch_no_backend_and_load_no_pyplot():
    # python-control loads pyplot itself, so the test is the modules' own names and the
    # backend the user chose (MPLBACKEND), which importing them must leave alone
    code = ("import sys, types, matplotlib, vdva_design.sim.plots as a, vdva_design.report.figures as b; "
            "assert not any(v is sys.modules.get('matplotlib.pyplot') for m in (a, b) "
            "for v in vars(m).values() if isinstance(v, types.ModuleType)); "
            "assert matplotlib.rcParams['backend'] == 'svg'")
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ, "MPLBACKEND": "svg"})
