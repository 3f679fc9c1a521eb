"""The ``vdva`` command: a thin layer that parses, calls the library and writes files.

Exit codes, for every subcommand: 0 every proof/check holds, 1 one fails (the
output is still written, marked as failing), 2 bad input (nothing written).

Each subcommand lives in its own module ``vdva_design.cli.<name>`` exposing a
click command called ``command``; they are imported only when invoked.
"""

from __future__ import annotations

import importlib
import importlib.util

import click

__all__ = ["main"]

#: name → (module, one-line help); modules are imported lazily.
_COMMANDS = {
    "derive": ("vdva_design.cli.derive", "Prove Eq. 17, Hurwitz, Lyapunov and rejection; write Markdown."),
    "design": ("vdva_design.cli.design", "Select gains and absorbers (paper/place/optimal) and check them."),
    "simulate": ("vdva_design.cli.simulate", "Simulate the nonlinear closed loop on a scenario."),
    "codegen": ("vdva_design.cli.codegen", "Generate the embedded C controller with CasADi."),
    "report": ("vdva_design.cli.report", "Write the Markdown stability report."),
    "robust": ("vdva_design.cli.robust", "Monte Carlo robustness: bounded fraction, RMS, attenuation."),
    "compare": ("vdva_design.cli.compare", "Compare with PID, PID + notch, PR, ADRC and DOB (linear)."),
    "build": ("vdva_design.cli.build", "Derive, design, codegen, simulate and report into one folder."),
    "identify": ("vdva_design.cli.identify", "Disturbances of a PX4 flight log; a CONFIG for them."),
    "init": ("vdva_design.cli.init", "Write a commented starter CONFIG: every key, the paper's values."),
}


class _LazyGroup(click.Group):
    def list_commands(self, ctx):
        return [n for n, (mod, _) in _COMMANDS.items() if importlib.util.find_spec(mod)]

    def get_command(self, ctx, name):
        if name not in _COMMANDS or not importlib.util.find_spec(_COMMANDS[name][0]):
            return None
        return importlib.import_module(_COMMANDS[name][0]).command

    def format_commands(self, ctx, formatter):
        rows = [(n, _COMMANDS[n][1]) for n in self.list_commands(ctx)]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="vdva")
def main():
    """vdva: quadrotor motion control with virtual dynamic vibration absorbers.

    Every command runs on the paper's design (Beltran-Carbajal et al. 2022) when
    no CONFIG is given. CONFIG is a TOML file or a preset name (paper, paper-2).
    Exit codes: 0 all proofs/checks hold, 1 some fail, 2 bad input.
    """
