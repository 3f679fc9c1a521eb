"""Code size, stack use and instructions per step of the generated C, beside a hand-written baseline.

Run: ``python benchmarks/bench_codegen.py``. Needs gcc, valgrind, arm-none-eabi-gcc
(with newlib); qemu-system-arm for the emulated count. Prints one table; every figure is
measured here, on this machine, by
:func:`vdva_design.codegen.code_metrics.measure`:

* code size: ``arm-none-eabi-size`` of the object, Cortex-M4F, float,
  ``-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os``; and the flash of a
  minimal firmware (init + step, newlib nano/nosys, ``--gc-sections``), libm included;
* stack: ``-fstack-usage`` of the step function and of every function in its object
  (their sum bounds any call chain inside the object; libm not included);
* instructions: valgrind callgrind, instructions executed per call of the step on the
  host (x86-64, gcc -O2, double), with and without libm, averaged over 1000 near-hover steps.

The hand-written step (``benchmarks/hand_step.c``) is a **deliberate baseline of the
reference's structure**, not the anchor: the same discrete step
(:func:`vdva_design.model.discrete_controller.discrete_step` and the rotor forces) typed by hand in
this repository against the generated ``vdva.h`` types, for the paper's design layout,
and first checked against the CasADi reference step. Its ratio says what the generator
costs over hand-typing the same computation; it is not independent of vdva (it shares
the step's structure, the header and the parameter layout). The independent anchor is
``$VDVA_ANCHOR_DIR`` (a controller step written outside the project, with its own
measurement scripts and headline figures); when
it is there, :func:`anchor_figures` measures it in the same run, with its own driver and
inputs, and the last table puts the generated step beside it with the targets set for it.
Since the generated step does its guards in plain C (``codegen/c_step.py``) and no longer
selects every input as the reference does, the hand step, which types that reference by
hand, is the slower of the two.

Measured in one run (2 shared cores, load 3.5–3.7, gcc 12.2, arm-none-eabi-gcc 12.2, glibc
2.36, QEMU 7.2), one column per build (:data:`vdva_design.codegen.build_costs.BUILDS`); the
anchor is a wrench-only step with its numbers compiled in, so the like-for-like column is the
last one; the targets: like-for-like ≤ the anchor on all four, the default ≤ 1.2 × its
instructions:

=================================================  =======  ===========  ============  ======
                                                   default  specialised  spec. wrench  anchor
=================================================  =======  ===========  ============  ======
host instructions per step, double (libm incl.)        865          684           630     604
host instructions per step, float (libm incl.)         783          597           544     513
Cortex-M4F .text of the step, bytes (float, -Os)     2,368        2,120         1,864   1,660
stack frame of the step, bytes                         104          112           112      88
emulated Cortex-M4F instructions per step              890          677           611       —
  µs per step at 168 MHz (1 cycle an instruction)     5.30         4.03          3.63       —
CasADi operations the step runs                        401          347           307       —
=================================================  =======  ===========  ============  ======

So the targets are missed: like-for-like by 26 / 31 instructions, 204 B and 24 B; the default
by 140 / 168 instructions. The anchor's figures are on its own trajectory (traj); on the same
inputs as the generated step (the near-hover loop of the host driver run through the anchor's
step, the last line the benchmark prints) the anchor costs 542 / 480, so like for like on the
same inputs the generated step is 88 / 64 instructions over it: the near-hover inputs make the
libm calls cheaper for both (cos, atan near 0), they do not favour the generated step. Before
the law was rearranged (:mod:`vdva_design.codegen.law_order`: libm calls first, the call-free
next state next, the status conditions ORed as integers) the figures were 941 / 748 / 690
(double), 857 / 671 / 608 (float), 2,652 / 2,270 / 2,022 B and 208 / 184 / 184 B; the emulated
default step 948; the reset of a non-finite state by ``<prefix>_init`` instead of a struct copy
in the step took 10–28 B and 8 B of stack off each build on the Cortex-M4F. The anchor's own
explicit-input-check build (a quiet pre-check of its 24 inputs, the nearest to the generated
step's guards, which test the measurement, the setpoint and the state before the law) costs
710–714 / 616–620 by its README. Where the rest is, measured by editing the generated C of the
like-for-like build: without its guards (three finiteness sums over 40 reals, ~55
instructions: 40 adds, the rest tests) it would be 575 / 488 instructions, 1,692 B, 104 B;
without the status conditions of bits 3 and 4 (tilt references and measured tilt beyond the
limit, each a max of two fabs) 603 / 536, 1,740 B. The anchor's scheme (one sum over the
results after the law, the next state in a buffer copied on success) needs 30 terms here (the
16 next-state entries and the 14 velocities and accelerations that reach them only through
atan or a clamp) and the copy: a hand-written trial of it measured 650 / 641, worse. Moving
any condition before or after the libm calls moves the counts by −8 to +65, not consistently
across the builds.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from vdva_design.codegen.build_costs import BUILDS, build_costs, microseconds
from vdva_design.codegen.code_metrics import (
    ARM_CFLAGS,
    callgrind_total,
    libm_symbols,
    measure,
    undefined_symbols,
)
from vdva_design.codegen.ctypes_step import STRICT_CFLAGS, CompiledStep
from vdva_design.codegen.firmware import run_pil, write_firmware
from vdva_design.codegen.generate import generate, write_code
from vdva_design.design import AXES, paper_design
from vdva_design.sim.pil_recording import record_pil_vectors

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


#: The hand-written anchor step's folder: ``$VDVA_ANCHOR_DIR``, else the sibling checkout's.
ANCHOR = Path(os.environ.get("VDVA_ANCHOR_DIR", HERE.parent.parent / "shared" / "anchors" / "cstep"))
_CALLS = 100_000
#: The anchor's step on the generated step's near-hover inputs: the loop of
#: :mod:`vdva_design.codegen.code_metrics`' driver (x, φ and ż as there, zero setpoint), the
#: anchor's own types and step, counted the same way (callgrind on the step, total / steps).
_ANCHOR_NEAR_HOVER = """\
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "vdva_step.h"
#ifdef USE_FLOAT
#define R float
#define SFX(x) x##_f
#else
#define R double
#define SFX(x) x##_d
#endif
int main(int argc, char **argv) {
  SFX(vdva_state) s; SFX(vdva_meas) m; SFX(vdva_ref) r; SFX(vdva_out) o;
  long n = argc > 1 ? atol(argv[1]) : 1, k;
  unsigned acc = 0;
  double sum = 0;
  SFX(vdva_reset)(&s);
  memset(&m, 0, sizeof m);
  memset(&r, 0, sizeof r);
  for (k = 0; k < n; ++k) {
    m.q[0] = (R)(1e-4 * (double)(k % 7));
    m.q[3] = (R)(1e-5 * (double)(k % 5));
    m.qd[2] = (R)(-1e-4 * (double)(k % 3));
    acc |= SFX(vdva_step)(&s, &m, &r, &o);
    sum += (double)o.u;
  }
  printf("%u %.17g\\n", acc, sum);
  return 0;
}
"""


def anchor_figures(tmp: Path) -> dict | None:
    """The anchor's figures measured here with its own driver (``bench/bench.c``, its ``traj``
    inputs, ``(step − empty) / calls``) and the same Cortex-M4F flags as the generated step;
    None when the anchor's folder (:data:`ANCHOR`) is absent. Its files are compiled where they are."""
    if not (ANCHOR / "vdva_step_d.c").is_file():
        return None
    cc = ["gcc", "-std=c99", "-O2", f"-I{ANCHOR}"]
    objs = []
    for name in ("vdva_step_d.c", "vdva_step_f.c", "bench/empty_step.c"):
        obj = tmp / (Path(name).stem + ".o")
        subprocess.run([*cc, "-c", str(ANCHOR / name), "-o", str(obj)], check=True)
        objs.append(str(obj))
    figures = {}
    for prec, define in (("double", []), ("float", ["-DUSE_FLOAT"])):
        exe = tmp / f"anchor_{prec}"
        subprocess.run([*cc, *define, str(ANCHOR / "bench" / "bench.c"), *objs, "-lm", "-o",
                        str(exe)], check=True)
        env = {"LD_BIND_NOW": "1", "PATH": os.environ["PATH"]}
        step = callgrind_total(exe, "step", "traj", _CALLS, "count", collect="run", env=env)
        empty = callgrind_total(exe, "empty", "traj", _CALLS, "count", collect="run", env=env)
        figures[f"host_instructions_{prec}"] = (step - empty) / _CALLS
        near = tmp / f"anchor_near_hover_{prec}"
        (tmp / "anchor_near_hover.c").write_text(_ANCHOR_NEAR_HOVER)
        subprocess.run([*cc, *define, str(tmp / "anchor_near_hover.c"), *objs[:2], "-lm", "-o",
                        str(near)], check=True)
        steps = 1000
        total = callgrind_total(near, steps, collect=f"vdva_step_{prec[0]}", env=env)
        figures[f"near_hover_{prec}"] = total / steps
    obj = tmp / "anchor_arm.o"
    subprocess.run(["arm-none-eabi-gcc", "-std=c99", *ARM_CFLAGS, "-fstack-usage", f"-I{ANCHOR}",
                    "-c", str(ANCHOR / "vdva_step_f.c"), "-o", str(obj)], check=True, cwd=tmp)
    size = subprocess.run(["arm-none-eabi-size", str(obj)], check=True, capture_output=True,
                          text=True).stdout.splitlines()[1].split()
    figures["arm_text"] = int(size[0])
    frames = {line.split("\t")[0].rsplit(":", 1)[1]: int(line.split("\t")[1])
                  for line in obj.with_suffix(".su").read_text().splitlines()}
    figures["arm_stack_step"] = frames.get("vdva_step_f")
    return figures


