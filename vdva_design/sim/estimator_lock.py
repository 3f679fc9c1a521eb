"""How fast an estimated absorber locks, and whether it holds when the disturbance goes (issue 13).

For every ``source = "estimate"`` absorber of a design, and each initial error e (±30 % by
default), the closed loop (sampled, at the controller rate, the design's own plant of Eq. 3)
hovers while a disturbance of amplitude A at W = Ω(1 + e) acts on the absorber's axis from
``on`` s and vanishes at ``off`` s; the estimator starts at the absorber's nominal Ω: an
initial error (W − Ω)/Ω = e (W kept inside the declared range [omega_min, omega_max]).
The disturbance vanishes exactly: a second one of the same A and W in antiphase starts at
``off``.

Read from the estimator's own state (:mod:`vdva_design.model.estimating_absorbers`) as the
step reads it (:func:`~vdva_design.model.frequency_estimator.lock_readout`):

* **lock time**: from ``on``, the first time from which the estimator stays locked until
  ``off`` (tracking, not frozen, its filtered normalised error below ``lock_threshold``);
* **error at the loss**: |ω' − W|/W just before ``off``;
* **drift**: the largest |ω' − ω'(off)|/W after ``off`` (how well it *holds*);
* **flagged after**: from ``off``, the time from which the estimator stays holding (status
  bit 12 for it: its force below ``amplitude_min``), None if it never does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vdva_design.design import Design
from vdva_design.model.discrete_controller import state_names
from vdva_design.model.estimator_defaults import absorber_estimator
from vdva_design.model.frequency_estimator import ESTIMATOR_STATE, lock_readout
from vdva_design.scenarios.plant import PlantSpec
from vdva_design.scenarios.scenario import Disturbance, Scenario
from vdva_design.sim.simulate import simulate

__all__ = ["LockRun", "estimator_lock_runs", "lock_run"]

#: The initial errors e of the runs: the disturbance at Ω(1 + e).
START_ERRORS = (-0.3, 0.3)


@dataclass(frozen=True)
class LockRun:
    """One lock-and-hold run of estimated absorber ``k`` of ``axis`` (module notes).

    Attributes
    ----------
    axis : str
    k : int
    omega : float
        The absorber's nominal Ω, where the estimator starts, rad/s.
    disturbance : float
        W, rad/s.
    lock_time : float or None
        s after the disturbance starts; None: not locked by the time it vanishes.
    error_at_loss : float
        |ω' − W|/W just before it vanishes (fraction).
    drift : float
        Largest |ω' − ω'(off)|/W after it vanishes (fraction).
    flagged_after : float or None
        s after it vanishes until the hold is flagged for good; None: never.
    """

    axis: str
    k: int
    omega: float
    disturbance: float
    lock_time: float | None
    error_at_loss: float
    drift: float
    flagged_after: float | None

    @property
    def initial_error(self) -> float:
        """(W − Ω)/Ω: the estimator's relative error at the start (fraction)."""
        return (self.disturbance - self.omega) / self.omega


def _stays_from(flag: np.ndarray, t: np.ndarray, t0: float) -> float | None:
    """The first time ≥ ``t0`` from which ``flag`` holds to its end, as s after ``t0``."""
    bad = np.flatnonzero(~flag)
    if bad.size == 0:
        return 0.0
    if bad[-1] + 1 >= flag.size:
        return None
    return float(max(t[bad[-1] + 1] - t0, 0.0))


def lock_run(design: Design, axis: str, k: int, error: float, *, amplitude: float = 1.0,
             on: float = 1.0, off: float = 11.0, end: float = 15.0,
             plant: PlantSpec | None = None) -> LockRun:
    """The :class:`LockRun` of estimated absorber ``k`` of ``axis`` with the disturbance at
    Ω(1 + ``error``) (clipped to the declared range), of ``amplitude`` N or N·m, on ``plant``
    (None: the design's own, Eq. 3)."""
    ab = design.axes[axis].absorbers[k]
    if not ab.estimated:
        raise ValueError(f"absorber {k} of axis {axis} is not estimated (source = {ab.source!r})")
    w = min(max(ab.omega * (1.0 + error), ab.omega_min), ab.omega_max)
    scenario = Scenario(name=f"lock-{axis}-{k}", duration=end, plant=plant, disturbances=(
        Disturbance(axis, amplitude, w, start=on), Disturbance(axis, amplitude, w, start=off, phase=math.pi)))
    run = simulate(design, scenario, "sampled")
    names = state_names(design)
    states = run.controller_state[:, [names.index(f"{n}_{axis}_{k}") for n in ESTIMATOR_STATE]]
    estimate, locked, holding = lock_readout(absorber_estimator(ab, 1.0 / design.controller.rate),
                                             ab.omega, states)
    t = run.t
    during = (t >= on) & (t < off)
    after = t >= off
    lock = _stays_from(locked[during], t[during], on)
    i_off = int(np.flatnonzero(during)[-1])
    return LockRun(axis=axis, k=k, omega=ab.omega, disturbance=w, lock_time=lock,
                   error_at_loss=float(abs(estimate[i_off] - w) / w),
                   drift=float(np.abs(estimate[after] - estimate[i_off]).max() / w),
                   flagged_after=_stays_from(holding[after], t[after], off))


def estimator_lock_runs(design: Design, errors: Sequence[float] = START_ERRORS,
                        **options) -> list[LockRun]:
    """:func:`lock_run` for every estimated absorber of ``design`` (in AXES order) and each
    of ``errors``; ``options`` go to :func:`lock_run`. Empty without estimated absorbers."""
    return [lock_run(design, axis, k, e, **options)
            for axis, k, _ in design.estimated_absorbers() for e in errors]
