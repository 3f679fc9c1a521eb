"""``vdva init``: a commented starter CONFIG for a vehicle the user names.

Usage::

    vdva init [NAME] [--mass KG] [--inertia JX JY JZ] [--rate HZ] ... [--method METHOD]
              [-o, --out DIR] [--force]

Every key of the CONFIG is written with its unit, range and meaning in a comment
(:func:`vdva_design.config_schema.starter.starter_config`); the options are the keys of
``[vehicle]`` and ``[controller]`` and ``[tuning] method``, generated from the schema, and
every value not given is the paper's (carried over to this vehicle's mass and inertia). The
file is checked as every command reads it before it is written, as ``NAME.toml`` in the
folder ``--out`` (default: here; ``-`` for standard output), never over an existing file
unless ``--force``. Exit 0 written, 2 bad input or an existing file (nothing written).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import click

from vdva_design.cli._common import fail_on_config_error, out_option
from vdva_design.config import design_from_dict
from vdva_design.config_schema.starter import init_options, starter_config
from vdva_design.design import ConfigError
from vdva_design.fileio import atomic_write

__all__ = ["command"]


def _option(key):
    """The click option of schema key ``key`` (``vehicle.arm_length`` → ``--arm-length``)."""
    flag = "--" + key.name.replace("_", "-")
    help_text = f"{key.meaning} [{', '.join(t for t in (key.unit, key.range_text()) if t)}]"
    if key.choices:
        return click.option(flag, _dest(key.path), type=click.Choice(key.choices), default=None,
                            help=help_text)
    n = int(key.type[-2]) if key.type.endswith("]") else 1
    return click.option(flag, _dest(key.path), type=int if key.type == "integer" else float,
                        nargs=n, default=None, metavar=" ".join([key.unit or "VALUE"] * n),
                        help=help_text)


def _dest(path: str) -> str:
    """A key's path as a Python name (``vehicle.mass`` → ``vehicle__mass``)."""
    return path.replace(".", "__")


def _with_options(func):
    for key in reversed(init_options()):
        func = _option(key)(func)
    return func


@click.command(name="init")
@click.argument("name", required=False, default="my-quad")
@_with_options
@out_option("Folder to write NAME.toml into (- for standard output).", ".")
@click.option("--force", is_flag=True, help="Overwrite NAME.toml if it exists.")
@fail_on_config_error
def command(name, out, force, **values):
    """Write a commented starter CONFIG: every key with its unit and meaning, the paper's values
    where none is given."""
    given = {path.replace("__", "."): v for path, v in values.items() if v is not None}
    text = starter_config(name, {path: list(v) if isinstance(v, tuple) else v
                                 for path, v in given.items()})
    design_from_dict(tomllib.loads(text))          # what every command will read: valid, or exit 2
    if out == "-":
        click.echo(text, nl=False)
        return
    path = Path(out, f"{name}.toml")
    if path.is_dir():
        raise ConfigError("--out", f"{str(path)!r} is a folder; give another NAME")
    if path.exists() and not force:
        raise ConfigError("--out", f"{str(path)!r} exists; give --force to overwrite it")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, text)
    click.echo(f"wrote {path}: check it with `vdva design {path}`", err=True)
