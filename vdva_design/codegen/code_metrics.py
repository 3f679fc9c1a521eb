"""Code metrics of a generated controller: Cortex-M4F size and stack, host instructions per step.

What a flight-software review asks of the C: how much flash (``arm-none-eabi-size``), how
much stack (``-fstack-usage``, every frame static), how many instructions one step executes
(valgrind callgrind). Used by ``benchmarks/bench_codegen.py`` and available to the report.
A missing tool leaves its figures ``None`` and is listed in ``missing``.

Examples
--------
>>> m = CodeMetrics(sx_instructions=1164)
>>> m.arm_text is None
True
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ARM_CFLAGS", "LIBM_NAMES", "CodeMetrics", "callgrind_total", "libm_symbols", "measure",
           "undefined_symbols"]

#: Cortex-M4F with its single-precision FPU, optimised for size.
ARM_CFLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-Os",
              "-ffunction-sections", "-fdata-sections")
_STRICT = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror")


@dataclass(frozen=True)
class CodeMetrics:
    """Size, stack and instruction figures of one step implementation.

    Attributes
    ----------
    sx_instructions : int
        Operations of the CasADi SX function (0 for a hand-written step).
    arm_text, arm_data : int or None
        ``.text`` and ``.data + .bss`` of the Cortex-M4F object, bytes.
    arm_flash : int or None
        Flash of a minimal firmware (init + step, newlib nano/nosys, --gc-sections),
        libm included, bytes.
    arm_text_step : int or None
        The part of ``arm_text`` that is the step (every function but init and the
        attitude conversion), bytes.
    arm_stack_step : int or None
        Stack frame of the step function (``-fstack-usage``), bytes.
    arm_stack_all : int or None
        Sum of the frames of every function of the object: bounds any call chain in it
        (libm excluded), bytes.
    host_instructions : float or None
        Instructions per step on the host (callgrind, gcc -O2), libm included.
    host_instructions_own : float or None
        The same, in the step's own source files only (libm excluded).
    missing : tuple of str
        Tools that were not found.
    """

    sx_instructions: int = 0
    arm_text: int | None = None
    arm_data: int | None = None
    arm_text_step: int | None = None
    arm_flash: int | None = None
    arm_stack_step: int | None = None
    arm_stack_all: int | None = None
    host_instructions: float | None = None
    host_instructions_own: float | None = None
    missing: tuple[str, ...] = ()


#: The C library's math functions (C99 <math.h>, double names; the float ones end in ``f``)
#: that :func:`libm_symbols` picks out of an object's undefined symbols.
LIBM_NAMES = frozenset({
    "acos", "asin", "atan", "atan2", "cos", "sin", "tan", "sincos", "cosh", "sinh", "tanh",
    "exp", "exp2", "expm1", "log", "log10", "log1p", "log2", "pow", "sqrt", "cbrt", "hypot",
    "ceil", "floor", "round", "trunc", "fmod", "remainder", "fmin", "fmax", "fabs", "lround"})


def undefined_symbols(source: str | Path, cflags=("-O2",), cc: str = "gcc", nm: str = "nm",
                      include: str | Path | None = None) -> set[str]:
    """The undefined symbols (``nm -u``) of ``source`` compiled alone with ``cc cflags -c``:
    the functions the object calls outside itself. ``include``: a folder for ``-I``."""
    with tempfile.TemporaryDirectory() as tmp:
        obj = Path(tmp, "obj.o")
        inc = [f"-I{include}"] if include is not None else []
        _run(cc, "-std=c99", *cflags, *inc, "-c", source, "-o", obj)
        return {line.split()[-1] for line in _run(nm, "-u", obj).stdout.splitlines() if line.strip()}


def libm_symbols(symbols) -> set[str]:
    """The math-library functions among ``symbols`` (:data:`LIBM_NAMES`, with or without the
    float suffix ``f``).

    >>> sorted(libm_symbols({"cosf", "memcpy", "sqrt", "expm1f"}))
    ['cosf', 'expm1f', 'sqrt']
    """
    return {s for s in symbols if s in LIBM_NAMES or (s.endswith("f") and s[:-1] in LIBM_NAMES)}


def _run(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], check=True, capture_output=True, text=True, **kw)


#: What the drivers below need of either build: a specialised step (``<P>_SPECIALISED``,
#: parameters compiled in) has no parameter struct; a step written elsewhere against the
#: same header keeps the default signature.
_SIGNATURE = """\
#if defined({P}_SPECIALISED) && {P}_SPECIALISED && defined({P}_NOMINAL_ROTOR_SPEED)
uint32_t {fn}({p}_state *, const {p}_measurement *, const {p}_setpoint *, {p}_real, {p}_output *);
#define PARAMS_DECL
#define INIT(s) {p}_init(s)
#define STEP(s, m, r, o) {fn}(s, m, r, ({p}_real){P}_NOMINAL_ROTOR_SPEED, o)
#elif defined({P}_SPECIALISED) && {P}_SPECIALISED
uint32_t {fn}({p}_state *, const {p}_measurement *, const {p}_setpoint *, {p}_output *);
#define PARAMS_DECL
#define INIT(s) {p}_init(s)
#define STEP(s, m, r, o) {fn}(s, m, r, o)
#elif defined({P}_NOMINAL_ROTOR_SPEED)     /* moving absorbers: the rotor speed argument */
uint32_t {fn}(const {p}_params *, {p}_state *, const {p}_measurement *, const {p}_setpoint *,
              {p}_real, {p}_output *);
