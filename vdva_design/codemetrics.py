"""Measure a generated controller folder: Cortex-M4F size and stack, host instructions per step.

Instruction counts come from valgrind's callgrind (counts, not seconds: the
same on a loaded machine). Every measurement needs its tool; a missing tool
gives ``None`` and a note, never an error.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["ARM_FLAGS", "CodeMetrics", "arm_size", "host_instructions", "measure"]

#: The Cortex-M4F build of the issue: single-precision FPU, hard-float ABI, size-optimised.
ARM_FLAGS = ("-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-mthumb", "-Os",
             "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-ffunction-sections",
             "-fdata-sections", "-fstack-usage")

_DRIVER = r"""
#include "{prefix}.h"
int main(void) {{
    static {prefix}_params params;
    static {prefix}_state state;
    {prefix}_measurement meas = {{0}};
    {prefix}_setpoint setp = {{0}};
    {prefix}_output out;
    unsigned int k, acc = 0u;
    {prefix}_init(&params, &state);
    for (k = 0u; k < {count}u; ++k) {{
        meas.x = ({prefix}_real)(0.001 * (double)k);
        meas.phi = ({prefix}_real)(0.0001 * (double)k);
        setp.z = ({prefix}_real)1.0;
        acc += (unsigned int){prefix}_step(&params, &state, &meas, &setp, &out);
    }}
    return (int)(acc & 1u);
}}
"""


@dataclass
class CodeMetrics:
    """Measurements of one generated folder.

    Attributes
    ----------
    arm : dict or None
        ``text``, ``data``, ``bss`` (bytes, ``arm-none-eabi-size`` of the object)
        and ``stack`` (bytes of ``<prefix>_step`` from ``-fstack-usage``).
    instructions : int or None
        Host instructions of one ``<prefix>_step`` call, callees included.
    notes : list of str
        What could not be measured, and why.
    """

    arm: dict | None = None
    instructions: int | None = None
    notes: list[str] = field(default_factory=list)


def _run(cmd, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=True, timeout=300)


def arm_size(folder: str | Path, prefix: str, *, compiler: str = "arm-none-eabi-gcc") -> dict | None:
    """Compile ``<prefix>.c`` for the Cortex-M4F; text/data/bss and step stack in bytes.

    Returns None when the cross compiler is not installed. Raises
    ``subprocess.CalledProcessError`` if it fails to compile (a warning is an error).
    """
    cc = shutil.which(compiler)
    size_tool = shutil.which(compiler.replace("gcc", "size"))
    if cc is None or size_tool is None:
        return None
    folder = Path(folder).resolve()
    with tempfile.TemporaryDirectory(prefix="vdva-arm-") as tmp:
        obj = Path(tmp) / f"{prefix}.o"
        _run([cc, *ARM_FLAGS, "-c", str(folder / f"{prefix}.c"), "-o", str(obj)], cwd=tmp)
        out = _run([size_tool, str(obj)], cwd=tmp).stdout.splitlines()
        text, data, bss = (int(v) for v in out[1].split()[:3])
        stack = None
        su = obj.with_suffix(".su")
        if su.exists():
            for line in su.read_text().splitlines():
                m = re.search(rf":{prefix}_step\t(\d+)\t", line)
                if m:
                    stack = int(m.group(1))
        return {"text": text, "data": data, "bss": bss, "stack": stack}


def host_instructions(folder: str | Path, prefix: str, *, count: int = 200) -> int | None:
    """Instructions of one ``<prefix>_step`` on the host (callgrind), or None without valgrind/cc.

    A small driver calls the step ``count`` times; callgrind counts only inside
    ``<prefix>_step`` (``--toggle-collect``) and the total is divided by ``count``.
    """
    cc = shutil.which("cc") or shutil.which("gcc")
    valgrind = shutil.which("valgrind")
    if cc is None or valgrind is None:
        return None
    folder = Path(folder).resolve()
    with tempfile.TemporaryDirectory(prefix="vdva-cg-") as tmp:
        driver = Path(tmp) / "driver.c"
        driver.write_text(_DRIVER.format(prefix=prefix, count=count))
        exe = Path(tmp) / "driver"
        _run([cc, "-std=c99", "-O2", f"-I{folder}", str(driver), str(folder / f"{prefix}.c"),
              "-lm", "-o", str(exe)], cwd=tmp)
        out_file = Path(tmp) / "callgrind.out"
        _run([valgrind, "--tool=callgrind", f"--callgrind-out-file={out_file}",
              f"--toggle-collect={prefix}_step", str(exe)], cwd=tmp)
        total = None
        for line in out_file.read_text().splitlines():
            if line.startswith("summary:") or line.startswith("totals:"):
                total = int(line.split()[1])
        return None if total is None else round(total / count)


def measure(folder: str | Path, prefix: str) -> CodeMetrics:
    """Every measurement that the installed tools allow (see :class:`CodeMetrics`)."""
    m = CodeMetrics()
    m.arm = arm_size(folder, prefix)
    if m.arm is None:
        m.notes.append("Cortex-M4F size not measured: arm-none-eabi-gcc is not installed")
    m.instructions = host_instructions(folder, prefix)
    if m.instructions is None:
        m.notes.append("host instructions not measured: valgrind or a C compiler is missing")
    return m
