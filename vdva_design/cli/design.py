"""``vdva design``: tune the gains and absorbers of a design and print it with its checks.

Usage::

    vdva design [CONFIG] [--method paper|place|optimal] [--format toml|json] [--out FILE]

The method comes from ``--method``, else the config's ``[tuning] method``, else
``paper``; bounds and place requests from the config's ``[tuning]`` table (see
:func:`vdva_design.tuning.tuning_options`). TOML output is a valid CONFIG for every
other command (with the checks as comments); JSON output follows
:func:`vdva_design.checks.design_json` (read back with
:func:`~vdva_design.checks.design_from_json`). Exit 0 when every check passes, 1 when one
fails (the design is still printed, marked as failing), 2 on bad input (nothing
written).
"""

from __future__ import annotations

import json

import click
import tomli_w

from ..checks import DesignCheck, check_design, design_json
from ..config import AXES, ConfigError, design_to_dict
from ..tuning import TuningResult, tune, tuning_options
from ._common import atomic_write, config_argument, fail_on_config_error, load

__all__ = ["command", "render"]

_FORMATS = ("toml", "json")
#: Tables of other stages that the TOML output carries over from the input.
_PASS_THROUGH = ("scenarios", "build")


def render(result: TuningResult, check: DesignCheck, fmt: str, raw: dict | None = None) -> str:
    """The text ``vdva design`` prints for ``result`` and ``check`` in format ``fmt``.

    ``raw`` is the parsed input config: its ``[tuning]`` table (bounds, place
    requests) and the tables of other stages (``[scenarios]``, ``[build]``) are
    carried into the TOML output, so it configures every command as the input did.
    """
    if fmt == "json":
        return json.dumps(design_json(result.design, check, result), indent=2,
                          ensure_ascii=False, allow_nan=False) + "\n"
    raw = raw or {}
    data = design_to_dict(result.design)
    table = dict(raw.get("tuning") or {})
    table["method"] = result.method
    data["tuning"] = table
    for key in _PASS_THROUGH:
        if key in raw:
            data[key] = raw[key]
    return _toml_header(result, check) + tomli_w.dumps(data)


def _toml_header(result: TuningResult, check: DesignCheck) -> str:
    verdict = "every check passes" if check.passed else "UNSTABLE or FAILING — see below"
    lines = [f"# vdva design: method {result.method}; {verdict}",
             f"# time-scale separation (attitude/position pole magnitudes): "
             f"{check.separation:.3g} (≥ {check.separation_min:g} required)"]
    for a in AXES:
        c = check.axes[a]
        poles = ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in c.poles)
        ceiling = f" of ceiling {c.ceiling:g}" if c.ceiling else ""
        bands = ", ".join(f"{lo:.4g}–{hi:.4g}" for lo, hi in c.band_20db) or "none"
        lines.append(f"# {a}: poles [{poles}]")
        lines.append(f"#   decay {c.decay_rate:.4g} 1/s{ceiling}, damping {c.damping:.3g}, "
                     f"phase margin {c.margins.phase_margin:.3g}°, ≥20 dB band {bands} rad/s, "
                     f"sampled radius {c.sampled_radius:.6g}")
    if result.method == "optimal":
        for a in AXES:
            used = ", ".join(f"{k} = {v:.6g}" for k, v in result.axes[a].bounds.as_dict().items())
            lines.append(f"# bounds {a}: {used or 'none'}")
    lines += [f"# FAIL {f}" for f in check.failures()]
    lines += [f"# warning {w}" for w in check.warnings()]
    lines += [f"# note {n}" for n in result.notes()]
    return "\n".join(lines) + "\n\n"


@click.command(name="design")
@config_argument
@click.option("--method", "method", default=None, metavar="paper|place|optimal",
              help="Tuning method (default: the config's [tuning] method, else paper).")
@click.option("--format", "fmt", default="toml", metavar="toml|json", show_default=True,
              help="Output format.")
@click.option("--out", "out", default=None, type=click.Path(dir_okay=False),
              help="Write to FILE instead of standard output.")
@fail_on_config_error
def command(config, method, fmt, out):
    """Select β0, β1 and the absorbers of every axis and check the design."""
    if fmt not in _FORMATS:
        raise ConfigError("--format", f"unknown format {fmt!r}; allowed: {', '.join(_FORMATS)}")
    design, raw = load(config)
    options = tuning_options(raw.get("tuning"))
    if method is not None:
        options["method"] = method
    result = tune(design, **options)
    check = check_design(result.design)
    text = render(result, check, fmt, raw)
    for axis, t in result.axes.items():
        if t.reachable is False:        # place: say so when the request was not reachable
            click.echo(f"note: {axis}: {t.note}", err=True)
    if out:
        atomic_write(out, text)
    else:
        click.echo(text, nl=False)
    raise SystemExit(0 if check.passed else 1)
