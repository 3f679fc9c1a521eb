"""The figure of ``vdva compare``: |E/F(jω)| of vdva and every baseline, one panel per axis.

The responses are :func:`vdva_design.analysis.baseline_compare.error_responses` (the
controllers tuned by the fairness rule at the axis's absorber Ω). An exact zero (vdva's and the
ideal resonant term's at Ω) is drawn clipped at :data:`FLOOR_DB` below the PD's response; a
controller whose loop is unstable is drawn faint and named under its panel (its response means
nothing). Every controller keeps one look in every panel (:data:`STYLES`: an Okabe–Ito colour,
a dash pattern and a marker, so the curves stay apart to colour-blind eyes and in grayscale),
named once in the figure's legend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from vdva_design.analysis.baseline_compare import error_responses, linear_comparison
from vdva_design.design import POSITION_AXES, Design

__all__ = ["FLOOR_DB", "STYLES", "plot_comparison", "save_comparison_figure", "style_of"]

#: How far below the PD's smallest |E/F| a curve is clipped, dB.
FLOOR_DB = 80.0
_LABEL = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}

#: Controller → line look (matplotlib keywords): vdva bold, its PD dashed black, each baseline
#: an Okabe–Ito colour with its own dash pattern and marker.
STYLES = {
    "vdva": {"color": "#0072B2", "ls": "-", "lw": 2.2},
    "vdva-pd": {"color": "black", "ls": "--", "lw": 1.2},
    "pid": {"color": "#D55E00", "ls": "-", "marker": "o"},
    "pid-notch": {"color": "#E69F00", "ls": "-.", "marker": "s"},
    "pr": {"color": "#009E73", "ls": (0, (5, 1.5)), "marker": "^"},
    "pid-peak": {"color": "#CC79A7", "ls": (0, (3, 1, 1, 1, 1, 1)), "marker": "v"},
    "adrc": {"color": "#56B4E9", "ls": (0, (1, 1)), "marker": "D"},
    "dob": {"color": "0.45", "ls": (0, (8, 2)), "marker": "x"},
}
#: Looks of controllers not in :data:`STYLES`, in turn.
_SPARE = ({"color": "#F0E442", "ls": "-", "marker": "P"}, {"color": "#882255", "ls": "--", "marker": "*"},
          {"color": "#44AA99", "ls": "-.", "marker": "h"})


def style_of(name: str, k: int = 0, points: int = 1200) -> dict:
    """The look of controller ``name`` (:data:`STYLES`; else the ``k``-th spare look) on a
    curve of ``points`` frequencies log-spaced: about 10 markers, evenly spaced in log ω and
    offset by controller so they do not stack (and not crowded on a notch's steep drop)."""
    look = dict(STYLES.get(name) or _SPARE[k % len(_SPARE)])
    look.setdefault("lw", 1.1)
    if "marker" in look:
        order = list(STYLES).index(name) if name in STYLES else len(STYLES) + k
        step = max(1, points // 10)
        look.update(ms=4.5, mfc="none", markevery=(order * step // 11 % step, step))
    return look


def plot_comparison(design: Design, axes, controllers=None, *, points: int = 1200) -> Figure:
    """|E/F(jω)| in dB on a log grid [Ω/30, 30 Ω] (plus the crossover region) per axis."""
    axes = list(axes)
    cols = min(3, len(axes))
    rows = (len(axes) + cols - 1) // cols
    fig = Figure(figsize=(4.2 * cols, 3.4 * rows + 1.0), layout="constrained")
    panels = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    handles: dict = {}                      # controller → its look, for the one legend
    for ax, a in zip(panels, axes, strict=False):
        omega = float(design.axes[a].absorbers[0].omega)
        w = np.logspace(np.log10(omega / 30.0), np.log10(omega * 30.0), points)
        w = np.unique(np.concatenate([w, [omega]]))
        curves = error_responses(design, a, w, controllers=controllers, omega=omega)
        stable = {r.name: r.stable for r in
                  linear_comparison(design, a, controllers=controllers, omega=omega)}
        floor = 20.0 * np.log10(np.min(curves["vdva-pd"])) - FLOOR_DB
        unstable = []
        for k, (name, mag) in enumerate(curves.items()):
            with np.errstate(divide="ignore"):
                db = np.maximum(20.0 * np.log10(mag), floor)
            look = style_of(name, k, w.size)
            if not stable[name]:        # the response of an unstable loop: drawn, but faint
                look["alpha"] = 0.35
                unstable.append(name)
            ax.semilogx(w, db, **look)
            handles.setdefault(name, style_of(name, k, w.size))
        ax.axvline(omega, color="0.3", lw=0.8, ls=":")
        unit = "m/N" if a in POSITION_AXES else "rad/(N·m)"
        ax.set_title(f"{_LABEL[a]}: Ω = {omega:g} rad/s (dotted line)", fontsize=10)
        ax.set_xlabel("ω (rad/s)")
        ax.set_ylabel(f"|E/F| (dB re 1 {unit})")
        ax.grid(True, which="both", lw=0.3)
        if unstable:
            ax.text(0.02, 0.02, "loop unstable (faint): " + ", ".join(unstable),
                    transform=ax.transAxes, fontsize=7, va="bottom")
    for ax in panels[len(axes):]:
        ax.set_visible(False)
    proxies = [Line2D([], [], **{k: v for k, v in look.items() if k != "markevery"})
               for look in handles.values()]
    fig.legend(proxies, list(handles), loc="outside lower center",
               ncols=min(len(handles), 8), fontsize=9, handlelength=3.5)
    fig.suptitle(f"Design {design.name}: disturbance-to-error magnitude |E/F(jω)|, vdva against "
                 "the baselines\n(same PD crossover; exact zeros clipped)", fontsize=11)
    return fig


def save_comparison_figure(design: Design, axes, path: str | Path, controllers=None) -> Path:
    """Write :func:`plot_comparison` as a PNG (100 dpi, no metadata) to ``path``; return it."""
    path = Path(path)
    FigureCanvasAgg(plot_comparison(design, axes, controllers)).print_figure(
        path, dpi=100, metadata={"Software": None})
    return path
