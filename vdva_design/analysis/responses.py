"""The computed results the design figures draw: frequency responses and baseline poles.

The response/plot split of python-control: this module computes, per axis, the
disturbance-to-error magnitude |E(jω)/F(jω)| of the model's loop
(:func:`vdva_design.analysis.linear_loop.axis_transfer`) with the absorbers and for the PD baseline
(same gains, absorbers removed), the attenuation against that baseline over a range
of mistuning ratios, and the baseline's closed-loop poles. The closed-loop poles,
decay rates and ceilings with absorbers come from the design check
(:class:`vdva_design.analysis.checks.DesignCheck`); :mod:`vdva_design.report.figures` draws
only what :func:`design_responses` returns.

Examples
--------
>>> from vdva_design.analysis.checks import check_design
>>> from vdva_design.design import paper_design
>>> d = paper_design()
>>> r = design_responses(d, check_design(d))
>>> x = r.axes["x"]
>>> M, loop = d.vehicle.axis_inertia("x"), d.axes["x"]           # PD: M s² + β1 s + β0
>>> bool(np.allclose(abs(x.baseline_poles), (loop.beta0 / M) ** 0.5, rtol=1e-12))
True
>>> x.omegas, len(x.poles), len(x.baseline_poles)
((5.0,), 4, 2)
>>> bool(x.mistuning_db[np.argmin(abs(r.ratios - 1.0))] > 100.0)    # the notch at Ω_d = ω_a
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vdva_design.analysis.checks import DesignCheck, attenuation_db
from vdva_design.analysis.linear_loop import axis_transfer, loop_matrices
from vdva_design.design import AXES, Design

__all__ = [
    "MISTUNING_RATIOS",
    "AxisResponse",
    "DesignResponses",
    "design_responses",
    "frequency_grid",
    "mistuning_attenuation",
]

#: Mistuning ratios Ω_d/ω_a of :func:`design_responses`: uniform on [0.5, 1.5], refined
#: logarithmically down to 1e-5 on both sides of 1 (the notch).
MISTUNING_RATIOS = np.unique(np.concatenate([np.linspace(0.5, 1.5, 801),
                                             1 + np.logspace(-5, -1, 120),
                                             1 - np.logspace(-5, -1, 120)]))


@dataclass(frozen=True)
class AxisResponse:
    """The computed responses of one axis.

    Attributes
    ----------
    axis : str
    omegas : tuple of float
        Absorber frequencies Ω_k, rad/s.
    frequencies : ndarray
        Grid ω of the magnitudes, rad/s (:func:`frequency_grid`).
    magnitude_db : ndarray
        20 log10 |E(jω)/F(jω)| with the absorbers, dB re 1 m/N (x, y, z) or
        1 rad/(N·m) (φ, θ, ψ); −inf at an exact notch.
    baseline_db : ndarray
        The same for the PD baseline (absorbers removed, same β0, β1), dB.
    baseline_poles : ndarray of complex
        Closed-loop poles of the PD baseline loop, 1/s.
    poles : ndarray of complex
        Closed-loop poles with the absorbers, 1/s (from the design check).
    decay_rate : float
        Slowest decay rate with the absorbers, 1/s (from the design check).
    ceiling : float or None
        Proved decay-rate ceiling, 1/s, or None (from the design check).
    mistuning_db : ndarray or None
        Attenuation against the PD baseline, dB, of a disturbance at ratio·Ω_1 for each
        ratio of :attr:`DesignResponses.ratios` (first absorber); None without absorbers.
    """

    axis: str
    omegas: tuple[float, ...]
    frequencies: np.ndarray
    magnitude_db: np.ndarray
    baseline_db: np.ndarray
    baseline_poles: np.ndarray
    poles: np.ndarray
    decay_rate: float
    ceiling: float | None
    mistuning_db: np.ndarray | None


@dataclass(frozen=True)
class DesignResponses:
    """What the design figures draw, per axis (:data:`~vdva_design.design.AXES` order).

    Attributes
    ----------
    name : str
        The design's name.
    axes : dict of AxisResponse
    ratios : ndarray
        Mistuning ratios Ω_d/ω_a (dimensionless) of every ``mistuning_db``.
    rejection_min_db : float
        The check's required attenuation, dB (``DesignCheck.rejection_min_db``).
    """

    name: str
    axes: dict[str, AxisResponse]
    ratios: np.ndarray
    rejection_min_db: float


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


def _db(magnitude: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20 * np.log10(magnitude)


def mistuning_attenuation(design: Design, axis: str, ratios: np.ndarray) -> np.ndarray:
    """Attenuation (dB) against the PD baseline of a disturbance at ratio·Ω_1 (first absorber)."""
    om = design.axes[axis].absorbers[0].omega
    return attenuation_db(design, axis, cap=None)(ratios * om)


def design_responses(design: Design, check: DesignCheck,
                     ratios: np.ndarray = MISTUNING_RATIOS) -> DesignResponses:
    """Every response the design figures draw, for ``design`` and its ``check``.

    Parameters
    ----------
    design : Design
    check : DesignCheck
        :func:`vdva_design.analysis.checks.check_design` of ``design``: supplies the poles,
        decay rates and ceilings with the absorbers.
    ratios : ndarray
        Mistuning ratios Ω_d/ω_a, dimensionless.

    Returns
    -------
    DesignResponses
    """
    pd = design.without_absorbers()
    axes = {}
    for a in AXES:
        omegas = tuple(ab.omega for ab in design.axes[a].absorbers)
        w = frequency_grid(omegas)
        A0, _, _ = loop_matrices(pd, a)
        c = check.axes[a]
        axes[a] = AxisResponse(
            axis=a, omegas=omegas, frequencies=w,
            magnitude_db=_db(_magnitude(design, a, w)), baseline_db=_db(_magnitude(pd, a, w)),
            baseline_poles=np.linalg.eigvals(A0), poles=c.poles, decay_rate=c.decay_rate,
            ceiling=c.ceiling,
            mistuning_db=mistuning_attenuation(design, a, ratios) if omegas else None)
    return DesignResponses(name=design.name, axes=axes, ratios=ratios,
                           rejection_min_db=check.rejection_min_db)
