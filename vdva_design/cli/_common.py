"""Helpers shared by the subcommands: CONFIG argument, error handling, atomic output."""

from __future__ import annotations

import functools

import click

from ..config import ConfigError, resolve_design
from ..fileio import atomic_dir, atomic_write

__all__ = ["atomic_dir", "atomic_write", "config_argument", "fail_on_config_error", "load"]

config_argument = click.argument("config", required=False, metavar="[CONFIG]")


def load(config):
    """(design, raw TOML) for the CONFIG argument; :class:`ConfigError` on bad input."""
    return resolve_design(config)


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
