"""The JSON form of a :class:`~vdva_design.analysis.checks.DesignCheck` (``design.json``).
"""

from __future__ import annotations

from vdva_design.analysis.checks import DesignCheck
from vdva_design.config import design_from_dict, design_to_dict
from vdva_design.design import AXES, ConfigError, Design
from vdva_design.fileio import json_ready

__all__ = [
    "design_from_json",
    "design_json",
]


def design_json(design: Design, check: DesignCheck, tuning=None) -> dict:
    """The JSON-ready description of ``design`` and its ``check`` (and ``tuning``, if given).

    Schema: ``name``, ``tuning`` {``method``, ``notes``}, ``passed``, ``failures``,
    ``warnings``, ``separation`` {``ratio``, ``min``}, ``vehicle``, ``controller``,
    ``axes.<x|y|z|phi|theta|psi>`` with ``beta0``, ``beta1``,
    ``absorbers`` [{``omega``, ``mass``, ``stiffness``}], ``poles`` [[re, im] …],
    ``decay_rate``, ``damping``, ``ceiling``, ``ceiling_proved``, ``hurwitz`` {``symbolic``, ``numeric``},
    ``margins`` {``gain_margin``, ``gain_margin_lower`` (factors), ``phase_margin_deg``,
    ``crossover`` (rad/s), ``stability_margin``, ``motor_time_constant``, ``delay`` (the
    hold's T/2 plus a stated measurement delay, s), ``delay_left`` (s), ``disk`` {``alpha``,
    ``gain_lower``, ``gain_upper``, ``phase_deg``, ``frequency`` (rad/s), ``stable``}}: the
    margins of the vehicle's loop (the motor lag and the hold,
    :mod:`vdva_design.analysis.vehicle_loop`), ``rejection_db`` […], ``band_20db`` [[lo, hi] …],
    ``sampled`` {``stable``, ``spectral_radius``, ``rate``}, ``effort``,
    ``robustness`` {``motor_time_constant``, ``delay_margin``, ``delay_margin_left``,
    ``delay_margin_pd``, ``tau_limit``, ``tau_limit_pd`` (all s), ``covered``}: the
    fields of :class:`~vdva_design.analysis.checks.AxisCheck` (the model: linear loop
    + first-order motor lag + sample-and-hold). Non-finite numbers become ``null``
    (``tau_limit`` ``null``: no lag destabilises the loop). An axis with absorbers that
    follow the rotor speed also has ``moving_range`` {``lambda_range``, ``law``, ``analysed``,
    ``reason``, ``frozen_hurwitz_proved``, ``worst_decay`` (1/s), ``phase_margin_min_deg``,
    ``stability_margin_min``, ``rate_bound_per_s`` (fraction of Ω per s),
    ``omega_rate_bounds`` (rad/s², per absorber), ``floquet_rate_per_s`` (the triangle rate up
    to which the flown schedule is stable, fraction of Ω per s), ``floquet_unstable_per_s``
    (the first unstable one scanned, or null)}: :mod:`vdva_design.analysis.adaptive_range`.
    """
    base = design_to_dict(design)
    axes = {}
    for a in AXES:
        loop, c = design.axes[a], check.axes[a]
        m = c.margins
        axes[a] = {
            "beta0": loop.beta0, "beta1": loop.beta1,
            "absorbers": [{"omega": ab.omega, "mass": ab.mass, "stiffness": ab.stiffness}
                          for ab in loop.absorbers],
            "poles": [[float(p.real), float(p.imag)] for p in c.poles],
            "decay_rate": c.decay_rate, "damping": c.damping, "ceiling": c.ceiling,
            "ceiling_proved": c.ceiling_proved,
            "hurwitz": {"symbolic": c.hurwitz_symbolic, "numeric": c.hurwitz_numeric},
            "margins": {"gain_margin": m.gain_margin, "gain_margin_lower": m.gain_margin_lower,
                        "phase_margin_deg": m.phase_margin, "crossover": m.crossover,
                        "stability_margin": m.stability_margin,
                        "motor_time_constant": check.loop.motor_time_constant,
                        "delay": m.delay, "delay_left": m.delay_left,
                        "disk": {"alpha": c.disk.alpha, "gain_lower": c.disk.gain_lower,
                                 "gain_upper": c.disk.gain_upper, "phase_deg": c.disk.phase,
                                 "frequency": c.disk.frequency, "stable": c.disk.stable}},
            "rejection_db": list(c.rejection_db),
            "band_20db": [list(b) for b in c.band_20db],
            "sampled": {"stable": c.sampled_stable, "spectral_radius": c.sampled_radius,
                        "rate": check.rate},
            "effort": c.effort,
            "robustness": {"motor_time_constant": c.motor_time_constant,
                           "delay_margin": c.delay_margin,
                           "delay_margin_left": c.delay_margin_left,
                           "delay_margin_pd": c.delay_margin_pd,
                           "tau_limit": c.tau_limit, "tau_limit_pd": c.tau_limit_pd,
                           "covered": c.lag_covered},
        }
        if tuning is not None and a in tuning.axes:
            t = tuning.axes[a]
            axes[a]["tuning"] = {"note": t.note, "residual": t.residual,
                                 "pole_residual": t.pole_residual, "reachable": t.reachable,
                                 "certified": t.certified, "binding": list(t.binding),
                                 "bounds": t.bounds.as_dict()}
    out = {
        "name": design.name,
        "tuning": {"method": design.tuning,
                   "notes": tuning.notes() if tuning is not None else []},
        "passed": check.passed, "failures": check.failures(), "warnings": check.warnings(),
        "separation": {"ratio": check.separation, "min": check.separation_min},
        "vehicle": base["vehicle"], "controller": base["controller"], "axes": axes,
    }
    for m in check.moving:      # absorbers that follow the rotor speed: their declared range
        axes[m.axis]["moving_range"] = {
            "lambda_range": list(m.lambda_range), "law": m.law, "analysed": m.analysed,
            "reason": m.reason, "frozen_hurwitz_proved": m.proved, "worst_decay": m.worst_decay,
            "phase_margin_min_deg": m.phase_margin_min,
            "stability_margin_min": m.stability_margin_min,
            "rate_bound_per_s": m.rate_bound, "omega_rate_bounds": list(m.omega_rate_bounds()),
            "floquet_rate_per_s": m.floquet_rate, "floquet_unstable_per_s": m.floquet_unstable}
    return json_ready(out)


def design_from_json(data: dict) -> Design:
    """Read a design back from :func:`design_json` output (checks and poles are ignored).

    Raises
    ------
    ConfigError
        When a field is missing or out of range, naming it.
    """
    if not isinstance(data, dict) or "axes" not in data:
        raise ConfigError("axes", "is missing: not a vdva design JSON")
    axes = {}
    for axis, entry in data["axes"].items():
        if not isinstance(entry, dict):
            raise ConfigError(f"axes.{axis}", "must be an object")
        axes[axis] = {k: entry[k] for k in ("beta0", "beta1") if k in entry}
        axes[axis]["absorbers"] = [{k: ab[k] for k in ("omega", "mass") if k in ab}
                                   for ab in entry.get("absorbers", [])]
    vehicle = {k: v for k, v in data.get("vehicle", {}).items() if v is not None}
    table = {"name": data.get("name", "design"), "vehicle": vehicle,
             "controller": data.get("controller", {}), "axes": axes,
             "tuning": {"method": data.get("tuning", {}).get("method", "paper")}}
    return design_from_dict(table)