def _emulated(folder: Path, code) -> float | None:
    """Instructions per step of the float step on QEMU's Cortex-M4F (``-icount``), fed the
    recorded flight of :func:`vdva_design.sim.pil_recording.record_pil_vectors`; None
    without qemu-system-arm."""
    if shutil.which("qemu-system-arm") is None:
        return None
    vectors = record_pil_vectors()
    write_firmware(folder, code, vectors)
    return run_pil(folder, vectors).instructions_per_step


def _verdict(value: float | None, bound: float) -> str:
    if value is None:
        return "—"
    return "met" if value <= bound else f"MISSED by {value - bound:,.0f}"


def _anchor_table(costs, anchor: dict) -> None:
    """The builds beside the anchor, with the targets: like-for-like ≤ the anchor on all four
    figures, the default ≤ 1.2 × the anchor's instructions."""
    default, lean = costs[0], costs[-1]
    heads = ["default", "specialised", "spec. wrench"]
    print(f"{'':52s} " + " ".join(f"{h:>12s}" for h in heads) + f" {'anchor':>8s}  targets")
    side = [("host instructions per step, double (libm included)", "host_double",
             anchor["host_instructions_double"], True),
            ("host instructions per step, float (libm included)", "host_float",
             anchor["host_instructions_float"], True),
            ("Cortex-M4F .text of the step, bytes (float, -Os)", "arm_text_step", anchor["arm_text"], False),
            ("stack frame of the step, bytes", "arm_stack_step", anchor["arm_stack_step"], False)]
    for label, key, a, instructions in side:
        values = [getattr(c, key) for c in costs]
        target = f"like-for-like ≤ {a:,.0f}: {_verdict(getattr(lean, key), a)}"
        if instructions:
            target += f"; default ≤ 1.2 × = {1.2 * a:,.0f}: {_verdict(getattr(default, key), 1.2 * a)}"
        print(f"{label:52s} " + " ".join(f"{v:12,.0f}" for v in values) + f" {a:8,.0f}  {target}")
    print(f"{'CasADi operations the step runs':52s} " + " ".join(f"{c.operations:12d}" for c in costs))


