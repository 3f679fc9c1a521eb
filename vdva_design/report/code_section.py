"""The report's section on the generated C: its files, its size and stack, and the cost of one
step in each build (runtime parameters, specialised, wrench only): host instructions, Cortex-M4F
size and stack, and the emulated Cortex-M4F instructions with the µs they take at 168 MHz
(:func:`vdva_design.codegen.build_costs.microseconds`, its cycle model stated in the text).

Host instruction counts are rounded to two significant figures by the build, so the text
does not change with the last digits of a machine's libm.
"""

from __future__ import annotations

from vdva_design.codegen.build_costs import CLOCK_HZ, microseconds
from vdva_design.report.inputs import CodeSummary

__all__ = ["code_section", "round2"]


def round2(x: float | None) -> int | None:
    """Two significant figures: libm variants differ in the last digits of a count.

    >>> round2(688.3), round2(1234.5), round2(None)
    (690, 1200, None)
    """
    if x is None:
        return None
    digits = len(str(round(x))) - 2
    return int(round(x, -digits)) if digits > 0 else round(x)


def _approx(x: float | None) -> str:
    return "—" if x is None else f"≈ {round2(x):,}"


def _num(x) -> str:
    return "—" if x is None else f"{x:,}"


def _builds_rows(code: CodeSummary) -> list[str]:
    """The cost of one step in each build, as rows of the metric table (the tool-measured ones
    start as the other tool-measured rows do, so a check of the report can tell them)."""
    b = code.builds
    names = " / ".join(f"`{c.build.options}`" for c in b)
    rows = [f"| CasADi operations per step, by build: {names} | "
            + " / ".join(str(c.operations) for c in b) + " |"]
    if all(c.host_double is not None and c.host_float is not None for c in b):
        rows.append(f"| host instructions per step, double / float, by build: {names} "
                    "(callgrind, -O2, libm included) | "
                    + "; ".join(f"{_approx(c.host_double)} / {_approx(c.host_float)}" for c in b) + " |")
    if all(c.arm_text_step is not None for c in b):
        rows.append(f"| Cortex-M4F .text of the step (float, -Os), by build: {names} | "
                    + " / ".join(f"{c.arm_text_step:,}" for c in b) + " bytes |")
    if all(c.arm_stack_step is not None for c in b):
        rows.append(f"| stack frame of the step, by build: {names} | "
                    + " / ".join(f"{c.arm_stack_step:,}" for c in b) + " bytes |")
    if all(getattr(c, "emulated", None) is not None for c in b):
        rows.append(f"| emulated Cortex-M4F instructions per step (QEMU `-icount`, float, -O2, "
                    f"newlib's libm), by build: {names} | "
                    + " / ".join(_approx(c.emulated) for c in b) + " |")
        rows.append(f"| µs per step at {CLOCK_HZ / 1e6:g} MHz (one cycle an instruction), by build: "
                    f"{names} | " + " / ".join(f"{microseconds(round2(c.emulated)):.1f}" for c in b)
                    + " µs |")
    return rows


_BUILDS_NOTE = ("Builds: the same law, tested against the same reference. `--specialise` compiles "
                "the design's numbers in, so the step loads and checks no parameter struct and the "
                "products of parameters are folded; `--no-rotor-forces` stops at the wrench (u, τ), "
                "the outputs of a hand-written step of the law.")
_CYCLE_NOTE = ("Emulated counts: QEMU's Cortex-M4F board mps2-an386 under `-icount shift=0`, fed "
               "the near-hover inputs of the host count. The time assumes one cycle an "
               "instruction, a lower bound on a Cortex-M4F: a load takes 2 cycles (1 when "
               "pipelined), a taken branch 2–4, a divide 14, and flash wait states at 168 MHz "
               "are not modelled.")


def code_section(code: CodeSummary | None) -> list[str]:
    """``## Generated code``: what was generated and what a step of it costs."""
    lines = ["## Generated code", ""]
    if code is None:
        return [*lines, "Not generated in this run."]
    where = f"[{code.link}]({code.link})" if code.link else "The generated C"
    forced = " — **generated with --force despite failing checks**" if code.forced else ""
    lines += [f"{where}: prefix `{code.prefix}`, `casadi_real` = `{code.precision}`, "
              f"{code.rate:g} Hz{forced}.", "",
              "| metric | value |", "|---|---|",
              f"| files | {', '.join(f'`{f}`' for f in code.files)} |",
              f"| CasADi operations per step | {code.operations} |"]
    if code.arm:
        lines += [f"| Cortex-M4F, float, -Os: object .text (of it the step) / .data+.bss | "
                  f"{code.arm['text']:,} ({code.arm['step']:,}) / {code.arm['data']:,} bytes |",
                  f"| Cortex-M4F firmware flash (init + step + libm) | {code.arm['flash']:,} bytes |",
                  f"| stack frame of `{code.prefix}_step` (-fstack-usage) | {code.arm['stack']:,} bytes |"]
    if code.instructions is not None:
        lines.append(f"| host instructions per step, {code.precision} (callgrind; with libm / own code) | "
                     f"≈ {code.instructions:,} / ≈ {code.instructions_own:,} |")
    if code.builds:
        lines += [*_builds_rows(code), "", _BUILDS_NOTE]
        if all(getattr(c, "emulated", None) is not None for c in code.builds):
            lines += ["", _CYCLE_NOTE]
    lines += [""] + [f"- {n}" for n in code.notes] if code.notes else []
    return lines
