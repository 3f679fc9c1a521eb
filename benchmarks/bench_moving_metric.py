"""Cross-check of the attenuation during a frequency change against superposition.

A script, not a test: on ``paper-1-moving`` with the optimal tuning's absorbers made
rotor-driven (:func:`~vdva_design.pipeline.adaptive_comparison.rotor_driven_variant`), on the
ideal plant and on the rigid body (:func:`~vdva_design.pipeline.adaptive_comparison.on_rigid_body`),
it prints per axis the minimum attenuation, dB, two ways measured in the same run:

* ``metric``: :func:`vdva_design.sim.moving_metrics.moving_metrics`, the axis error
  demodulated against the disturbance's phase, against the absorbers-off run;
* ``superposition``: the same demodulation of the error *the disturbance causes*, the run
  minus the same run with that disturbance's amplitude 0 (its frequency profile kept, so
  the prescribed rotor speed is the same), for the absorbers-on and the absorbers-off runs.

The second needs two runs per disturbance but sees nothing of the rest of the axis' error
(the attitude loop's tracking of the x/y loop's command, the rigid body's φ·θ products on
ψ); where the metric reads well below it, the rest leaks into the demodulation window.
The ``flat`` column is the metric with the flat three-period window it had before (the
baseline of the same structure): ``python benchmarks/bench_moving_metric.py``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from vdva_design.design import AXES, paper_design
from vdva_design.pipeline.adaptive_comparison import (
    fixed_variant,
    moving_span,
    on_rigid_body,
    rotor_driven_variant,
)
from vdva_design.scenarios.moving import phase_values
from vdva_design.scenarios.parse import get_scenario
from vdva_design.sim.moving_metrics import WINDOW_PERIODS, demodulated_amplitude
from vdva_design.sim.simulate import simulate
from vdva_design.tuning.tune import tune


def _error(result, axis):
    k = AXES.index(axis)
    return result.state[:, k] - result.pose_ref[:, k]


def _flat(t, e, theta, window):
    """The flat window's amplitude (running means of the four-term fit), as before."""
    n, half = t.size, round(0.5 * window / (t[1] - t[0]))
    out = np.full(n, np.nan)
    basis = np.stack([np.cos(theta), np.sin(theta), np.ones(n), t - t[0]], -1)
    for i in range(half, n - half, 5):             # every 5th sample: enough for a minimum
        sl = slice(i - half, i + half + 1)
        coef = np.linalg.lstsq(basis[sl], e[sl], rcond=None)[0]
        out[i] = np.hypot(coef[0], coef[1])
    return out


def main() -> None:
    design = tune(paper_design(), "optimal").design
    base = get_scenario("paper-1-moving")
    fixed = fixed_variant(design)
    rotor, pd = rotor_driven_variant(fixed, moving_span(base)), fixed.without_absorbers()
    print("plant  axis   metric  superposition  flat (3 periods)   dB, minimum over the window")
    for plant, scenario in (("ideal", base), ("rigid", on_rigid_body(design, base))):
        on, off = simulate(rotor, scenario, "sampled"), simulate(pd, scenario, "sampled")
        t0, t1 = scenario.window()
        for i, d in enumerate(scenario.disturbances):
            quiet = replace(scenario, disturbances=tuple(
                replace(x, amplitude=0.0) if j == i else x for j, x in enumerate(scenario.disturbances)))
            on0, off0 = simulate(rotor, quiet, "sampled"), simulate(pd, quiet, "sampled")
            theta = phase_values(d.frequency, d.omega, d.phase, on.t)
            cells = []
            for periods, demod in ((WINDOW_PERIODS, demodulated_amplitude), (3.0, _flat)):
                w = periods * 2.0 * np.pi / d.omega
                keep = (on.t >= max(t0, d.start) + 0.5 * w) & (on.t <= t1 - 0.5 * w)
                amp = {k: demod(on.t, e, theta, w)[keep] for k, e in (
                    ("on", _error(on, d.axis)), ("off", _error(off, d.axis)),
                    ("on-cause", _error(on, d.axis) - _error(on0, d.axis)),
                    ("off-cause", _error(off, d.axis) - _error(off0, d.axis)))}
                cells.append(np.nanmin(20 * np.log10(amp["off"] / amp["on"])))
                if periods == WINDOW_PERIODS:
                    cells.append(np.nanmin(20 * np.log10(amp["off-cause"] / amp["on-cause"])))
            print(f"{plant:6s} {d.axis:6s} {cells[0]:6.1f}  {cells[1]:13.1f}  {cells[2]:16.1f}")


if __name__ == "__main__":
    main()
