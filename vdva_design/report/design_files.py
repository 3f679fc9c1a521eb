"""What the artifacts say about a resolved design: ``vdva design``'s output, ``design.toml``,
``design.json`` (their one renderer is :func:`render_design`; :func:`write_design` writes
both into a folder) and the design entries of every ``metrics.json`` (:func:`design_summary`).

TOML output is a valid CONFIG for every other command: the tuned design, its
``[tuning]`` table (method, bounds, place requests) and the tables of other stages
(``[scenarios]``, ``[build]``) of the input, under a comment header with the
fingerprint and the checks. JSON output is :func:`vdva_design.analysis.check_json.design_json`
plus the key ``fingerprint`` (read back with :func:`~vdva_design.analysis.check_json.design_from_json`).
"""

from __future__ import annotations

import json
from pathlib import Path

import tomli_w

from vdva_design.analysis.check_json import design_json
from vdva_design.analysis.checks import DesignCheck
from vdva_design.analysis.verdict import Verdict
from vdva_design.config import design_to_dict
from vdva_design.design import AXES, ConfigError
from vdva_design.tuning.resolve import ResolvedDesign, design_gains

__all__ = ["FORMATS", "design_summary", "render_design", "write_design"]

#: Output formats of :func:`render_design`.
FORMATS = ("toml", "json")
#: Tables of other stages that the TOML output carries over from the input.
_PASS_THROUGH = ("scenarios", "build")


def render_design(resolved: ResolvedDesign, check: DesignCheck, fmt: str = "toml",
                  verdict: Verdict | None = None) -> str:
    """The text of ``resolved`` with its ``check`` in format ``fmt`` (``toml`` or ``json``).

    ``verdict`` (:mod:`vdva_design.analysis.verdict`; default: the check's failures alone) gives
    the header's top line and its ``FAIL``/``EXPECTED`` lines, and the JSON key ``verdict``.

    Raises
    ------
    ConfigError
        Unknown format.
    """
    if fmt not in FORMATS:
        raise ConfigError("--format", f"unknown format {fmt!r}; allowed: {', '.join(FORMATS)}")
    result, raw = resolved.tuning, resolved.raw
    if verdict is None:
        verdict = Verdict(f"design `{resolved.design.name}`").add("design check", check.failures())
    if fmt == "json":
        data = {"fingerprint": resolved.fingerprint, **design_json(resolved.design, check, result),
                "verdict": verdict.to_dict()}
        return json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    data = design_to_dict(resolved.design)
    table = dict(raw.get("tuning") or {})
    table["method"] = result.method
    data["tuning"] = table
    for key in _PASS_THROUGH:
        if key in raw:
            data[key] = raw[key]
    return _toml_header(resolved, check, verdict) + tomli_w.dumps(data)


def write_design(resolved: ResolvedDesign, check: DesignCheck, folder: str | Path,
                 verdict: Verdict | None = None) -> list[Path]:
    """Write ``design.toml`` and ``design.json`` of ``resolved`` into ``folder`` (created),
    headed by ``verdict`` (see :func:`render_design`).

    Returns
    -------
    list of Path
        The files written, one per format of :data:`FORMATS`.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in FORMATS:
        path = folder / f"design.{fmt}"
        path.write_text(render_design(resolved, check, fmt, verdict), encoding="utf-8", newline="\n")
        paths.append(path)
    return paths


def _toml_header(resolved: ResolvedDesign, check: DesignCheck, verdict: Verdict) -> str:
    result = resolved.tuning
    lines = [f"# vdva design: method {result.method}; {verdict.headline()}",
             f"# design fingerprint: {resolved.fingerprint}",
             f"# time-scale separation (attitude/position pole magnitudes): "
             f"{check.separation:.3g} (≥ {check.separation_min:g} required)"]
    for a in AXES:
        c = check.axes[a]
        poles = ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in c.poles)
        ceiling = f" of ceiling {c.ceiling:g}" if c.ceiling else ""
        bands = ", ".join(f"{lo:.4g}–{hi:.4g}" for lo, hi in c.band_20db) or "none"
        lines.append(f"# {a}: poles [{poles}]")
        m, k = c.margins, c.disk
        gm = f"{m.gain_margin:.3g}" if m.gain_margin_lower == 0 else \
            f"{m.gain_margin_lower:.3g}–{m.gain_margin:.3g}"
        disk = f"{k.alpha:.3g} ({k.gain_lower:.3g}–{k.gain_upper:.3g}, {k.phase:.3g}°)" if k.stable \
            else "none (unstable)"
        lines.append(f"#   decay {c.decay_rate:.4g} 1/s{ceiling}, damping {c.damping:.3g}, "
                     f"≥20 dB band {bands} rad/s, sampled radius {c.sampled_radius:.6g}")
        loop = check.loop
        meas = (f"measurement delay {1e3 * loop.measurement_delay:.3g} ms" if loop.measurement_delay > 0
                else "no measurement delay stated")
        lines.append(f"#   margins (motor lag τ_m = {1e3 * loop.motor_time_constant:.3g} ms, hold "
                     f"T/2 = {1e3 * loop.hold_delay:.3g} ms, {meas}): "
                     f"phase {m.phase_margin:.3g}°, "
                     f"gain {gm}, |1 + L| ≥ {m.stability_margin:.3g}, disk {disk}")
    if result.method == "optimal":
        for a in AXES:
            used = ", ".join(f"{k} = {v:.6g}" for k, v in result.axes[a].bounds.as_dict().items())
            lines.append(f"# bounds {a}: {used or 'none'}")
    lines += [f"# {line}" for line in verdict.lines()]
    lines += [f"# warning {w}" for w in check.warnings()]
    lines += [f"# note {n}" for n in result.notes()]
    return "\n".join(lines) + "\n\n"


def design_summary(resolved: ResolvedDesign, failures: list[str]) -> dict:
    """The design entries of a ``metrics.json``: the design a run used and its verdict.

    Keys: ``design_fingerprint`` (:func:`vdva_design.tuning.resolve.design_fingerprint`),
    ``design`` (``name``, tuning ``method`` and ``axes``: β0, β1 and absorbers per axis,
    see :func:`vdva_design.tuning.resolve.design_gains`), ``design_passed`` (bool) and
    ``design_failures`` (the failed checks). The fingerprint and gains are those of the
    resolved design, as ``vdva design`` prints it.
    """
    return {"design_fingerprint": resolved.fingerprint,
            "design": {"name": resolved.design.name, "method": resolved.method,
                       "axes": design_gains(resolved.design)},
            "design_passed": not failures, "design_failures": list(failures)}