def _emulated_table(costs) -> None:
    """Every build's float step under QEMU -icount, with µs at 168 MHz (the cycle model stated)."""
    if all(c.emulated is None for c in costs):
        print("no emulated figures (qemu-system-arm or arm-none-eabi-gcc missing)")
        return
    print(f"{'emulated Cortex-M4F instructions per step (float, -O2)':52s} "
          + " ".join(f"{c.emulated:12,.0f}" for c in costs))
    print(f"{'  µs per step at 168 MHz, 1 cycle per instruction':52s} "
          + " ".join(f"{microseconds(c.emulated):12.2f}" for c in costs))
    print("  (QEMU mps2-an386, -icount shift=0, newlib's libm, the host driver's near-hover inputs; "
          "cycle model: one cycle an instruction, a lower bound: loads 2, taken branches 2-4, "
          "VDIV 14 cycles and flash wait states are not modelled)")


def _estimated(design, axes):
    """``design`` with the absorbers of ``axes`` estimated over Ω ± 30 % (constant m_a)."""
    return design.with_axes({a: replace(design.axes[a], absorbers=tuple(
        replace(ab, source="estimate", omega_min=0.7 * ab.omega, omega_max=1.3 * ab.omega)
        for ab in design.axes[a].absorbers)) if a in axes else design.axes[a] for a in AXES})


