"""Helpers shared by the subcommands: CONFIG argument, ``-o, --out DIR``, error handling.

The output convention of every command that writes: ``-o, --out DIR`` is always a folder,
and by default the command's folder of ``vdva build``'s layout inside :data:`OUT_ROOT`
(:data:`vdva_design.fileio.LAYOUT`), so the commands run one by one with their defaults leave what the build
leaves:

>>> default_out("derive"), default_out("report"), default_out("simulate", "paper-1")
('vdva-out/derivations', 'vdva-out/reports', 'vdva-out/simulations/paper-1')
"""

from __future__ import annotations

import functools
from pathlib import PurePosixPath

import click

from vdva_design.design import ConfigError
from vdva_design.fileio import LAYOUT
from vdva_design.tuning.resolve import ResolvedDesign, resolve

__all__ = ["OUT_ROOT", "config_argument", "default_out", "fail_on_config_error", "finish",
           "load", "out_option"]

config_argument = click.argument("config", required=False, metavar="[CONFIG]")

#: The folder every command writes under by default: ``vdva build``'s ``--out``.
OUT_ROOT = "vdva-out"


def default_out(command: str, *parts: str) -> str:
    """The default ``--out`` of ``command`` (a key of :data:`LAYOUT`): ``vdva-out/<folder>``,
    then ``parts`` (``simulate``: the scenario's name)."""
    return str(PurePosixPath(OUT_ROOT, LAYOUT[command], *parts))


def out_option(help: str, default: str | None = None, *, file_okay: bool = False):
    """The ``-o, --out DIR`` option of every command that writes: a folder (created; the files
    written in it are replaced, others are left alone).

    Parameters
    ----------
    help : str
        What the command writes there, and its default when that is not ``default``.
    default : str, optional
        The default folder (shown in ``--help``); None: the command computes it.
    file_okay : bool
        Let an existing file through (``vdva design``'s deprecated ``--out FILE.toml``).
    """
    return click.option("--out", "-o", "out", default=default, show_default=default is not None,
                        metavar="DIR", type=click.Path(file_okay=file_okay), help=help)


def load(config, *, method: str | None = None) -> ResolvedDesign:
    """The CONFIG argument resolved to its tuned design (:func:`vdva_design.tuning.resolve.resolve`).

    Every command calls this, so they all work on the same design. Raises
    :class:`ConfigError` on bad input.
    """
    return resolve(config, method=method)


def fail_on_config_error(func):
    """Turn :class:`ConfigError` into ``error: FIELD: message`` on stderr and exit 2."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except ConfigError as exc:
            click.echo(f"error: {exc}", err=True)
            raise SystemExit(2) from None

    return wrapper


def finish(verdict, prefix: str = "") -> None:
    """Print ``verdict`` (:class:`vdva_design.analysis.verdict.Verdict`) to stderr — the
    headline, then one ``FAIL``/``EXPECTED`` line per finding — and exit with its code.

    Every command ends here, so its console summary and exit code are the same object's.
    """
    click.echo(f"{prefix}{verdict.headline()}", err=True)
    for line in verdict.lines():
        click.echo(f"  {line}", err=True)
    raise SystemExit(verdict.exit_code)
