"""The C backend of the closed loop: a loop driver, the system compiler, a content-hash cache.

The CasADi-generated step function (:func:`vdva_design.sim.loop_functions.step_function`)
is written to C together with a small hand-written driver, ``vdva_run``, that loops over
the step n times with one runtime parameter vector (the disturbances and the plant's
true parameters, so one library serves every run of a study) and a table of the
references at every step's stage times (computed once per time grid,
:func:`vdva_design.sim.loop_functions.reference_function`), checks every new state
(finite, |φ|, |θ| < π/2) and stops at the first bad one. (CasADi's own ``mapaccum``
would unroll the n calls into n copies in the generated C.) The file is compiled once
with the system C compiler into a shared library cached under
``${XDG_CACHE_HOME:-~/.cache}/vdva``, named by the SHA-256 of the C text, the compiler,
the flags and the CasADi version, and loaded with ctypes.

Examples
--------
>>> cache_dir().name
'vdva'
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

__all__ = ["CFLAGS", "TILT_CHECK", "c_source", "cache_dir", "compile_cached", "find_compiler",
           "load_driver", "load_reference_table"]


def cache_dir() -> Path:
    """The per-user cache folder of compiled loops: ``${XDG_CACHE_HOME:-~/.cache}/vdva``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "vdva"


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on PATH; None if none."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


#: Compiler flags of the cached library.
CFLAGS = ("-O2", "-fPIC", "-shared")

_DRIVER = r"""
/* ---- vdva loop driver (hand-written, around the CasADi-generated step) ---- */
#define VDVA_NX {nx}
#define VDVA_NA {na}
#define VDVA_NR {nr}
/* Run n steps from X[0..NX-1] with the runtime parameters p (the same for every step)
   and the references R (NR per step); state k+1 goes to X + (k+1)*NX. Returns 0 when every
   state is finite with |phi|, |theta| < pi/2, else k+1 for the first bad state k+1,
   or -(k+1) when the step function itself fails. */
CASADI_SYMBOL_EXPORT long long vdva_run(long long n, const casadi_real* t,
    const casadi_real* noise, const casadi_real* p, const casadi_real* R, casadi_real* X,
    casadi_real* U, casadi_real* A, casadi_real* S) {{
  const casadi_real* arg[{sz_arg}];
  casadi_real* res[{sz_res}];
  casadi_int iw[{sz_iw} + 1];
  casadi_real w[{sz_w} + 1];
  const casadi_real half_pi = 1.5707963267948966;
  long long k;
  int i;
  for (k = 0; k < n; ++k) {{
    casadi_real* xn = X + (k + 1) * VDVA_NX;
    arg[0] = X + k * VDVA_NX;
    arg[1] = t + k;
    arg[2] = noise ? noise + 6 * k : 0;
    arg[3] = p;
    arg[4] = R + VDVA_NR * k;
    res[0] = xn;
    res[1] = U + 4 * k;
    res[2] = A + VDVA_NA * k;
    res[3] = S + k;
    if (vdva_loop_step(arg, res, iw, w, 0)) return -(k + 1);
    for (i = 0; i < VDVA_NX; ++i)
      if (!(xn[i] - xn[i] == 0)) return k + 1;   /* NaN or Inf */
    if ({check}) return k + 1;
  }}
  return 0;
}}
"""


#: The driver's domain check on the new state ``xn`` of the ideal loop: |φ|, |θ| < π/2.
TILT_CHECK = "!(fabs(xn[3]) < half_pi) || !(fabs(xn[4]) < half_pi)"


_TABLE_DRIVER = r"""
/* ---- vdva reference table (hand-written, around the CasADi-generated references) ---- */
/* The references of n times t[k] (s): row k of R (NR entries) is vdva_references(t[k]).
   Returns 0, or -(k+1) when the function fails at t[k]. */
CASADI_SYMBOL_EXPORT long long vdva_reference_table(long long n, const casadi_real* t,
    casadi_real* R) {{
  const casadi_real* arg[{sz_arg}];
  casadi_real* res[{sz_res}];
  casadi_int iw[{sz_iw} + 1];
  casadi_real w[{sz_w} + 1];
  long long k;
  for (k = 0; k < n; ++k) {{
    arg[0] = t + k;
    res[0] = R + {nr} * k;
    if (vdva_references(arg, res, iw, w, 0)) return -(k + 1);
  }}
  return 0;
}}
"""


