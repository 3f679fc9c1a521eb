"""Benchmark of ``vdva robust``: runs per second of the batched study, measured in one run.

A script, not a test. On a 20 s scenario (``paper-1-disturbed`` with its disturbances
moved to t = 10 s, metrics window [15, 20] s, RK4 at 1 ms, 20 001 points) it times, side
by side:

* ``loop``: a Python loop of single :func:`vdva_design.sim.simulate.simulate` calls on the
  same scenarios the study flies (the baseline);
* ``study serial``: :func:`vdva_design.pipeline.robust.robust_study` in-process (the loop
  plus sampling, metrics, attenuation and the summary);
* ``study 1 / 2 workers``: the same with a process pool of 1 and 2 workers (the ratio is
  the 1 → 2 worker scaling); ``dask local:2`` with ``--dask``.

The study draws Ω ± 5 % and A ± 20 % (``drawn``): every run is a different scenario, but
the disturbances are runtime parameters of the compiled loop
(:func:`vdva_design.sim.closed_loop.loop_key`), so all runs fly one loop, built and compiled
once (before the timings). ``--rigid-body`` adds the same study on the rigid-body plant
(mass, inertia, τ_m drawn; sampled mode).

The machine may be shared with other jobs: compare the ratios, not the seconds.

On the two cores alone (load 0.8–1.8), 1,000 runs, after e19a3e6 (no noise input when
there is no noise, the pool starting after run 0, gc.freeze, glibc keeping freed arrays):
loop of simulate 22.5 s (44.5 runs/s); study serial 37.7 s; study with 2 processes 22.4 s
(44.6 runs/s, 1 → 2 processes 1.68×); Dask local:2 32.2 s (31.1 runs/s); the JSON identical
in all; ``vdva robust`` end to end (``--cli``: a fresh interpreter, imports 3–4 s, resolution,
the cached loop, the pool, the files and the figure) **26.1 s** (the issue's < 30 s).

Before e19a3e6, on the two cores alone (load 0.3–1.9), 1,000 runs: loop of simulate 29.1 s (34.4 runs/s);
study serial 47.3 s; study with 2 processes 25.0 s (40.1 runs/s, 1 → 2 processes 1.89×);
Dask local:2 38.7 s (25.8 runs/s); the JSON identical in all. ``vdva robust --runs 1000``
end to end (imports, the cached loop, the pool, the figure of 1,000 runs) took 38 s.

Measured (2 shared cores, another job holding about one of them; ``load`` as printed):

=========================  ===============================  =================================
                           before (34b773c, 200 runs)       after (1,000 runs)
=========================  ===============================  =================================
loop of simulate           16.8 runs/s (60 ms/run, 2.2)     30.2 runs/s (33 ms/run, 2.5)
study serial               2.9 runs/s (3.5)                 18.3 runs/s (55 ms/run, 2.8)
study 2 processes          4.5 runs/s (4.3)                 17.7 runs/s (3.3)
=========================  ===============================  =================================

Interleaved in one window (40 runs each, load 2.3–2.7): a ``simulate`` call 43 → 26 ms and
72 → 41 ms (1.7×), a study run (:func:`~vdva_design.pipeline.robust_study.run_one`) 234 → 42
ms and 275 → 56 ms (5×). The two changes: the references (their segments' if_else chains,
~600 of the continuous step's 1,818 instructions, evaluated at t, t + h/2, t + h) are a
table computed once per time grid, no longer inside every step
(:func:`~vdva_design.sim.loop_functions.reference_function`; the step is now 1,217
instructions, the same numbers to the last bit); and the harmonic fit
(:func:`~vdva_design.sim.metrics.harmonic_amplitudes`) solves the normal equations with
einsum instead of a LAPACK SVD of the tall basis, whose multithreaded BLAS cost 100–150 ms
per fit on a loaded machine (2 ms now). A run is now ~25–35 ms of compiled loop and ~15 ms
of Python (simulate's checks, the errors, the fit). 1,000 runs × 20 s at 55 ms/run on one
core is ~28 s on two free cores (the issue's < 30 s); with one core taken by another job
the two-worker study did not beat the serial one here. A second 1,000-run measurement of the
committed state (load 2.5–3.0, the other job at 100 % of a core): loop 43.7 runs/s (23
ms/run), study serial 22.9 runs/s (43.6 s), 2 processes 23.2 runs/s (43.1 s); identical JSON.

Run: ``python benchmarks/bench_robust.py [--runs 1000] [--dask] [--rigid-body] [--cli]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from vdva_design.pipeline.robust import prepare_study, robust_study
from vdva_design.pipeline.robust_results import robust_json_text
from vdva_design.pipeline.robust_spec import sample_run
from vdva_design.pipeline.robust_study import _run_inputs
from vdva_design.sim.simulate import SimulationError, simulate
from vdva_design.tuning.resolve import resolve

SCENARIO = {"base": "paper-1-disturbed", "duration": 20.0, "metrics_window": [15.0, 20.0],
            "disturbances": [
                {"axis": "x", "amplitude": 1.0, "omega": 5.0, "start": 10.0},
                {"axis": "y", "amplitude": 1.0, "omega": 5.0, "start": 10.0},
                {"axis": "z", "amplitude": 1.0, "omega": 20.0, "start": 10.0},
                {"axis": "phi", "amplitude": 0.3, "omega": 100.0, "start": 5.0},
                {"axis": "theta", "amplitude": 0.3, "omega": 80.0, "start": 10.0},
                {"axis": "psi", "amplitude": 1.0, "omega": 30.0, "start": 10.0}]}


def _timed(label, runs, func):
    t0 = time.perf_counter()
    out = func()
    dt = time.perf_counter() - t0
    print(f"  {label:22s} {dt:8.2f} s  {runs / dt:8.1f} runs/s   (load {os.getloadavg()[0]:.2f})")
    return dt, out


def bench(resolved, table, runs, dask):
    table = {**table, "runs": runs}
    ctx, _ = prepare_study(resolved, table)
    inputs = []
    for k in range(runs):
        params = sample_run(ctx.spec, k, n_frequencies=len(ctx.frequencies),
                            n_disturbances=len(ctx.scenario.disturbances))
        inputs.append(_run_inputs(ctx, params))

    def fly(scenario, plant):
        try:
            return simulate(ctx.design, scenario, ctx.spec.mode, plant=plant)
        except SimulationError as exc:
            return exc.result

    def loop():
        for s, p in inputs:     # the results are dropped (1,000 of them would hold ~9 GB)
            fly(s, p)

    fly(*inputs[0])     # build and compile the one loop before timing
    t_loop, _ = _timed("loop of simulate", runs, loop)
    t_ser, ser = _timed("study serial", runs,
                        lambda: robust_study(resolved, table, executor="serial"))
    t_two, two = _timed("study 2 processes", runs,
                        lambda: robust_study(resolved, table, executor="processes", workers=2))
    same = robust_json_text(ser) == robust_json_text(two)
    line = (f"  ratios: 2 processes / loop {t_loop / t_two:.2f}x, serial study / loop "
            f"{t_loop / t_ser:.2f}x, 1 -> 2 processes {t_ser / t_two:.2f}x")
    if dask:
        t_dask, dres = _timed("dask local:2", runs,
                              lambda: robust_study(resolved, table, scheduler="local:2"))
        same = same and robust_json_text(dres) == robust_json_text(ser)
        line += f", dask local:2 / loop {t_loop / t_dask:.2f}x"
    print(line + f"; identical JSON: {same}; bounded {ser.bounded_fraction:.1%}")
    return t_loop


DRAWN = {"scenario": "bench", "seed": 0,
         "disturbance_omega_error": {"dist": "uniform", "low": -0.05, "high": 0.05},
         "disturbance_amplitude_error": {"dist": "uniform", "low": -0.2, "high": 0.2}}


def _inline(d: dict) -> str:
    return "{" + ", ".join(f"{k} = {json.dumps(v)}" for k, v in d.items()) + "}"


def _toml_config(runs: int) -> str:
    """A CONFIG with the benchmark's scenario as ``[scenarios.bench]`` and its study."""
    rows = ",\n".join("  " + _inline(d) for d in SCENARIO["disturbances"])
    study = "".join(f"{k} = {_inline(v) if isinstance(v, dict) else json.dumps(v)}\n"
                    for k, v in DRAWN.items())
    return (f'[scenarios.bench]\nbase = "{SCENARIO["base"]}"\nduration = {SCENARIO["duration"]}\n'
            f"metrics_window = {SCENARIO['metrics_window']}\ndisturbances = [\n{rows},\n]\n"
            f"[robust]\n{study}runs = {runs}\n")


