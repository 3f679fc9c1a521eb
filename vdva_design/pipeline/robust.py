"""Monte Carlo robustness of a resolved design (issue 11): the study ``vdva robust`` runs.

:func:`robust_study` reads the CONFIG's ``[robust]`` table
(:mod:`vdva_design.pipeline.robust_spec`: runs, seed, scenario, mode, plant and the
distributions of mass, inertia, arm, τ_m, delay, disturbance frequency and amplitude),
runs it (:mod:`vdva_design.pipeline.robust_study`: a loop, a process or thread pool, or a
Dask cluster — the same records bit for bit) and summarises it per axis
(:mod:`vdva_design.pipeline.robust_results`: fraction bounded, 5/50/95th percentiles of the
RMS error and of the attenuation; ``robust.json``, ``robust.md``, ``robust.png``).
The small study ``vdva build`` includes in its report is
:func:`vdva_design.pipeline.robust_stage.robust_stage`.

Examples
--------
>>> from vdva_design.design import AXES
>>> from vdva_design.tuning.resolve import resolve
>>> res = robust_study(resolve(None), {"runs": 2, "seed": 3, "duration": 0.5,
...                                    "scenario": "paper-1"}, executor="serial")
>>> res.bounded_fraction, sorted(res.axes) == sorted(AXES)
(1.0, True)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

from vdva_design.design import ConfigError
from vdva_design.pipeline.robust_drivers import attribute
from vdva_design.pipeline.robust_results import RobustResult, summarize
from vdva_design.pipeline.robust_spec import RobustSpec, robust_spec_from_dict
from vdva_design.pipeline.robust_study import StudyContext, make_context, run_indices, run_nominal
from vdva_design.scenarios.parse import get_scenario
from vdva_design.scenarios.plant import plant_from_dict
from vdva_design.tuning.resolve import ResolvedDesign, resolve_scenario

__all__ = ["prepare_study", "robust_study"]


def prepare_study(resolved: ResolvedDesign, table: Mapping[str, Any] | None = None, *,
                  backend: str = "auto", **overrides) -> tuple[StudyContext, str]:
    """The study of ``resolved`` and its design fingerprint, validated; nothing is run.

    Parameters
    ----------
    resolved : ResolvedDesign
    table : mapping, optional
        The ``[robust]`` table; default: ``resolved.raw["robust"]`` (absent: the default study).
    backend : {"auto", "c", "vm"}
    **overrides
        ``runs``, ``seed``, ``scenario``, ``mode``, ``plant``, ``duration`` (None: the table's).

    Raises
    ------
    ConfigError
        A bad ``[robust]`` or ``[plant]`` table, an unknown scenario, or a plant this
        simulator cannot fly.
    """
    raw = resolved.raw
    if table is None:
        table = raw.get("robust")
    plant_table = raw.get("plant")
    base_plant = plant_from_dict(plant_table)
    spec: RobustSpec = robust_spec_from_dict(table, plant_model=base_plant.model, **overrides)
    scenario = get_scenario(spec.scenario, raw, duration=spec.duration)
    sresolved = resolve_scenario(scenario, resolved)
    plant = replace(base_plant, model=spec.plant)
    if spec.mode == "continuous" and plant.delay_samples and \
            "delay_samples" not in spec.distributions:
        raise ConfigError("robust.mode", "'continuous' has no controller period, and the "
                          f"[plant] table's delay_samples = {plant.delay_samples} is a "
                          "measurement delay: use mode 'sampled' or 'c' (or robust.delay_samples)")
    if spec.mode == "continuous" and sresolved.design.adaptive_absorbers():
        spec = replace(spec, mode="sampled")     # moving absorbers: the discrete step only
    if spec.omega_error is None:     # a rotor's harmonics share its speed's error
        spec = replace(spec, omega_error="common" if sresolved.design.rotor_absorbers()
                       else "per-frequency")
    ctx = make_context(sresolved.design, scenario, plant, spec, backend=backend)
    return ctx, sresolved.fingerprint


def robust_study(resolved: ResolvedDesign, table: Mapping[str, Any] | None = None, *,
                 executor: str = "auto", workers: int | None = None, scheduler=None,
                 chunk: int | None = None, backend: str = "auto",
                 progress: Callable[[int, int], None] | None = None,
                 **overrides) -> RobustResult:
    """Run the Monte Carlo study of ``resolved`` and summarise it.

    Parameters are those of :func:`prepare_study` and
    :func:`vdva_design.pipeline.robust_study.run_indices` (``executor``, ``workers``,
    ``scheduler``, ``chunk``, ``progress``). The result does not depend on how it ran.

    A study of a disturbed scenario also flies its nominal run (nothing drawn): the
    verdicts say whether an axis below the attenuation target misses it before any spread,
    and the run at such an axis's 5th percentile is flown again with one of its draws at a
    time (:func:`vdva_design.pipeline.robust_drivers.attribute`) to name the one that costs it.

    Returns
    -------
    RobustResult
        Write it with :func:`vdva_design.pipeline.robust_results.write_robust`.
    """
    ctx, fingerprint = prepare_study(resolved, table, backend=backend, **overrides)
    records = run_indices(ctx, executor=executor, workers=workers, scheduler=scheduler,
                          chunk=chunk, progress=progress)
    nominal = run_nominal(ctx) if ctx.scenario.disturbances else None
    result = summarize(ctx, records, fingerprint, nominal)
    return replace(result, attributions=attribute(ctx, result.records, result.p5()))