def c_source(step: ca.Function, check: str | None = None,
             references: ca.Function | None = None) -> str:
    """The C text of ``step`` (CasADi codegen) followed by the ``vdva_run`` driver.

    ``check``: a C condition on the new state ``xn`` that stops the run (true: out of the
    model's domain); default :data:`TILT_CHECK`. ``references``: the loop's reference function
    (:func:`~vdva_design.sim.loop_functions.reference_function`, named ``vdva_references``),
    generated beside the step with the ``vdva_reference_table`` driver
    (:func:`load_reference_table`).
    """
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator("vdva_loop.c", {"with_header": False, "casadi_real": "double",
                                              "casadi_int": "long long"})
        cg.add(step)
        if references is not None:
            cg.add(references)
        cg.generate(tmp + os.sep)
        text = Path(tmp, "vdva_loop.c").read_text()
    if "#include <math.h>" not in text:
        text = "#include <math.h>\n" + text
    text += _DRIVER.format(nx=step.size1_in(0), na=step.size1_out(2), nr=step.size1_in(4),
                           check=check or TILT_CHECK,
                           sz_arg=max(step.sz_arg(), 5), sz_res=max(step.sz_res(), 4),
                           sz_iw=step.sz_iw(), sz_w=step.sz_w())
    if references is not None:
        text += _TABLE_DRIVER.format(nr=references.size1_out(0), sz_arg=max(references.sz_arg(), 1),
                                     sz_res=max(references.sz_res(), 1), sz_iw=references.sz_iw(),
                                     sz_w=references.sz_w())
    return text


def compile_cached(source: str, compiler: str) -> tuple[Path, bool]:
    """Compile ``source`` to a shared library in the cache; (path, reused from the cache).

    Built in a private folder and moved in with an atomic rename, so concurrent
    runs never load a half-written library.
    """
    key = hashlib.sha256("\0".join([source, Path(compiler).name, *CFLAGS, ca.__version__])
                         .encode()).hexdigest()[:20]
    folder = cache_dir()
    lib = folder / f"loop-{key}.so"
    if lib.is_file():
        return lib, True
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
        src = Path(tmp, f"loop-{key}.c")
        src.write_text(source)
        out = Path(tmp, lib.name)
        proc = subprocess.run([compiler, *CFLAGS, "-o", str(out), str(src), "-lm"],
                              capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"compiling the closed loop with {compiler} failed:\n{proc.stderr}")
        os.replace(src, folder / src.name)    # kept beside the library, for inspection
        os.replace(out, lib)
    return lib, False


def load_driver(lib: Path):
    """``run(m, t, noise, p, r, x, out, aux, status)`` calling ``vdva_run`` of ``lib`` on NumPy arrays.

    Returns the grid index of the first bad state, or None.
    """
    dll = ctypes.CDLL(str(lib))
    fn = dll.vdva_run
    vp = ctypes.c_void_p
    fn.argtypes = [ctypes.c_longlong, vp, vp, vp, vp, vp, vp, vp, vp]
    fn.restype = ctypes.c_longlong

    def ptr(a):     # the address, without building numpy's ctypes helper (~0.1 ms a call)
        return None if a is None else a.__array_interface__["data"][0]

    def run(m, t, noise, p, r, x, out, aux, status):
        code = fn(m, ptr(t), ptr(noise), ptr(p), ptr(r), ptr(x), ptr(out), ptr(aux), ptr(status))
        if code < 0:
            raise RuntimeError(f"the compiled step failed at step {-code - 1}")
        return int(code) if code > 0 else None

    run.dll = dll    # keep the library loaded
    return run


def load_reference_table(lib: Path, nr: int):
    """``table(t) -> (t.size, nr)`` calling ``vdva_reference_table`` of ``lib``, or None when
    the library has no such driver (a step generated without its references)."""
    dll = ctypes.CDLL(str(lib))
    try:
        fn = dll.vdva_reference_table
    except AttributeError:
        return None
    fn.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p]
    fn.restype = ctypes.c_longlong

    def table(t):
        t = np.ascontiguousarray(t, dtype=float)
        out = np.empty((t.size, nr))
        code = fn(t.size, t.__array_interface__["data"][0], out.__array_interface__["data"][0])
        if code < 0:
            raise RuntimeError(f"the compiled references failed at t = {t[-code - 1]:g} s")
        return out

    table.dll = dll
    return table
