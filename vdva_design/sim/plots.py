"""Figures of a closed-loop run, after the paper's Figures 3–19.

The plot half of python-control's response/plot split: every ``plot_*`` function
draws a computed :class:`vdva_design.sim.simulate.SimulationResult` (its trajectories,
inputs, φ*, θ* and virtual controls) and derives nothing from the design. Plain
:class:`matplotlib.figure.Figure` objects, saved through the Agg canvas
(:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`): no pyplot, no global
backend switch, safe in notebooks and headless CI.

Each ``plot_*`` function returns a :class:`matplotlib.figure.Figure`; :func:`save_figures`
writes them (all, or the ``names`` asked for) as PNG. The PNGs are reproducible byte for
byte (no software or date metadata). Panels have axis labels with units and legends; the
axes are named as the paper names them (x, y, z, φ, θ, ψ); tick labels of small values
carry a common ×10ⁿ factor, so every label fits the panel.

=================== ===========================================================
file                 content (paper figure)
=================== ===========================================================
tracking.png         z, ψ, x, y against their references (Figs. 3, 6a/c/d, 10a, 12a, 15a)
attitude.png         φ, θ, ψ tracking and τ_φ, τ_θ, τ_ψ (Figs. 4, 7, 8, 11, 14, 19a/c/e)
inputs.png           u, τ_ψ, τ_φ, τ_θ (Figs. 5, 6b, 10b, 12b, 15b)
virtual_controls.png x, y tracking and v_x, v_y (Figs. 9, 13, 16)
errors.png           tracking error per axis, with the absorbers-off baseline if given
path_xy.png          horizontal path (Fig. 17, 19f)
path_3d.png          3-D path (Fig. 18)
=================== ===========================================================

Examples
--------
>>> from vdva_design.scenarios.parse import get_scenario
>>> from vdva_design.sim.simulate import scenario_design, simulate
>>> s = get_scenario("paper-1", duration=1.0)
>>> fig = plot_tracking(simulate(scenario_design(s), s))
>>> [ax.get_ylabel() for ax in fig.axes]
['z (m)', 'ψ (rad)', 'x (m)', 'y (m)']
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vdva_design.design import AXES
from vdva_design.sim.simulate import SimulationResult

__all__ = [
    "FIGURES",
    "plot_attitude",
    "plot_errors",
    "plot_inputs",
    "plot_path_3d",
    "plot_path_xy",
    "plot_tracking",
    "plot_virtual_controls",
    "save_figures",
]

_SYMBOL = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}
_LABEL = {"x": "x (m)", "y": "y (m)", "z": "z (m)", "phi": "φ (rad)", "theta": "θ (rad)",
          "psi": "ψ (rad)"}
_REF_LABEL = {"x": "x*", "y": "y*", "z": "z*", "phi": "φ_ref", "theta": "θ_ref", "psi": "ψ*"}
_INPUT_LABEL = ("u (N)", "τ_φ (N·m)", "τ_θ (N·m)", "τ_ψ (N·m)")
_INPUT_NAME = ("u", "τ_φ", "τ_θ", "τ_ψ")


#: Largest number of time buckets a drawn time series keeps (2 points each).
MAX_BUCKETS = 500


def _envelope(t: np.ndarray, y: np.ndarray, buckets: int = MAX_BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """Min–max decimation of a time series for drawing.

    Each of ``buckets`` equal slices of the samples contributes its minimum and
    maximum in time order, so every peak a pixel column could show survives
    while Agg draws ~3,000 points instead of 40,000 (a 40 s run at 1 kHz).
    """
    n = t.size
    if n <= 2 * buckets:
        return t, y
    size = n // buckets                      # whole buckets; the tail is kept as it is
    body = y[: size * buckets].reshape(buckets, size)
    base = np.arange(buckets) * size
    i, j = base + np.argmin(body, axis=1), base + np.argmax(body, axis=1)
    idx = np.unique(np.concatenate([np.minimum(i, j), np.maximum(i, j),
                                    np.arange(size * buckets, n)]))
    return t[idx], y[idx]


def _tplot(ax, t, y, *args, **kwargs):
    """``ax.plot`` of a time series through :func:`_envelope`."""
    return ax.plot(*_envelope(np.asarray(t), np.asarray(y)), *args, **kwargs)


def _stride(*cols: np.ndarray, points: int = 4000) -> list[np.ndarray]:
    """Every k-th sample of smooth path coordinates, at most ``points`` of them."""
    step = max(1, cols[0].size // points)
    return [c[::step] for c in cols]


def _figure(rows: int, cols: int, title: str, size=(10.0, 7.0)) -> tuple[Figure, np.ndarray]:
    # Fixed margins instead of a layout engine: constrained layout doubles the drawing time
    # of these grids, and every panel here has the same one-line labels.
    fig = Figure(figsize=size)
    axs = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.6 / size[1], top=1.0 - 0.55 / size[1],
                        wspace=0.25, hspace=0.38)
    fig.suptitle(title)
    return fig, axs


def _finish(ax, ylabel: str) -> None:
    """Time axis, ``ylabel``, legend and grid of a time-series panel; tick labels of values
    below 10⁻² or from 10⁴ get a common ×10ⁿ factor (so a label of 0.00010 cannot push the
    axis label off the figure)."""
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 4), useMathText=True)
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)


def _title(result: SimulationResult) -> str:
    return f"{result.scenario.name} ({result.mode}, design {result.design.name})"


def _track(ax, result: SimulationResult, axis: str) -> None:
    k = AXES.index(axis)
    _tplot(ax, result.t, result.pose_ref[:, k], "--", color="tab:orange", label=_REF_LABEL[axis])
    _tplot(ax, result.t, result.pose[:, k], color="tab:blue", lw=1.0, label=_SYMBOL[axis])
    if axis in ("phi", "theta"):
        star = result.attitude_star[:, 1 if axis == "phi" else 0]
        _tplot(ax, result.t, star, ":", color="tab:green", lw=0.8,
                label=f"{_SYMBOL[axis]}* (Eqs. 15–16)")
    _finish(ax, _LABEL[axis])


def _input(ax, result: SimulationResult, k: int) -> None:
    _tplot(ax, result.t, result.inputs[:, k], color="tab:red", lw=0.8, label=_INPUT_NAME[k])
    _finish(ax, _INPUT_LABEL[k])


def plot_tracking(result: SimulationResult) -> Figure:
    """z, ψ, x, y and their references (the layout of Fig. 3)."""
    fig, axs = _figure(2, 2, f"Position and yaw tracking — {_title(result)}")
    for ax, axis in zip(axs, ("z", "psi", "x", "y"), strict=True):
        _track(ax, result, axis)
    return fig


def plot_attitude(result: SimulationResult) -> Figure:
    """φ, θ, ψ tracking with τ_φ, τ_θ, τ_ψ beside them (the layout of Fig. 8)."""
    fig, axs = _figure(3, 2, f"Angular dynamics — {_title(result)}", size=(10.0, 9.0))
    for row, (axis, k) in enumerate((("phi", 1), ("theta", 2), ("psi", 3))):
        _track(axs[2 * row], result, axis)
        _input(axs[2 * row + 1], result, k)
    return fig


def plot_inputs(result: SimulationResult) -> Figure:
    """u, τ_ψ, τ_φ, τ_θ (the layout of Fig. 5)."""
    fig, axs = _figure(2, 2, f"Control inputs — {_title(result)}")
    for ax, k in zip(axs, (0, 3, 1, 2), strict=True):
        _input(ax, result, k)
    return fig


def plot_virtual_controls(result: SimulationResult) -> Figure:
    """x, y tracking and the virtual controls v_x, v_y (the layout of Fig. 9)."""
    fig, axs = _figure(2, 2, f"Underactuated dynamics — {_title(result)}")
    for row, axis in enumerate(("x", "y")):
        _track(axs[2 * row], result, axis)
        ax = axs[2 * row + 1]
        _tplot(ax, result.t, result.virtual_control[:, row], color="tab:purple", lw=0.8,
                label=f"v_{axis}")
        _finish(ax, f"v_{axis} (N)")
    return fig


def plot_errors(result: SimulationResult, baseline: SimulationResult | None = None) -> Figure:
    """Tracking error (state − reference) of every axis; with ``baseline`` (absorbers off) overlaid."""
    fig, axs = _figure(3, 2, f"Tracking errors (state − reference) — {_title(result)}", size=(10.0, 9.0))
    for ax, axis in zip(axs, AXES, strict=True):
        if baseline is not None:
            _tplot(ax, baseline.t, baseline.error(axis), color="tab:gray", lw=0.6,
                    label="absorbers off")
        _tplot(ax, result.t, result.error(axis), color="tab:blue", lw=0.8,
                label="absorbers on" if result.design.absorber_counts() != (0,) * 6
                else "no absorbers")
        _finish(ax, "e_" + _LABEL[axis])
    return fig


def plot_path_xy(result: SimulationResult) -> Figure:
    """Path on the horizontal plane (Fig. 17)."""
    fig = Figure(figsize=(6.0, 6.0), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(*_stride(result.pose_ref[:, 0], result.pose_ref[:, 1]), "--", color="tab:orange",
            label="(x*, y*)")
    ax.plot(*_stride(result.pose[:, 0], result.pose[:, 1]), color="tab:blue", lw=1.0, label="(x, y)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"Horizontal path — {_title(result)}")
    return fig


def plot_path_3d(result: SimulationResult) -> Figure:
    """Path in 3-D space (Fig. 18)."""
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    ax.plot(*_stride(*result.pose_ref[:, :3].T), "--", color="tab:orange", label="(x*, y*, z*)")
    ax.plot(*_stride(*result.pose[:, :3].T), color="tab:blue", lw=1.0, label="(x, y, z)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(loc="best", fontsize="small")
    ax.set_title(f"3-D path — {_title(result)}")
    return fig


#: File name → figure function (each takes the result; ``errors`` also the baseline).
FIGURES = {
    "tracking.png": plot_tracking,
    "attitude.png": plot_attitude,
    "inputs.png": plot_inputs,
    "virtual_controls.png": plot_virtual_controls,
    "errors.png": plot_errors,
    "path_xy.png": plot_path_xy,
    "path_3d.png": plot_path_3d,
}


def save_figures(result: SimulationResult, folder, *, baseline: SimulationResult | None = None,
                 names=None, dpi: int = 100) -> list[Path]:
    """Write the figures of :data:`FIGURES` into ``folder`` as PNG; the paths written.

    Parameters
    ----------
    result : SimulationResult
        The run drawn.
    folder : path-like
        Created if missing.
    baseline : SimulationResult, optional
        The absorbers-off run, overlaid on ``errors.png``.
    names : iterable of str, optional
        File names of :data:`FIGURES` to write (e.g. the ones a report links), in
        :data:`FIGURES` order; default every one. An unknown name is a ``ValueError``.
    dpi : int
        Resolution, dots per inch.
    """
    wanted = set(FIGURES) if names is None else set(names)
    unknown = sorted(wanted - set(FIGURES))
    if unknown:
        raise ValueError(f"no figure named {', '.join(unknown)} (known: {', '.join(FIGURES)})")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, func in FIGURES.items():
        if name not in wanted:
            continue
        fig = func(result, baseline) if func is plot_errors else func(result)
        path = folder / name
        FigureCanvasAgg(fig).print_figure(path, dpi=dpi, metadata={"Software": None})
        paths.append(path)
    return paths
