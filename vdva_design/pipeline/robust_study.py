"""Running a Monte Carlo study: one run per index, in a loop, a process pool or a Dask cluster.

Run k (:func:`run_one`) draws its parameters (:func:`vdva_design.pipeline.robust_spec.sample_run`),
builds its scenario (disturbance Ω and A scaled by the drawn relative errors, with
:func:`dataclasses.replace`; with ``omega_error = "common"`` the lowest frequency's error
scales every frequency, as one rotor speed's error scales its harmonics) and its
:class:`~vdva_design.scenarios.plant.PlantSpec`, flies the design through
:func:`vdva_design.sim.simulate.simulate` and reduces the trajectory to per-axis numbers
(:class:`AxisRun`). It depends on (context, k) only, so a study gives the same records, bit
for bit, in a loop, a pool of processes or threads, or a Dask cluster, in any batching and
order. :func:`run_parameters` flies any subset of a run's draws (the rest nominal).

Per run and axis
----------------
bounded
    The run reached the end (no :class:`~vdva_design.sim.simulate.SimulationError`: the state
    stayed finite and |φ|, |θ| < π/2) and max |e| over the whole run is at most
    ``bound_position`` (x, y, z, m) or ``bound_angle`` (φ, θ, ψ, rad). A diverged run is
    unbounded on every axis.
rms
    RMS of e over the scenario's metrics window (:func:`vdva_design.sim.metrics.compute_metrics`).
attenuation_db
    At each of the axis's disturbance frequencies — the run's *true* Ω (1 + ε), where the
    error has its energy, the absorber staying tuned to the nominal Ω — 20·log10(baseline
    amplitude / amplitude of e), the smallest over the axis's frequencies (as
    ``metrics.json``); None at a frequency whose disturbance does not act over the whole
    metrics window (:func:`~vdva_design.sim.metrics.window_frequencies`: it starts after the
    window opens). The amplitude is the joint harmonic fit of
    :func:`~vdva_design.sim.metrics.harmonic_amplitudes`. The baseline is:

    ``"linear"`` (default, free)
        |Σ A_d e^{jφ_d}| · |E/F(jΩ)| of the design's absorbers-off axis loop
        (:func:`vdva_design.analysis.linear_loop.axis_transfer`), driven by the run's own
        disturbances. No second simulation. On the paper's nominal runs it equals the
        simulated baseline within 0.1 dB on z, φ, θ, ψ; on x and y the nonlinear
        absorbers-off run is ≈ 3 dB worse than the decoupled linear loop (attitude
        coupling), so there the linear figure is conservative.
    ``"simulated"``
        The same run (plant, disturbances) with every absorber removed, as
        :func:`vdva_design.pipeline.scenario_run.run_scenario` does: exact, twice the cost.

Execution
---------
``executor="serial"`` is an in-process loop; ``"processes"`` a
:class:`~concurrent.futures.ProcessPoolExecutor` (``fork`` where there is one: a
worker starts with the parent's loaded loops, imports nothing again and does not re-run
``__main__``; else ``spawn``); ``"threads"`` a thread pool (the
compiled loop runs in C through ctypes, which releases the GIL); ``scheduler`` a Dask
distributed :class:`~distributed.Client`, an address, or ``"local:N"`` (a
:class:`~distributed.LocalCluster` of N one-thread worker processes started here).
Indices are sent in contiguous chunks. The drawn numbers (Ω, A, the true vehicle, the
bias) are runtime parameters of the compiled loop, which is memoised by its structure
only (:func:`vdva_design.sim.closed_loop.loop_key`; the delay length is structure, so a
study drawing delays flies one loop per delay): a study builds and compiles its loop once
per machine (the C is cached on disk by content hash,
:func:`vdva_design.sim.compiler.cache_dir`) and loads it once per worker.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import functools
import gc
import math
import multiprocessing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from vdva_design.analysis.linear_loop import axis_transfer
from vdva_design.design import AXES, POSITION_AXES, ConfigError, Design
from vdva_design.pipeline.robust_spec import RobustSpec, sample_run
from vdva_design.scenarios.plant import PlantSpec, validate_plant
from vdva_design.scenarios.scenario import Scenario
from vdva_design.sim.metrics import (
    compute_metrics,
    disturbance_frequencies,
    harmonic_amplitudes,
    window_frequencies,
)
from vdva_design.sim.simulate import SimulationError, simulate

__all__ = ["EXECUTORS", "AxisRun", "RunRecord", "StudyContext", "make_context",
           "run_chunk", "run_indices", "run_nominal", "run_one", "run_parameters"]

#: Local executors of :func:`run_indices`.
EXECUTORS = ("auto", "serial", "threads", "processes")

#: Whether :func:`~vdva_design.sim.simulate.simulate` takes a ``plant`` (the rigid-body plant).

_PLANT_FIELDS = ("mass_error", "arm_length_error", "motor_time_constant", "delay_samples")


@dataclass(frozen=True)
class StudyContext:
    """Everything a run needs besides its index (picklable, sent once to each worker).

    Attributes
    ----------
    design : Design
    scenario : Scenario
        The nominal scenario (duration applied).
    plant : PlantSpec
        The nominal plant (model from the spec).
    spec : RobustSpec
    backend : str
        Passed to :func:`~vdva_design.sim.simulate.simulate`.
    frequencies : tuple of float
        Distinct nominal disturbance frequencies, ascending, rad/s.
    baseline_tf : dict
        Axis → (numerator, denominator) coefficients of E/F of the absorbers-off loop.
    """

    design: Design
    scenario: Scenario
    plant: PlantSpec
    spec: RobustSpec
    backend: str
    frequencies: tuple[float, ...]
    baseline_tf: dict


@dataclass(frozen=True)
class AxisRun:
    """One axis of one run (see the module notes); values in m or rad, dB; None if undefined."""

    bounded: bool
    peak: float | None
    rms: float | None
    attenuation_db: float | None


@dataclass(frozen=True)
class RunRecord:
    """One run: its index, drawn parameters, why it stopped (or None) and its axes."""

    index: int
    parameters: dict
    error: str | None
    time_s: float | None
    baseline_error: str | None
    axes: dict[str, AxisRun]

    @property
    def bounded(self) -> bool:
        """Bounded on every axis."""
        return all(a.bounded for a in self.axes.values())


def make_context(design: Design, scenario: Scenario, plant: PlantSpec, spec: RobustSpec, *,
                 backend: str = "auto") -> StudyContext:
    """The :class:`StudyContext` of a study: its design, scenario, plant and the
    absorbers-off transfer functions of the linear attenuation baseline."""
    freqs = tuple(sorted({float(d.omega) for d in scenario.disturbances}))
    off = design.without_absorbers()
    tfs = {}
    for a in AXES:
        tf = axis_transfer(off, a)
        tfs[a] = (np.asarray(tf.num[0][0], dtype=float), np.asarray(tf.den[0][0], dtype=float))
    return StudyContext(design=design, scenario=scenario, plant=plant, spec=spec,
                        backend=backend, frequencies=freqs, baseline_tf=tfs)


def _run_inputs(ctx: StudyContext, params: dict) -> tuple[Scenario, PlantSpec]:
    """Run's scenario and plant from its drawn parameters."""
    dists = ctx.scenario.disturbances
    drawn = params.get("disturbance_omega_error", [0.0] * len(ctx.frequencies))
    if ctx.spec.omega_error == "common" and drawn:    # one speed: the lowest frequency's draw
        drawn = [drawn[0]] * len(drawn)
    w_err = dict(zip(ctx.frequencies, drawn, strict=True))
    a_err = params.get("disturbance_amplitude_error", [0.0] * len(dists))
    new = tuple(replace(d, omega=d.omega * (1.0 + w_err[float(d.omega)]),
                        amplitude=d.amplitude * (1.0 + e)) for d, e in zip(dists, a_err, strict=True))
    scenario = replace(ctx.scenario, disturbances=new)
    changes = {k: params[k] for k in _PLANT_FIELDS if k in params}
    if "inertia_error" in params:
        changes["inertia_error"] = tuple(params["inertia_error"])
    plant = validate_plant(replace(ctx.plant, **changes), "robust.plant")
    return scenario, plant


