"""Code size, stack use and instructions per step of the generated C, beside a hand-written C.

Run: ``python benchmarks/bench_codegen.py``. Needs gcc, valgrind, arm-none-eabi-gcc
(with newlib). Prints one table; every figure is measured here, on this machine:

* code size: ``arm-none-eabi-size`` of the object, Cortex-M4F, float,
  ``-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os``; and the flash of a
  minimal firmware (init + step, newlib nano/nosys, ``--gc-sections``), libm included;
* stack: ``-fstack-usage`` of the step function and of every function in its object
  (their sum bounds any call chain inside the object; libm not included);
* instructions: valgrind callgrind, instructions executed per call of the step on the
  host (x86-64, gcc -O2, double), libm calls included, averaged over 1000 near-hover steps.

The hand-written step (``benchmarks/hand_step.c``) implements the same step for the
paper's design layout; it is first checked against the CasADi reference step.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from vdva_design.codegen import generate, write_code
from vdva_design.config import paper_design
from vdva_design.cstep import STRICT_CFLAGS, CompiledStep

HERE = Path(__file__).resolve().parent
ARM = "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os -ffunction-sections -fdata-sections"
STEPS = 1000


def _run(*args, **kw):
    return subprocess.run([str(a) for a in args], check=True, capture_output=True, text=True, **kw)


def _equivalence(folder: Path, code, tmp: Path) -> tuple[float, int]:
    """Max relative error |hand − ref| / max(1, |ref|) and status mismatches, 20,000 inputs."""
    sys.path.insert(0, str(HERE.parent / "tests"))
    from codegen_support import envelope_inputs, reference, rel_err

    lib = tmp / "libboth.so"
    _run("gcc", *STRICT_CFLAGS.split(), "-O2", "-fPIC", "-shared", f"-I{folder}", folder / "vdva.c",
         HERE / "hand_step.c", "-lm", "-o", lib)
    hand = CompiledStep(lib, code.interface, symbol="hand_step")
    Y, R, XI = envelope_inputs(np.random.default_rng(1), 20_000, len(code.interface.state_names))
    got = hand.run_batch(Y, R, XI)
    ref = reference(code.function, Y, R, XI, hand.default_params)
    err = max(rel_err(got[i], ref[i]) for i in (0, 1, 3))
    return err, int(np.count_nonzero(got[2] != ref[2]))


def _callgrind(folder: Path, tmp: Path) -> dict:
    exe = tmp / "bench"
    _run("gcc", *STRICT_CFLAGS.split(), "-O2", "-g", f"-I{folder}", HERE / "bench_main.c",
         folder / "vdva.c", HERE / "hand_step.c", "-lm", "-o", exe)
    out = {}
    for impl, fn in (("gen", "vdva_step"), ("hand", "hand_step")):
        log = tmp / f"cg-{impl}.out"
        _run("valgrind", "--tool=callgrind", f"--callgrind-out-file={log}", f"--toggle-collect={fn}",
             exe, impl, STEPS)
        text = log.read_text()
        total = int(re.search(r"^(?:summary|totals):\s+(\d+)", text, re.M).group(1))
        annotated = _run("callgrind_annotate", "--inclusive=no", log).stdout
        own = sum(int(m.group(1).replace(",", "")) for m in
                  re.finditer(r"^\s*([\d,]+) \([^)]*\)\s+\S*(?:vdva|hand_step)\.c:", annotated, re.M))
        out[impl] = (total / STEPS, own / STEPS)
    return out


def _stack(su: Path, step: str) -> tuple[int, int]:
    frames = {}
    for line in su.read_text().splitlines():
        where, size, _kind = line.split("\t")
        frames[where.rsplit(":", 1)[1]] = int(size)
    return frames[step], sum(frames.values())


def _arm(folder: Path, tmp: Path) -> dict:
    cc, size = "arm-none-eabi-gcc", "arm-none-eabi-size"
    res = {}
    impls = (("gen", folder / "vdva.c", "vdva_step"), ("hand", HERE / "hand_step.c", "hand_step"))
    for impl, src, fn in impls:
        obj = tmp / f"{impl}.o"
        _run(cc, *STRICT_CFLAGS.split(), *ARM.split(), "-Wdouble-promotion", "-fstack-usage",
             "-DHAND_FLOAT", f"-I{folder}", "-c", src, "-o", obj, cwd=tmp)
        text, data, bss = (int(v) for v in _run(size, obj).stdout.splitlines()[1].split()[:3])
        frame, total = _stack(obj.with_suffix(".su"), fn)
        res[impl] = {"text": text, "data": data + bss, "frame": frame, "stack_sum": total}
    main = tmp / "fw.c"
    for impl, fn in (("gen", "vdva_step"), ("hand", "hand_step")):
        main.write_text('#include "vdva.h"\n'
                        "uint32_t hand_step(const vdva_params *, vdva_state *, const vdva_measurement *,"
                        " const vdva_setpoint *, vdva_output *);\n"
                        "int main(void) {\n  vdva_params p; vdva_state s; vdva_measurement m = {0};\n"
                        f"  vdva_setpoint r = {{0}}; vdva_output o;\n  vdva_init(&p, &s);\n"
                        f"  return (int){fn}(&p, &s, &m, &r, &o);\n}}\n")
        elf = tmp / f"fw-{impl}.elf"
        _run(cc, *ARM.split(), "--specs=nano.specs", "--specs=nosys.specs", "-Wl,--gc-sections",
             f"-I{folder}", main, tmp / "gen.o", *([tmp / "hand.o"] if impl == "hand" else []),
             "-lm", "-o", elf)
        text, data, _ = (int(v) for v in _run(size, elf).stdout.splitlines()[1].split()[:3])
        res[impl]["flash"] = text + data
    return res


def main() -> int:
    missing = [t for t in ("gcc", "valgrind", "callgrind_annotate", "arm-none-eabi-gcc")
               if shutil.which(t) is None]
    if missing:
        print(f"missing tools: {', '.join(missing)}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        code_d = generate(paper_design(), check=False)
        code_f = generate(paper_design(), check=False, precision="float")
        write_code(code_d, tmp / "double")
        write_code(code_f, tmp / "float")
        err, mism = _equivalence(tmp / "double", code_d, tmp)
        ir = _callgrind(tmp / "double", tmp)
        arm = _arm(tmp / "float", tmp)
    n_sx = code_d.function.n_instructions()
    print("vdva controller step: CasADi-generated vs hand-written C (paper's design)")
    print(f"hand-written step vs CasADi reference: max rel. error {err:.2e}, "
          f"status mismatches {mism} / 20000")
    print(f"CasADi SX instructions of the step: {n_sx}")
    rows = [
        ("Cortex-M4F object .text, bytes (float, -Os)", "text"),
        ("Cortex-M4F object .data+.bss, bytes", "data"),
        ("Cortex-M4F firmware flash incl. libm, bytes", "flash"),
        ("stack of the step function, bytes (-fstack-usage)", "frame"),
        ("stack, all functions of the object, bytes", "stack_sum"),
    ]
    print(f"{'':52s} {'generated':>10s} {'hand':>10s} {'ratio':>7s}")
    for label, key in rows:
        g, h = arm["gen"][key], arm["hand"][key]
        print(f"{label:52s} {g:10d} {h:10d} {g / h if h else float('nan'):7.2f}")
    for k, label in enumerate(("host instructions per step (callgrind, -O2, double)",
                               "  of which in the step itself (libm excluded)")):
        g, h = ir["gen"][k], ir["hand"][k]
        print(f"{label:52s} {g:10.0f} {h:10.0f} {g / h:7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
