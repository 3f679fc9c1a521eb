"""Code size, stack use and instructions per step of the generated C, beside a hand-written baseline.

Run: ``python benchmarks/bench_codegen.py``. Needs gcc, valgrind, arm-none-eabi-gcc
(with newlib). Prints one table; every figure is measured here, on this machine, by
:func:`vdva_design.codegen.code_metrics.measure`:

* code size: ``arm-none-eabi-size`` of the object, Cortex-M4F, float,
  ``-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os``; and the flash of a
  minimal firmware (init + step, newlib nano/nosys, ``--gc-sections``), libm included;
* stack: ``-fstack-usage`` of the step function and of every function in its object
  (their sum bounds any call chain inside the object; libm not included);
* instructions: valgrind callgrind, instructions executed per call of the step on the
  host (x86-64, gcc -O2, double), with and without libm, averaged over 1000 near-hover steps.

The hand-written step (``benchmarks/hand_step.c``) is a **deliberate baseline of the
same structure**, not the anchor: the same discrete step
(:func:`vdva_design.model.discrete_controller.discrete_step` and the rotor forces) typed by hand in
this repository against the generated ``vdva.h`` types, for the paper's design layout,
and first checked against the CasADi reference step. Its ratio says what the generator
costs over hand-typing the same computation; it is not independent of vdva (it shares
the step's structure, the header and the parameter layout). The independent anchor is
``../shared/anchors/cstep/`` (a controller step written outside the project, with its
own measurement scripts and headline figures; see ``../shared/anchors/README.md``).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from vdva_design.codegen.code_metrics import measure
from vdva_design.codegen.ctypes_step import STRICT_CFLAGS, CompiledStep
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import paper_design

HERE = Path(__file__).resolve().parent
TOOLS = ("gcc", "valgrind", "callgrind_annotate", "arm-none-eabi-gcc", "arm-none-eabi-size")


def _equivalence(folder: Path, code, tmp: Path) -> tuple[float, int]:
    """Max relative error |hand − ref| / max(1, |ref|) and status mismatches, 20,000 inputs."""
    sys.path.insert(0, str(HERE.parent / "tests"))
    from codegen_support import envelope_inputs, reference, rel_err

    lib = tmp / "libboth.so"
    subprocess.run(["gcc", *STRICT_CFLAGS.split(), "-O2", "-fPIC", "-shared", f"-I{folder}",
                    str(folder / "vdva.c"), str(HERE / "hand_step.c"), "-lm", "-o", str(lib)],
                   check=True, capture_output=True, text=True)
    hand = CompiledStep(lib, code.interface, symbol="hand_step")
    Y, R, XI = envelope_inputs(np.random.default_rng(1), 20_000, len(code.interface.state_names))
    got = hand.run_batch(Y, R, XI)
    ref = reference(code.function, Y, R, XI, hand.default_params)
    err = max(rel_err(got[i], ref[i]) for i in (0, 1, 3))
    return err, int(np.count_nonzero(got[2] != ref[2]))


def main() -> int:
    missing = [t for t in TOOLS if shutil.which(t) is None]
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
        gen = measure(tmp / "double", arm_folder=tmp / "float",
                      sx_instructions=code_d.step_operations)
        hand = measure(tmp / "double", sources=[tmp / "double" / "vdva.c", HERE / "hand_step.c"],
                       function="hand_step", arm_folder=tmp / "float", arm_flags=("-DHAND_FLOAT",))
    print("vdva controller step: CasADi-generated vs hand-written C (paper's design)")
    print("hand = a deliberate baseline of the same structure (benchmarks/hand_step.c), "
          "not the anchor; the independent anchor is ../shared/anchors/cstep/")
    print(f"hand-written step vs CasADi reference: max rel. error {err:.2e}, "
          f"status mismatches {mism} / 20000")
    print(f"CasADi SX instructions of the step: {gen.sx_instructions}")
    rows = [
        ("Cortex-M4F object .text, bytes (float, -Os)", "arm_text", "d"),
        ("  of it the step (all but init, conversion)", "arm_text_step", "d"),
        ("Cortex-M4F object .data+.bss, bytes", "arm_data", "d"),
        ("Cortex-M4F firmware flash incl. libm, bytes", "arm_flash", "d"),
        ("stack of the step function, bytes (-fstack-usage)", "arm_stack_step", "d"),
        ("stack, all functions of the object, bytes", "arm_stack_all", "d"),
        ("host instructions per step (callgrind, -O2, double)", "host_instructions", ".0f"),
        ("  of which in the step itself (libm excluded)", "host_instructions_own", ".0f"),
    ]
    print(f"{'':52s} {'generated':>10s} {'hand':>10s} {'ratio':>7s}")
    for label, key, fmt in rows:
        g, h = getattr(gen, key), getattr(hand, key)
        ratio = f"{g / h:7.2f}" if h else f"{'-':>7s}"
        print(f"{label:52s} {g:10{fmt}} {h:10{fmt}} {ratio}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
