"""The figure of ``vdva compare``: |E/F(jω)| of vdva and every baseline, one panel per axis.

The responses are :func:`vdva_design.analysis.baseline_compare.error_responses` (the
controllers tuned by the fairness rule at the axis's absorber Ω). An exact zero (vdva's and the
ideal resonant term's at Ω) is drawn clipped at :data:`FLOOR_DB` below the PD's response; a
controller whose loop is unstable is drawn dotted and labelled so (its response means nothing).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vdva_design.analysis.baseline_compare import error_responses, linear_comparison
from vdva_design.design import POSITION_AXES, Design

__all__ = ["FLOOR_DB", "plot_comparison", "save_comparison_figure"]

#: How far below the PD's smallest |E/F| a curve is clipped, dB.
FLOOR_DB = 80.0
_LABEL = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}


def plot_comparison(design: Design, axes, controllers=None, *, points: int = 1200) -> Figure:
    """|E/F(jω)| in dB on a log grid [Ω/30, 30 Ω] (plus the crossover region) per axis."""
    axes = list(axes)
    cols = min(3, len(axes))
    rows = (len(axes) + cols - 1) // cols
    fig = Figure(figsize=(4.2 * cols, 3.4 * rows + 0.6), layout="constrained")
    panels = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax, a in zip(panels, axes, strict=False):
        omega = float(design.axes[a].absorbers[0].omega)
        w = np.logspace(np.log10(omega / 30.0), np.log10(omega * 30.0), points)
        w = np.unique(np.concatenate([w, [omega]]))
        curves = error_responses(design, a, w, controllers=controllers, omega=omega)
        stable = {r.name: r.stable for r in
                  linear_comparison(design, a, controllers=controllers, omega=omega)}
        floor = 20.0 * np.log10(np.min(curves["vdva-pd"])) - FLOOR_DB
        for k, (name, mag) in enumerate(curves.items()):
            with np.errstate(divide="ignore"):
                db = np.maximum(20.0 * np.log10(mag), floor)
            style = {"vdva": {"color": "C0", "lw": 2.0}, "vdva-pd": {"color": "0.5", "ls": "--"}}
            look = style.get(name, {"color": f"C{k}", "lw": 1.0})
            if not stable[name]:        # the response of an unstable loop: drawn, but faint
                look = {**look, "ls": ":", "alpha": 0.6}
            ax.semilogx(w, db, label=name if stable[name] else f"{name} (unstable)", **look)
        ax.axvline(omega, color="C3", lw=0.8, ls=":")
        unit = "m/N" if a in POSITION_AXES else "rad/(N·m)"
        ax.set_title(f"{_LABEL[a]}: Ω = {omega:g} rad/s")
        ax.set_xlabel("ω (rad/s)")
        ax.set_ylabel(f"|E/F| (dB re 1 {unit})")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=6, loc="lower left")
    for ax in panels[len(axes):]:
        ax.set_visible(False)
    fig.suptitle(f"Design {design.name}: disturbance to error, vdva against the baselines\n"
                 "(same PD crossover; exact zeros clipped)", fontsize=10)
    return fig


def save_comparison_figure(design: Design, axes, path: str | Path, controllers=None) -> Path:
    """Write :func:`plot_comparison` as a PNG (100 dpi, no metadata) to ``path``; return it."""
    path = Path(path)
    FigureCanvasAgg(plot_comparison(design, axes, controllers)).print_figure(
        path, dpi=100, metadata={"Software": None})
    return path
