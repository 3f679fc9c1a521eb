"""Figures say what they show: units on every axis, the paper's Greek axis names, no curve
hidden under another, each controller its own look, only the figures asked for written; and
the report cites only scenarios a user can run."""

import re
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.backends.backend_agg import FigureCanvasAgg

from vdva_design.analysis.baseline_designs import BASELINES
from vdva_design.analysis.checks import check_design
from vdva_design.analysis.responses import design_responses
from vdva_design.cli import main
from vdva_design.design import paper_design
from vdva_design.pipeline.comparison_section import cite_scenario
from vdva_design.pipeline.simulated_comparison import late_window, within_yaw_authority
from vdva_design.report.compare_figures import STYLES, plot_comparison, style_of
from vdva_design.report.figures import plot_mistuning
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.plots import FIGURES, plot_errors, save_figures
from vdva_design.sim.simulate import scenario_design, simulate

#: Latin spellings of the Euler angles a figure must not show.
LATIN = re.compile(r"\b(phi|theta|psi)\b", re.IGNORECASE)


@pytest.fixture(scope="module")
def run():
    s = get_scenario("paper-1-disturbed", duration=1.0)
    return simulate(scenario_design(s), s)


def _texts(fig) -> list[str]:
    """Every string drawn: titles, axis labels, legend entries, tick labels, free text."""
    FigureCanvasAgg(fig).draw()
    out = [fig.get_suptitle()] + [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        out += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
        out += [t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels() + ax.texts]
        if ax.get_legend() is not None:
            out += [t.get_text() for t in ax.get_legend().get_texts()]
    for legend in fig.legends:
        out += [t.get_text() for t in legend.get_texts()]
    return out


def test_run_figures_have_units_greek_names_and_labels_inside(run):
    for name, func in FIGURES.items():
        fig = func(run, run) if func is plot_errors else func(run)
        assert not any(LATIN.search(t) for t in _texts(fig)), name
        renderer = fig.canvas.get_renderer()
        for ax in fig.axes:
            if ax.name == "3d":
                continue
            assert "(" in ax.get_xlabel() and "(" in ax.get_ylabel(), (name, ax.get_ylabel())
            # the y label lies on the figure (long tick labels once pushed it off the left edge)
            assert ax.yaxis.label.get_window_extent(renderer).x0 >= 0.0, (name, ax.get_ylabel())


def test_save_figures_writes_only_the_names_asked_for(run, tmp_path):
    paths = save_figures(run, tmp_path, names=["errors.png", "tracking.png"])
    assert [p.name for p in paths] == ["tracking.png", "errors.png"]          # FIGURES order
    assert sorted(p.name for p in tmp_path.iterdir()) == ["errors.png", "tracking.png"]
    with pytest.raises(ValueError, match=r"path_4d\.png"):
        save_figures(run, tmp_path, names=["path_4d.png"])


def test_mistuning_draws_identical_curves_once_with_one_label():
    d = paper_design()
    fig = plot_mistuning(design_responses(d, check_design(d)))
    ax = fig.axes[0]
    curves = [line for line in ax.get_lines() if np.size(line.get_xdata()) > 2]
    labels = [line.get_label() for line in curves]
    assert labels[0].startswith("x, y (") and not any(la.startswith("y (") for la in labels)
    for i, a in enumerate(curves):                    # no curve lies on another
        for b in curves[i + 1:]:
            assert not np.allclose(a.get_ydata(), b.get_ydata())
    looks = {(line.get_color(), str(line.get_linestyle())) for line in curves}
    assert len(looks) == len(curves)
    assert not any(LATIN.search(t) for t in _texts(fig))


def test_every_controller_has_its_own_look_in_colour_and_in_grayscale():
    names = ["vdva", "vdva-pd", *BASELINES]
    assert set(names) <= set(STYLES)
    looks = [style_of(n) for n in names]
    assert len({str(look["color"]) for look in looks}) == len(names)
    # without colour: dash pattern and marker still tell each apart
    assert len({(str(look["ls"]), look.get("marker")) for look in looks}) == len(names)


def test_comparison_figure_has_one_legend_naming_each_controller_once():
    fig = plot_comparison(paper_design(), ["phi"], ["pid", "pid-notch"], points=200)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["vdva", "vdva-pd", "pid", "pid-notch"]
    assert fig.axes[0].get_title().startswith("φ: Ω = ")
    assert not any(LATIN.search(t) for t in _texts(fig))


def test_variants_keep_the_name_a_user_runs_and_say_the_change_in_words():
    design, s = paper_design(), get_scenario("paper-1-disturbed")
    yaw, late = within_yaw_authority(design, s), late_window(s, 5.0)
    assert yaw.name == late.name == s.name == get_scenario(s.name).name
    assert cite_scenario(s) == cite_scenario(s, s) == "`paper-1-disturbed`"
    assert cite_scenario(yaw, s) == "`paper-1-disturbed` with the yaw torque disturbance scaled to 0.0513 N·m"
    t0, t1 = s.window()
    assert cite_scenario(late, s) == (f"`paper-1-disturbed` run 5 s longer, metrics window "
                                      f"{t0 + 5:g}–{t1 + 5:g} s")
    assert "yaw torque disturbance scaled to 0.0513 N·m" in yaw.description
    both = late_window(replace(yaw), 5.0)
    assert cite_scenario(both, s).count(",") == 2


@pytest.mark.slow
def test_every_figure_the_build_writes_is_linked_from_the_report(tmp_path):
    """`vdva build` on one short scenario: each PNG under reports/ is a link of its README (~40 s)."""
    cfg = tmp_path / "c.toml"
    cfg.write_text('[scenarios.short]\nbase = "paper-1"\nduration = 3.0\nmetrics_window = [2.0, 3.0]\n'
                   '[build]\nscenarios = ["short"]\ncomparisons = []\nrobust_runs = 0\n'
                   'plant_compare_on = ""\n')
    out = tmp_path / "o"
    result = CliRunner().invoke(main, ["build", str(cfg), "--out", str(out)])
    assert result.exit_code in (0, 1), result.output
    reports = out / "reports"
    text = (reports / "README.md").read_text()
    linked = set(re.findall(r"\]\(([^)]+\.png)\)", text))
    written = {p.relative_to(reports).as_posix() for p in reports.rglob("*.png")}
    assert written and written == linked, (written - linked, linked - written)
