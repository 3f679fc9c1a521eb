"""Design-level figures of the stability report: notch Bode plots, mistuning, pole maps.

The plot half of python-control's response/plot split: every ``plot_*`` function
draws a :class:`vdva_design.analysis.responses.DesignResponses` (the per-axis loops of
:mod:`vdva_design.analysis.linear_loop`, the model's E(s)/F(s), beside the PD baseline — same gains,
absorbers removed — and the poles of the design check) and computes nothing.
:func:`save_design_figures` computes the responses once, draws each figure on a
plain :class:`matplotlib.figure.Figure` and saves it through the Agg canvas: no
pyplot, no global backend switch. Saved PNGs carry no timestamp or software tag,
so they are reproducible.

Examples
--------
>>> from vdva_design.analysis.checks import check_design
>>> from vdva_design.design import paper_design
>>> from vdva_design.analysis.responses import design_responses
>>> d = paper_design()
>>> fig = plot_pole_maps(design_responses(d, check_design(d)))
>>> [ax.get_xlabel() for ax in fig.axes][:2]
['Re s (1/s)', 'Re s (1/s)']
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vdva_design.analysis.checks import DesignCheck
from vdva_design.analysis.responses import DesignResponses, design_responses
from vdva_design.design import AXES, POSITION_AXES, Design

__all__ = [
    "DESIGN_FIGURES",
    "plot_disturbance_bode",
    "plot_mistuning",
    "plot_pole_maps",
    "save_design_figures",
]

_LABEL = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}
#: Attenuation drawn in the mistuning figure is clipped here, dB (an exact notch is infinite).
_MISTUNING_CLIP_DB = 120.0
#: Line looks of the mistuning curves: the Okabe–Ito colours (distinct to colour-blind eyes)
#: each with its own dash pattern (distinct in grayscale).
_STYLES = ({"color": "#0072B2", "ls": "-", "lw": 1.8},
           {"color": "#D55E00", "ls": "--", "lw": 1.6},
           {"color": "#009E73", "ls": "-.", "lw": 1.6},
           {"color": "#CC79A7", "ls": (0, (5, 1, 1, 1, 1, 1)), "lw": 1.6},
           {"color": "#E69F00", "ls": (0, (8, 2)), "lw": 1.6},
           {"color": "#56B4E9", "ls": (0, (3, 1)), "lw": 1.6})


def _unit(axis: str) -> str:
    return "m/N" if axis in POSITION_AXES else "rad/(N·m)"


def plot_disturbance_bode(responses: DesignResponses) -> Figure:
    """|E(jω)/F(jω)| per axis in dB, with absorbers and for the PD baseline; Ω marked."""
    fig = Figure(figsize=(12.0, 6.5), layout="constrained")
    axs = fig.subplots(2, 3)
    for ax, a in zip(axs.ravel(), AXES, strict=True):
        r = responses.axes[a]
        ax.semilogx(r.frequencies, r.baseline_db, color="0.55", ls="--", label="PD baseline")
        ax.semilogx(r.frequencies, r.magnitude_db, color="C0", label="with absorbers")
        for k, om in enumerate(r.omegas):
            ax.axvline(om, color="C3", lw=0.8, ls=":", label="Ω_k" if k == 0 else None)
        ax.set_title(f"{_LABEL[a]}: disturbance to error")
        ax.set_xlabel("ω (rad/s)")
        ax.set_ylabel(f"|E/F| (dB re 1 {_unit(a)})")
        ax.set_ylim(np.nanmin(r.baseline_db) - 60.0, None)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle(f"Design {responses.name}: notches of the virtual absorbers (depth clipped)")
    return fig


def _mistuning_groups(responses: DesignResponses) -> list[tuple[list[str], np.ndarray, float]]:
    """(axes, clipped curve in dB, ω_a in rad/s) of each distinct mistuning curve, the axes in
    :data:`AXES` order: axes whose curves and ω_a are the same (x and y of a symmetric design)
    share one entry, so no curve hides another."""
    groups: list[tuple[list[str], np.ndarray, float]] = []
    for a in AXES:
        r = responses.axes[a]
        if r.mistuning_db is None:
            continue
        curve, omega = np.minimum(r.mistuning_db, _MISTUNING_CLIP_DB), float(r.omegas[0])
        same = next((g for g in groups if g[2] == omega and np.allclose(g[1], curve, rtol=1e-9,
                                                                          atol=1e-9)), None)
        if same is None:
            groups.append(([a], curve, omega))
        else:
            same[0].append(a)
    return groups


def plot_mistuning(responses: DesignResponses) -> Figure:
    """Attenuation vs the mistuning Ω_d/ω_a of the disturbance, per axis with absorbers.

    Axes with the same curve are drawn once, labelled together ("x, y"); each curve has its
    own colour and line style (:data:`_STYLES`), so they stay apart in grayscale too.
    """
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.subplots()
    groups = _mistuning_groups(responses)
    for k, (axes, curve, omega) in enumerate(groups):
        ax.plot(responses.ratios, curve, **_STYLES[k % len(_STYLES)],
                label=f"{', '.join(_LABEL[a] for a in axes)} (ω_a = {omega:g} rad/s)")
    level = responses.rejection_min_db                    # the check's required depth
    ax.axhline(level, color="0.4", lw=0.8, ls=(0, (1, 2)), label=f"required {level:g} dB")
    ax.set_xlabel("disturbance frequency / absorber tuning, Ω_d/ω_a (–)")
    ax.set_ylabel(f"attenuation vs PD baseline (dB, clipped at {_MISTUNING_CLIP_DB:g})")
    ax.set_title("Tolerance to mistuning: attenuation of a disturbance at Ω_d by the "
                 "first absorber of each axis", fontsize=10)
    ax.grid(True, lw=0.3)
    if groups:
        ax.legend(fontsize=8)
    return fig


def plot_pole_maps(responses: DesignResponses) -> Figure:
    """Closed-loop poles of every axis (×) beside the PD baseline (○); the Ω ceiling dashed."""
    fig = Figure(figsize=(12.0, 6.5), layout="constrained")
    axs = fig.subplots(2, 3)
    for ax, a in zip(axs.ravel(), AXES, strict=True):
        r = responses.axes[a]
        p, p0 = r.poles, r.baseline_poles
        ax.plot(p0.real, p0.imag, "o", mfc="none", color="0.5", label="PD baseline")
        ax.plot(p.real, p.imag, "x", color="C0", ms=8, label="with absorbers")
        if r.ceiling:
            ax.axvline(-r.ceiling, color="C3", lw=0.8, ls="--", label=f"ceiling −{r.ceiling:g} 1/s")
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set_title(f"{_LABEL[a]}: slowest decay {r.decay_rate:.3g} 1/s")
        ax.set_xlabel("Re s (1/s)")
        ax.set_ylabel("Im s (rad/s)")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Design {responses.name}: closed-loop poles of the error loops")
    return fig


#: file name → drawing function (responses) → Figure.
DESIGN_FIGURES = {
    "bode-disturbance.png": plot_disturbance_bode,
    "mistuning.png": plot_mistuning,
    "poles.png": plot_pole_maps,
}


def save_design_figures(design: Design, check: DesignCheck, folder, *, dpi: int = 100) -> list[Path]:
    """Write :data:`DESIGN_FIGURES` of ``design`` into ``folder``; the paths written.

    The responses are computed once (:func:`vdva_design.analysis.responses.design_responses`,
    with the poles of ``check``), then drawn and saved as PNG by the Agg canvas.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    responses = design_responses(design, check)
    paths = []
    for name, draw in DESIGN_FIGURES.items():
        fig = draw(responses)
        path = folder / name
        FigureCanvasAgg(fig).print_figure(path, dpi=dpi, metadata={"Software": None})
        paths.append(path)
    return paths