def _simulate(ctx: StudyContext, scenario: Scenario, plant: PlantSpec):
    return simulate(ctx.design, scenario, ctx.spec.mode, backend=ctx.backend, plant=plant)


def _linear_attenuation(ctx: StudyContext, scenario: Scenario, axis: str, amplitudes: dict):
    """Smallest 20·log10(linear absorbers-off amplitude / amplitude) at the axis's frequencies
    whose disturbances act over the whole metrics window (None if none does)."""
    num, den = ctx.baseline_tf[axis]
    t0 = scenario.window()[0]
    worst = None
    for w in window_frequencies(scenario, t0, axis):
        force = abs(sum(d.amplitude * np.exp(1j * d.phase) for d in scenario.disturbances
                        if d.axis == axis and float(d.omega) == w and d.start <= t0))
        base = force * abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w))
        amp = amplitudes.get(w, 0.0)
        if not (amp > 0.0 and base > 0.0):
            return None
        att = float(20.0 * math.log10(base / amp))
        worst = att if worst is None else min(worst, att)
    return worst


def run_nominal(ctx: StudyContext) -> RunRecord:
    """The study's run with nothing drawn (index −1): the nominal plant and disturbances."""
    return run_parameters(ctx, {}, -1)


def run_one(ctx: StudyContext, k: int) -> RunRecord:
    """Run ``k`` of the study (0 ≤ k < runs); a divergence is a record, never an exception."""
    return run_parameters(ctx, sample_run(ctx.spec, k, n_frequencies=len(ctx.frequencies),
                                          n_disturbances=len(ctx.scenario.disturbances)), k)