#define PARAMS_DECL {p}_params p;
#define INIT(s) {p}_init(&p, s)
#define STEP(s, m, r, o) {fn}(&p, s, m, r, ({p}_real){P}_NOMINAL_ROTOR_SPEED, o)
#else
uint32_t {fn}(const {p}_params *, {p}_state *, const {p}_measurement *, const {p}_setpoint *,
              {p}_output *);
#define PARAMS_DECL {p}_params p;
#define INIT(s) {p}_init(&p, s)
#define STEP(s, m, r, o) {fn}(&p, s, m, r, o)
#endif
"""

_DRIVER = """\
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "{p}.h"
""" + _SIGNATURE + """\
int main(int argc, char **argv) {{
  PARAMS_DECL
  {p}_state s; {p}_measurement m; {p}_setpoint r; {p}_output o;
  long n = argc > 1 ? atol(argv[1]) : 1, k;
  uint32_t acc = 0;
  double sum = 0;
  INIT(&s);
  memset(&m, 0, sizeof m);
  memset(&r, 0, sizeof r);
  for (k = 0; k < n; ++k) {{      /* near-hover inputs: the nominal path */
    m.x = ({p}_real)(1e-4 * (double)(k % 7));
    m.phi = ({p}_real)(1e-5 * (double)(k % 5));
    m.dz = ({p}_real)(-1e-4 * (double)(k % 3));
    acc |= STEP(&s, &m, &r, &o);
    sum += (double)o.u;
  }}
  printf("%lu %.17g\\n", (unsigned long)acc, sum);
  return 0;
}}
"""


_FIRMWARE = """\
#include "{p}.h"
""" + _SIGNATURE + """\
int main(void) {{
  PARAMS_DECL
  {p}_state s; {p}_measurement m = {{0}}; {p}_setpoint r = {{0}}; {p}_output o;
  INIT(&s);
  return (int)STEP(&s, &m, &r, &o);
}}
"""


#: The object's functions that are not the step: init and the attitude conversion.
_NOT_STEP = ("_init", "_measurement_from_quaternion", "_measurement_set_attitude")


def _step_text(obj: Path, prefix: str) -> int:
    """Bytes of the object's code minus that of its non-step functions (:data:`_NOT_STEP`)
    and of the conversion's CasADi body (``casadi_f1``, when not inlined)."""
    sizes = {}
    for line in _run("arm-none-eabi-nm", "-S", obj).stdout.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tT":
            sizes[parts[3]] = int(parts[1], 16)
    other = [f"{prefix}{s}" for s in _NOT_STEP] + [f"{prefix}_cg_f1"]
    return sum(v for k, v in sizes.items() if k not in other)


def _arm(folder: Path, prefix: str, sources, fn: str, tmp: Path, extra_flags) -> dict:
    cc, size = "arm-none-eabi-gcc", "arm-none-eabi-size"
    objs, out = [], {}
    for src in sources:
        obj = tmp / f"arm-{Path(src).stem}.o"
        _run(cc, *_STRICT, *ARM_CFLAGS, *extra_flags, "-fstack-usage", f"-I{folder}", "-c", src,
             "-o", obj, cwd=tmp)
        objs.append(obj)
    main_obj = objs[-1]
    text, data, bss = (int(v) for v in _run(size, main_obj).stdout.splitlines()[1].split()[:3])
    frames = {}
    for line in main_obj.with_suffix(".su").read_text().splitlines():
        where, nbytes, _kind = line.split("\t")
        frames[where.rsplit(":", 1)[1]] = int(nbytes)
    out.update(arm_text=text, arm_data=data + bss, arm_stack_step=frames[fn],
               arm_stack_all=sum(frames.values()), arm_text_step=_step_text(main_obj, prefix))
    fw = tmp / "fw.c"
    fw.write_text(_FIRMWARE.format(p=prefix, P=prefix.upper(), fn=fn))
    elf = tmp / "fw.elf"
    _run(cc, *ARM_CFLAGS, "--specs=nano.specs", "--specs=nosys.specs", "-Wl,--gc-sections",
         f"-I{folder}", fw, *objs, "-lm", "-o", elf)
    text, data, _ = (int(v) for v in _run(size, elf).stdout.splitlines()[1].split()[:3])
    out["arm_flash"] = text + data
    return out


