"""Helpers shared by the subcommands: CONFIG argument, error handling, atomic output."""

from __future__ import annotations

import functools

import click

from vdva_design.design import ConfigError
from vdva_design.tuning.resolve import ResolvedDesign, resolve

__all__ = ["config_argument", "fail_on_config_error", "finish", "load"]

config_argument = click.argument("config", required=False, metavar="[CONFIG]")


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