def run_parameters(ctx: StudyContext, params: dict, k: int) -> RunRecord:
    """Fly the study's design with the drawn ``params`` (a subset of
    :func:`~vdva_design.pipeline.robust_spec.sample_run`'s: the others nominal), as run ``k``."""
    spec = ctx.spec
    scenario, plant = _run_inputs(ctx, params)
    try:
        result = _simulate(ctx, scenario, plant)
    except SimulationError as exc:
        down = AxisRun(bounded=False, peak=None, rms=None, attenuation_db=None)
        return RunRecord(index=k, parameters=params, error=exc.reason, time_s=exc.time,
                         baseline_error=None, axes=dict.fromkeys(AXES, down))
    baseline, baseline_error = None, None
    if spec.attenuation == "simulated" and scenario.disturbances and scenario.absorbers:
        try:
            baseline = _simulate(ctx, replace(scenario, absorbers=False), plant)
        except SimulationError as exc:
            baseline_error = exc.reason
    errors = result.state[:, :6] - result.pose_ref         # e of every axis, AXES order
    peaks = np.max(np.abs(errors), axis=0)
    if spec.attenuation == "simulated":
        metrics = compute_metrics(result, baseline=baseline)
        rms = {a: metrics.axes[a].rms for a in AXES}
    else:   # one joint fit of the six errors (one SVD, not six), as compute_metrics
        t0, t1 = scenario.window()
        mask = result.window(t0, t1)
        window = errors[mask]
        omegas = disturbance_frequencies(result)
        amps = harmonic_amplitudes(result.t[mask], window, omegas).reshape(len(omegas), 6)
        rms = {a: float(np.sqrt(np.mean(window[:, i] ** 2))) for i, a in enumerate(AXES)}
    axes = {}
    for i, a in enumerate(AXES):
        peak = float(peaks[i])
        bound = spec.bound_position if a in POSITION_AXES else spec.bound_angle
        if spec.attenuation == "simulated":
            att = metrics.attenuation(a) if baseline is not None else None
            att = None if att is None or not math.isfinite(att) else float(att)
        else:
            att = _linear_attenuation(ctx, scenario, a,
                                      {w: float(amps[j, i]) for j, w in enumerate(omegas)})
        axes[a] = AxisRun(bounded=peak <= bound, peak=peak, rms=rms[a],
                          attenuation_db=att)
    return RunRecord(index=k, parameters=params, error=None, time_s=None,
                     baseline_error=baseline_error, axes=axes)


#: glibc's mallopt parameters: M_TRIM_THRESHOLD, M_MMAP_THRESHOLD (malloc.h).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


@functools.cache
def _retain_freed_memory() -> None:
    """Let glibc keep a run's freed arrays for the next run (once per process; glibc only).

    A run allocates ~14 MB of arrays (states, auxiliaries, errors) and frees them. By
    default glibc serves blocks that large by mmap, or trims them off the heap when freed,
    so every run faults its pages in afresh: ~1,000 faults and 4–10 ms of kernel time per
    run, a quarter of a 20 s run on a loaded machine. Serving them from the heap (below
    32 MB) and trimming only above 64 MB free removes the faults; the numbers are the same.
    """
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):     # not glibc: keep the allocator's policy
        return
    mallopt(_M_MMAP_THRESHOLD, 32 << 20)
    mallopt(_M_TRIM_THRESHOLD, 64 << 20)


def run_chunk(ctx: StudyContext, indices: Sequence[int]) -> list[RunRecord]:
    """:func:`run_one` over ``indices``, in order (the unit of work sent to a worker)."""
    _retain_freed_memory()
    return [run_one(ctx, k) for k in indices]