def callgrind_total(exe, *args, collect: str, out=None, env=None) -> int:
    """Instructions valgrind callgrind counts inside function ``collect`` (and its callees)
    over one run of ``exe args``; the profile is kept at ``out`` when given. ``env``: the
    run's environment (default: inherited)."""
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(out) if out is not None else Path(tmp, "callgrind.out")
        _run("valgrind", "--tool=callgrind", f"--callgrind-out-file={log}",
             f"--toggle-collect={collect}", exe, *args, env=env)
        return int(re.search(r"^(?:summary|totals):\s+(\d+)", log.read_text(), re.M).group(1))


def _host(folder: Path, prefix: str, sources, fn: str, tmp: Path, steps: int) -> dict:
    drv = tmp / "driver.c"
    drv.write_text(_DRIVER.format(p=prefix, P=prefix.upper(), fn=fn))
    exe = tmp / "driver"
    _run("gcc", *_STRICT, "-O2", "-g", f"-I{folder}", drv, *sources, "-lm", "-o", exe)
    log = tmp / "callgrind.out"
    # LD_BIND_NOW: libm's symbols bound at start, not on the first call (as the anchor measures)
    total = callgrind_total(exe, steps, collect=fn, out=log, env={**os.environ, "LD_BIND_NOW": "1"})
    annotated = _run("callgrind_annotate", "--inclusive=no", log).stdout
    stems = "|".join(re.escape(Path(s).name) for s in sources)
    own = sum(int(m.group(1).replace(",", "")) for m in
              re.finditer(rf"^\s*([\d,]+) \([^)]*\)\s+\S*(?:{stems}):", annotated, re.M))
    return {"host_instructions": total / steps, "host_instructions_own": own / steps}


def measure(folder: str | Path, prefix: str = "vdva", *, sources=None, function: str | None = None,
            arm_folder: str | Path | None = None, arm_flags=(), sx_instructions: int = 0,
            steps: int = 1000, arm: bool = True) -> CodeMetrics:
    """Measure the step of a generated folder (or another step with the same signature).

    Parameters
    ----------
    folder : path
        A generated folder (double precision is usual on the host).
    prefix : str
        Its prefix.
    sources : sequence of paths, optional
        C files to build (default ``<folder>/<prefix>.c``); the last one holds ``function``.
    function : str, optional
        The step function to measure (default ``<prefix>_step``).
    arm_folder : path, optional
        The folder whose header the Cortex-M4F build uses (a float generation is usual
        there); default ``folder``. ``sources`` inside ``folder`` are taken from it.
    arm_flags : sequence of str
        Extra flags of the Cortex-M4F compilation (``-Wdouble-promotion`` is always on).
    sx_instructions : int
        Reported as is (CasADi's ``n_instructions()`` of the functions the step runs,
        :attr:`~vdva_design.codegen.generate.GeneratedCode.step_operations`).
    steps : int
        Steps averaged over for the instruction count.
    arm : bool
        Also the Cortex-M4F figures (False: the host figures only).
    """
    folder = Path(folder)
    arm_folder = Path(arm_folder) if arm_folder is not None else folder
    sources = [Path(s) for s in sources] if sources is not None else [folder / f"{prefix}.c"]
    fn = function or f"{prefix}_step"
    missing = tuple(t for t in ("gcc", "valgrind", "callgrind_annotate", "arm-none-eabi-gcc",
                                "arm-none-eabi-size") if shutil.which(t) is None)
    figures: dict = {}
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        if not {"gcc", "valgrind", "callgrind_annotate"} & set(missing):
            figures.update(_host(folder, prefix, sources, fn, tmp, steps))
        if arm and not {"arm-none-eabi-gcc", "arm-none-eabi-size"} & set(missing):
            arm_sources = [arm_folder / s.name if s.parent == folder else s for s in sources]
            extra = ("-Wdouble-promotion", *arm_flags)
            figures.update(_arm(arm_folder, prefix, arm_sources, fn, tmp, extra))
    return CodeMetrics(sx_instructions=sx_instructions, missing=missing, **figures)
