"""``vdva design``: tune the gains and absorbers of a design and print it with its checks.

Usage::

    vdva design [CONFIG] [--method paper|place|optimal] [--format toml|json] [-o DIR]

The design is resolved as by every other command (:func:`vdva_design.tuning.resolve.resolve`):
the method comes from ``--method``, else the config's ``[tuning] method``, else
``paper``; bounds and place requests from the config's ``[tuning]`` table (see
:func:`vdva_design.tuning.options.tuning_options`). TOML output is a valid CONFIG for every
other command (with the fingerprint and the checks as comments); JSON output follows
:func:`vdva_design.analysis.check_json.design_json` plus ``fingerprint`` (see
:mod:`vdva_design.report.design_files`). Exit 0 when every check passes and the tuner met
every constraint (:func:`vdva_design.pipeline.verdicts.design_verdict`), 1 when one fails
(the design is still printed, marked as failing), 2 on bad input (nothing written). When the
CONFIG declares a rigid-body plant, the build's disturbed scenarios are flown on it and a
divergence fails the design, with its cause (:func:`vdva_design.pipeline.verdicts.declared_rigid_flights`).

Without ``--out`` the design is printed in ``--format``; ``--out DIR`` writes ``design.toml``
and ``design.json`` into DIR instead, the files of the build's ``design/`` folder, by their one
writer (:func:`vdva_design.report.design_files.write_design`). ``--out FILE`` ending in
``.toml`` or ``.json`` (the option's former meaning) still writes that one file in ``--format``,
with a deprecation note on stderr.
"""

from __future__ import annotations

from pathlib import Path

import click

from vdva_design.analysis.checks import check_design
from vdva_design.cli._common import (
    config_argument,
    default_out,
    fail_on_config_error,
    finish,
    load,
    out_option,
)
from vdva_design.design import ConfigError
from vdva_design.fileio import atomic_dir, atomic_write
from vdva_design.pipeline.verdicts import declared_rigid_flights, design_verdict, rigid_findings
from vdva_design.report.design_files import FORMATS, render_design, write_design

__all__ = ["command"]


@click.command(name="design")
@config_argument
@click.option("--method", "method", default=None, metavar="paper|place|optimal",
              help="Tuning method (default: the config's [tuning] method, else paper).")
@click.option("--format", "fmt", default="toml", metavar="toml|json", show_default=True,
              help="Format printed on standard output.")
@out_option("Write design.toml and design.json into this folder instead of printing "
            f"(the build's design/; e.g. {default_out('design')}).", file_okay=True)
@fail_on_config_error
def command(config, method, fmt, out):
    """Select β0, β1 and the absorbers of every axis and check the design.

    Prints the design in --format (TOML: a valid CONFIG), or with --out DIR writes
    design.toml and design.json into DIR. Exit 0 when every check holds, 1 when one
    fails (the design is still written, marked as failing), 2 on bad input.
    """
    if fmt not in FORMATS:
        raise ConfigError("--format", f"unknown format {fmt!r}; allowed: {', '.join(FORMATS)}")
    resolved = load(config, method=method)
    check = check_design(resolved.design)
    verdict = design_verdict(resolved, check)
    rigid, scenarios = declared_rigid_flights(resolved)     # a declared rigid body is flown, not assumed
    if rigid is not None:
        verdict = rigid_findings(verdict, rigid, scenarios)
    text = render_design(resolved, check, fmt, verdict)
    for axis, t in resolved.tuning.axes.items():
        if t.reachable is False:        # place: say so when the request was not reachable
            click.echo(f"note: {axis}: {t.note}", err=True)
    if out is None:
        click.echo(text, nl=False)
    elif Path(out).suffix.lstrip(".") in FORMATS:      # the former --out FILE: kept, deprecated
        atomic_write(out, text)
        click.echo(f"note: wrote {out}; --out FILE is deprecated: --out DIR writes DIR/design.toml "
                   "and DIR/design.json", err=True)
    else:
        with atomic_dir(out) as stage:
            write_design(resolved, check, stage, verdict=verdict)
        click.echo(f"wrote {out}: design.toml, design.json (design fingerprint {resolved.fingerprint})",
                   err=True)
    finish(verdict, prefix="verdict: ")