def cli(runs, t_loop):
    """``vdva robust`` end to end in a fresh interpreter: imports, resolution, the cached loop,
    the pool, the files and the figure (the issue's "< 30 s on two cores")."""
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp, "bench.toml")
        config.write_text(_toml_config(runs))
        cmd = [sys.executable, "-m", "vdva_design", "robust", str(config), "-q",
               "--out", str(Path(tmp, "out"))]
        subprocess.run(cmd, check=True, capture_output=True)     # warm: the loop compiled
        dt, _ = _timed("vdva robust (CLI)", runs,
                       lambda: subprocess.run(cmd, check=True, capture_output=True))
    print(f"  end to end {dt:.1f} s for {runs} runs of {SCENARIO['duration']:g} s; "
          f"loop of simulate / CLI {t_loop / dt:.2f}x")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="runs of each study")
    ap.add_argument("--dask", action="store_true", help="also a local two-worker Dask cluster")
    ap.add_argument("--rigid-body", action="store_true", help="also a rigid-body plant study")
    ap.add_argument("--cli", action="store_true",
                    help="also `vdva robust` end to end (a fresh process; warmed once)")
    args = ap.parse_args()
    resolved = replace(resolve(None), raw={"scenarios": {"bench": SCENARIO}})
    drawn = DRAWN
    print(f"drawn disturbances, {args.runs} runs of a 20 s scenario (continuous, RK4 1 ms, "
          f"{os.cpu_count()} CPUs):")
    t_loop = bench(resolved, drawn, args.runs, args.dask)
    if args.cli:
        cli(args.runs, t_loop)
    if args.rigid_body:
        rigid = {**drawn, "plant": "rigid-body",
                 "mass_error": {"dist": "uniform", "low": -0.05, "high": 0.05},
                 "inertia_error": {"dist": "uniform", "low": -0.05, "high": 0.05},
                 "motor_time_constant": {"dist": "uniform", "low": 0.0, "high": 0.0005}}
        print(f"rigid-body plant, {args.runs} runs (sampled at 1 kHz, RK4 1 ms):")
        bench(resolved, rigid, args.runs, False)


if __name__ == "__main__":
    main()