def _chunks(runs: int, workers: int, chunk: int | None, start: int = 0) -> list[range]:
    size = chunk or max(1, min(25, math.ceil((runs - start) / (4 * max(1, workers)))))
    return [range(i, min(runs, i + size)) for i in range(start, runs, size)]


def _local_cluster(n: int):
    from distributed import LocalCluster  # optional dependency, imported when used

    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                        dashboard_address=None)


def _parse_local(address: str) -> int | None:
    if not address.startswith("local:"):
        return None
    tail = address[len("local:"):]
    if not tail.isdigit() or not 1 <= int(tail) <= 256:
        raise ConfigError("--scheduler", f"'local:N' needs 1 ≤ N ≤ 256 workers, got {address!r}")
    return int(tail)


def _run_dask(ctx, chunks, scheduler, progress):
    from distributed import Client, as_completed  # optional dependency

    owned = []
    if isinstance(scheduler, str):
        n = _parse_local(scheduler)
        if n is not None:
            cluster = _local_cluster(n)
            owned.append(cluster)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=30)
            except (OSError, TimeoutError) as exc:
                raise ConfigError("--scheduler", f"cannot reach {scheduler!r}: {exc}") from None
        owned.insert(0, client)
    else:
        client = scheduler
    try:
        ctx_future = client.scatter(ctx, broadcast=True)
        futures = client.map(run_chunk, [ctx_future] * len(chunks), [list(c) for c in chunks],
                             pure=False)
        done = 0
        for fut in as_completed(futures):
            done += len(fut.result())
            progress(done)
        return [r for f in futures for r in f.result()]
    finally:
        for obj in owned:
            obj.close()


def run_indices(ctx: StudyContext, *, executor: str = "auto", workers: int | None = None,
                scheduler=None, chunk: int | None = None,
                progress: Callable[[int, int], None] | None = None) -> list[RunRecord]:
    """Every run of ``ctx.spec``, ordered by index.

    Parameters
    ----------
    ctx : StudyContext
    executor : {"auto", "serial", "threads", "processes"}
        How to run locally (``"auto"``: processes when ``workers`` > 1, else serial);
        ignored with ``scheduler``.
    workers : int, optional
        Local workers (default: the CPU count).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address, ``"local:N"``, or a client.
    chunk : int, optional
        Runs per task (default: about runs / (4 workers), at most 25). The records do not
        depend on it.
    progress : callable, optional
        ``progress(done, total)`` after every finished task.

    Returns
    -------
    list of RunRecord
    """
    if executor not in EXECUTORS:
        raise ConfigError("--executor", f"must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    runs = ctx.spec.runs
    workers = workers or multiprocessing.cpu_count()
    if workers < 1:
        raise ConfigError("--workers", f"must be ≥ 1, got {workers}")

    def tick(done):
        if progress is not None:
            progress(done, runs)

    if scheduler is not None:
        records = _run_dask(ctx, _chunks(runs, workers, chunk), scheduler, tick)
        return sorted(records, key=lambda r: r.index)
    if executor == "auto":
        executor = "processes" if workers > 1 and runs > 1 else "serial"
    # The objects alive now (SymPy, CasADi, the design) are never garbage: out of the
    # collector's sight, the runs' collections do not walk them, and forked workers do not
    # copy the pages their reference counts sit on (gc.freeze's documented use).
    gc.freeze()
    try:
        return _run_local(ctx, executor, workers, chunk, tick)
    finally:
        gc.unfreeze()


def _run_local(ctx: StudyContext, executor: str, workers: int, chunk: int | None,
               tick: Callable[[int], None]) -> list[RunRecord]:
    runs = ctx.spec.runs
    if executor == "serial":
        records = []
        for c in _chunks(runs, workers, chunk):
            records += run_chunk(ctx, c)
            tick(len(records))
        return records
    if executor == "threads":
        pool, first = cf.ThreadPoolExecutor(workers), []
    else:   # run 0 here: the forked workers start with its loop built and loaded
        first = run_chunk(ctx, [0])
        tick(1)
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        pool = cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(method))
    with pool:
        futures = [pool.submit(run_chunk, ctx, list(c))
                   for c in _chunks(runs, workers, chunk, start=len(first))]
        done = len(first)
        for fut in cf.as_completed(futures):
            done += len(fut.result())
            tick(done)
        return first + [r for f in futures for r in f.result()]
