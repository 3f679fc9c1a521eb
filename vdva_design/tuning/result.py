"""What tuning returns: an :class:`AxisTuning` per axis inside a :class:`TuningResult`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vdva_design.analysis.peak_effort import peak_effort
from vdva_design.design import AxisLoop, Design
from vdva_design.model.coefficient_map import CoefficientMap
from vdva_design.proofs.two_absorber_ceiling import decay_ceiling
from vdva_design.tuning.options import AxisBounds

__all__ = [
    "AxisTuning",
    "TuningResult",
    "pole_summary",
]


@dataclass(frozen=True)
class AxisTuning:
    """What tuning did on one axis.

    Attributes
    ----------
    axis, method : str
    loop : AxisLoop
        The gains and absorbers chosen.
    poles : ndarray of complex
        Closed-loop poles, 1/s.
    decay_rate : float
        −max Re(pole), 1/s.
    damping : float
        Smallest damping ratio −Re/|p|.
    ceiling : float or None
        Proved ceiling on the decay rate (Ω for N = 1), 1/s.
    residual : float
        Relative coefficient residual ‖W(c − d)‖/‖W d‖ of ``place`` (0 otherwise).
    pole_residual : float or None
        ``place``: RMS distance (1/s) between requested and achieved poles, matched.
    reachable : bool or None
        ``place``: whether the request is in the reachable set.
    requested : tuple of complex or None
        ``place``: the poles asked for.
    bounds : AxisBounds
        ``optimal``: the bounds used.
    binding : tuple of str
        ``optimal``: the bounds active at the optimum.
    certified : bool
        ``optimal``: the optimum is proved (the N = 1 ceiling is reached).
    effort : float
        Peak |v| in the disturbed hover (N or N·m), linear estimate.
    starts, evaluations : int
        ``optimal`` search effort (0 when the ceiling design was feasible).
    note : str
        One line for the user.
    violated : tuple of str
        The constraints the tuned design breaks, by bound name (``separation``,
        ``pole_floor``, ``beta0_min``, ``beta1_max``, ``damping_min``, ``effort_max``,
        ``sampled_stability``, ``motor_lag``): empty when the tuner met every constraint
        it holds on this axis (and always for ``paper`` and a requested placement, which
        the tuner does not choose; the design check judges those).
    bandwidth : float or None
        An axis without absorbers: the bandwidth the cascade asked for, rad/s (the double
        pole sits there unless a bound or the kept-decay rule clipped it); None otherwise.
    failure : str
        When ``violated`` is not empty, one line (no axis prefix) with the numbers of each
        broken constraint, ending "binding: …"; empty otherwise.
    """

    axis: str
    method: str
    loop: AxisLoop
    poles: np.ndarray
    decay_rate: float
    damping: float
    ceiling: float | None
    effort: float
    residual: float = 0.0
    pole_residual: float | None = None
    reachable: bool | None = None
    requested: tuple | None = None
    bounds: AxisBounds = field(default_factory=AxisBounds)
    binding: tuple[str, ...] = ()
    certified: bool = False
    starts: int = 0
    evaluations: int = 0
    note: str = ""
    violated: tuple[str, ...] = ()
    failure: str = ""
    bandwidth: float | None = None


@dataclass(frozen=True)
class TuningResult:
    """Result of :func:`tune`: the tuned design and what was done per axis."""

    design: Design
    method: str
    axes: dict[str, AxisTuning]

    @property
    def residuals(self) -> dict[str, float]:
        """Relative coefficient residual per axis (non-zero only for unreachable placements)."""
        return {a: t.residual for a, t in self.axes.items()}

    @property
    def bounds(self) -> dict[str, AxisBounds]:
        """Bounds used per axis."""
        return {a: t.bounds for a, t in self.axes.items()}

    def notes(self) -> list[str]:
        """One line per axis, prefixed by the axis name."""
        return [f"{a}: {t.note}" for a, t in self.axes.items() if t.note]

    def failures(self) -> list[str]:
        """One line per axis whose tuned design breaks a constraint the tuner holds.

        Each line names the axis, the numbers and the binding constraint
        (:attr:`AxisTuning.failure`), e.g. ``"x: the motor lag … allows no position
        bandwidth above …; binding: motor_lag"``. Empty iff every tuned axis meets its
        constraints; a design with a failure line is not a passing design, whatever the
        design check says (the tuner holds the lag at ``tuner_lag_factor``·τ_m, the check
        at τ_m).
        """
        return [f"{a}: {t.failure}" for a, t in self.axes.items() if t.violated]


# --------------------------------------------------------------------------- public

def pole_summary(poles) -> tuple[float, float]:
    """(decay rate −max Re p in 1/s, smallest damping ratio −Re p/|p|) of ``poles``."""
    poles = np.asarray(poles, dtype=complex)
    mags = np.abs(poles)
    zeta = np.where(mags > 0, -poles.real / np.where(mags > 0, mags, 1.0), -1.0)
    return float(-np.max(poles.real)), float(np.min(zeta))


# --------------------------------------------------------------------------- methods

def _summary(design: Design, axis: str, loop: AxisLoop, cmap: CoefficientMap, **fields):
    poles = _sorted(cmap.poles(cmap.theta_of(loop)))
    decay, damping = pole_summary(poles)
    trial = design.with_axes({**design.axes, axis: loop})
    return AxisTuning(axis=axis, loop=loop, poles=poles, decay_rate=decay, damping=damping,
                      ceiling=decay_ceiling(design, axis), effort=peak_effort(trial, axis),
                      **fields)


def _sorted(poles) -> np.ndarray:
    poles = np.asarray(poles, dtype=complex)
    return poles[np.lexsort((poles.imag, poles.real))]
