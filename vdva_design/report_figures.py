"""Design-level figures of the stability report: notch Bode plots, mistuning, pole maps.

All figures are drawn from the per-axis loops of :mod:`vdva_design.lti` (the
model's E(s)/F(s)), beside the PD baseline (same gains, absorbers removed).
Saved PNGs carry no timestamp or software tag, so they are reproducible.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from .checks import DesignCheck
from .config import AXES, POSITION_AXES, Design
from .lti import axis_transfer

__all__ = [
    "DESIGN_FIGURES",
    "frequency_grid",
    "mistuning_attenuation",
    "plot_disturbance_bode",
    "plot_mistuning",
    "plot_pole_maps",
    "save_design_figures",
]

_LABEL = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ"}


def _unit(axis: str) -> str:
    return "m/N" if axis in POSITION_AXES else "rad/(N·m)"


def frequency_grid(omegas, lo: float | None = None, hi: float | None = None) -> np.ndarray:
    """A log grid (rad/s) refined around each Ω so the notches are resolved."""
    omegas = [w for w in omegas if w > 0]
    ref = omegas or [1.0]
    lo = lo or 0.05 * min(ref)
    hi = hi or 20.0 * max(ref)
    grid = [np.logspace(np.log10(lo), np.log10(hi), 1500)]
    for w in omegas:
        d = np.logspace(-5, -0.7, 200)
        grid += [w * (1 - d), w * (1 + d)]
    return np.unique(np.concatenate(grid))


def _magnitude(design: Design, axis: str, w: np.ndarray) -> np.ndarray:
    G = axis_transfer(design, axis)
    return np.abs(G(1j * w))


def plot_disturbance_bode(design: Design):
    """|E(jω)/F(jω)| per axis in dB, with absorbers and for the PD baseline; Ω marked."""
    pd = design.without_absorbers()
    fig, axs = plt.subplots(2, 3, figsize=(12.0, 6.5), constrained_layout=True)
    for ax, a in zip(axs.ravel(), AXES, strict=True):
        omegas = [ab.omega for ab in design.axes[a].absorbers]
        w = frequency_grid(omegas)
        with np.errstate(divide="ignore"):
            ax.semilogx(w, 20 * np.log10(_magnitude(pd, a, w)), color="0.55", ls="--",
                        label="PD baseline")
            ax.semilogx(w, 20 * np.log10(_magnitude(design, a, w)), color="C0",
                        label="with absorbers")
        for k, om in enumerate(omegas):
            ax.axvline(om, color="C3", lw=0.8, ls=":", label="Ω_k" if k == 0 else None)
        ax.set_title(f"{_LABEL[a]}: disturbance to error")
        ax.set_xlabel("ω (rad/s)")
        ax.set_ylabel(f"|E/F| (dB re 1 {_unit(a)})")
        lo = np.nanmin(20 * np.log10(_magnitude(pd, a, w)))
        ax.set_ylim(lo - 60.0, None)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle(f"Design {design.name}: notches of the virtual absorbers (depth clipped)")
    return fig


def mistuning_attenuation(design: Design, axis: str, ratios: np.ndarray) -> np.ndarray:
    """Attenuation (dB) against the PD baseline of a disturbance at ratio·Ω_1 (first absorber)."""
    om = design.axes[axis].absorbers[0].omega
    w = ratios * om
    with np.errstate(divide="ignore"):
        return 20 * np.log10(_magnitude(design.without_absorbers(), axis, w)
                             / _magnitude(design, axis, w))


def plot_mistuning(design: Design):
    """Attenuation vs the mistuning Ω_d/ω_a of the disturbance, per axis with absorbers."""
    fig, ax = plt.subplots(figsize=(8.0, 4.8), constrained_layout=True)
    ratios = np.unique(np.concatenate([np.linspace(0.5, 1.5, 801),
                                       1 + np.logspace(-5, -1, 120), 1 - np.logspace(-5, -1, 120)]))
    plotted = False
    for k, a in enumerate(AXES):
        if not design.axes[a].absorbers:
            continue
        att = np.minimum(mistuning_attenuation(design, a, ratios), 120.0)
        om = design.axes[a].absorbers[0].omega
        ax.plot(ratios, att, color=f"C{k}", label=f"{_LABEL[a]} (ω_a = {om:g} rad/s)")
        plotted = True
    ax.axhline(20.0, color="k", lw=0.8, ls="--", label="20 dB")
    ax.set_xlabel("disturbance frequency / absorber tuning, Ω_d/ω_a (–)")
    ax.set_ylabel("attenuation vs PD baseline (dB, clipped at 120)")
    ax.set_title("Tolerance to mistuning (first absorber of each axis)")
    ax.grid(True, lw=0.3)
    if plotted:
        ax.legend(fontsize=8)
    return fig


def plot_pole_maps(design: Design, check: DesignCheck):
    """Closed-loop poles of every axis (×) beside the PD baseline (○); the Ω ceiling dashed."""
    from .lti import loop_matrices

    pd = design.without_absorbers()
    fig, axs = plt.subplots(2, 3, figsize=(12.0, 6.5), constrained_layout=True)
    for ax, a in zip(axs.ravel(), AXES, strict=True):
        p = check.axes[a].poles
        A0, _, _ = loop_matrices(pd, a)
        p0 = np.linalg.eigvals(A0)
        ax.plot(p0.real, p0.imag, "o", mfc="none", color="0.5", label="PD baseline")
        ax.plot(p.real, p.imag, "x", color="C0", ms=8, label="with absorbers")
        ceiling = check.axes[a].ceiling
        if ceiling:
            ax.axvline(-ceiling, color="C3", lw=0.8, ls="--", label=f"ceiling −{ceiling:g} 1/s")
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set_title(f"{_LABEL[a]}: slowest decay {check.axes[a].decay_rate:.3g} 1/s")
        ax.set_xlabel("Re s (1/s)")
        ax.set_ylabel("Im s (rad/s)")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Design {design.name}: closed-loop poles of the error loops")
    return fig


#: file name → drawing function (design, check) → Figure.
DESIGN_FIGURES = {
    "bode-disturbance.png": lambda d, c: plot_disturbance_bode(d),
    "mistuning.png": lambda d, c: plot_mistuning(d),
    "poles.png": plot_pole_maps,
}


def save_design_figures(design: Design, check: DesignCheck, folder, *, dpi: int = 100) -> list[Path]:
    """Write :data:`DESIGN_FIGURES` into ``folder``; the paths written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, draw in DESIGN_FIGURES.items():
        fig = draw(design, check)
        path = folder / name
        fig.savefig(path, dpi=dpi, metadata={"Software": None})
        plt.close(fig)
        paths.append(path)
    return paths