def _estimated_table() -> None:
    """What an estimated absorber adds to the like-for-like build (specialised, wrench only):
    host instructions per step with z's absorber estimated and with all six, beside the fixed
    absorbers' step, and the math-library symbols of each object (target: ≤ 250 instructions
    per estimated absorber, no libm call beyond the fixed step's)."""
    lean = (BUILDS[-1],)
    rows = [("fixed absorbers", paper_design(), 0), ("z estimated", _estimated(paper_design(), ("z",)), 1),
            ("all six estimated", _estimated(paper_design(), AXES), 6)]
    costs = [(name, build_costs(d, lean, emulate=False)[0], n) for name, d, n in rows]
    base = costs[0][1]
    print("estimated absorbers, like-for-like build (host instructions per step, double / float):")
    for name, c, n in costs:
        extra = ""
        if n:
            each = [(c.host_double - base.host_double) / n, (c.host_float - base.host_float) / n]
            extra = (f"; per estimated absorber {each[0]:,.0f} / {each[1]:,.0f} "
                     f"(target ≤ 250: {_verdict(max(each), 250)})")
        print(f"  {name:18s} {c.host_double:7,.0f} / {c.host_float:7,.0f}{extra}")
    with tempfile.TemporaryDirectory() as tmp_name:
        for name, d, _n in rows[::2]:
            folder = Path(tmp_name) / name
            write_code(generate(d, precision="double", rotors=False, specialise=True, check=False), folder)
            syms = libm_symbols(undefined_symbols(folder / "vdva.c", include=folder))
            print(f"  libm symbols of the {name} object (host, -O2): {', '.join(sorted(syms))}")


def main() -> int:
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        print(f"missing tools: {', '.join(missing)}", file=sys.stderr)
        return 2
    load = os.getloadavg()
    print(f"machine load (1, 5, 15 min) at the start: {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}")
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
        anchor = anchor_figures(tmp)
        emulated = _emulated(tmp / "float", code_f)
        costs = build_costs(paper_design())
    print("vdva controller step: CasADi-generated vs hand-written C (paper's design)")
    print("hand = a deliberate baseline of the same structure (benchmarks/hand_step.c), "
          "not the anchor; the independent anchor is the hand-written step in $VDVA_ANCHOR_DIR")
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
    if emulated is not None:
        print(f"emulated Cortex-M4F (QEMU mps2-an386, -icount, float, -O2, newlib libm): "
              f"{emulated:.0f} instructions per step over 10,000 recorded steps")
    print()
    print("one column per build: " + "; ".join(f"{c.build.name} ({c.build.options})" for c in costs))
    _emulated_table(costs)
    _estimated_table()
    if anchor is None:
        print(f"anchor not found at {ANCHOR}: no comparison with it")
        return 0
    print(f"beside the anchor ({ANCHOR}, measured now with its own driver and traj inputs;\n"
          "the generated steps with the near-hover driver of code_metrics; the anchor is a "
          "wrench-only step with its numbers compiled in, so the like-for-like build is "
          "'spec. wrench' (--specialise --no-rotor-forces))")
    _anchor_table(costs, anchor)
    lean = costs[-1]
    print(f"like for like on the same inputs (the generated steps' near-hover driver loop through "
          f"the anchor's step): anchor {anchor['near_hover_double']:,.0f} / "
          f"{anchor['near_hover_float']:,.0f} host instructions (double / float), "
          f"spec. wrench {lean.host_double:,.0f} / {lean.host_float:,.0f}")
    load = os.getloadavg()
    print(f"machine load (1, 5, 15 min) at the end: {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} "
          f"on {os.cpu_count()} cores (instruction counts do not depend on it)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
