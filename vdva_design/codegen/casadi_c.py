"""CasADi's generated C, post-processed into the ``static`` functions of ``<prefix>.c``.

CasADi's :class:`casadi.CodeGenerator` writes a stand-alone external-function file. vdva
keeps the numerical bodies only (``casadi_f0``, ``casadi_f1``, …) and their helpers, all
``static``; drops the external-function API (the header of :mod:`vdva_design.codegen.c_sources`
is the interface); in float uses the single-precision ``<math.h>`` functions and ``f``
literals; makes CasADi's fmin/fmax helpers comparisons; and in the functions the step always
calls with every pointer set, drops the per-element NULL tests. Every edit is asserted, so a
CasADi release that changes its output fails here rather than generating different C.
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np

__all__ = ["casadi_section", "compiled_in", "updates_in_place"]


# --------------------------------------------------------------------------- CasADi → C

_HELPER_RE = re.compile(r"^casadi_real (casadi_\w+)\(", re.M)
_FLOAT_MATH = ("fabs", "fmax", "fmin", "atan2", "atan", "asin", "acos", "sinh", "cosh", "tanh",
               "sin", "cos", "tan", "sqrt", "expm1", "exp", "log", "floor", "ceil", "pow", "fmod")
_FLOAT_MATH_RE = re.compile(r"(?<![\w.])(" + "|".join(_FLOAT_MATH) + r")\(")
_FLOAT_LITERAL_RE = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")


def _cut(text: str, start: str, end: str) -> str:
    """``text`` without the first block from line ``start`` to line ``end`` (both must exist)."""
    i = text.index(start)
    j = text.index(end, i) + len(end)
    return text[:i] + text[j:]


def casadi_section(fns: ca.Function | list, cg_prefix: str, precision: str,
                    trusted: tuple[int, ...] = ()) -> str:
    """CasADi's C for ``fns``: the ``static`` functions ``casadi_f0``, ``casadi_f1``, … (in
    the order given) and their shared helpers.

    In the functions numbered in ``trusted`` (always called with every input and output
    pointer set) CasADi's per-element tests ``arg[i] ? arg[i][k] : 0`` and
    ``if (res[i] != 0)`` are dropped: two instructions and a branch per element.

    CasADi's external-function API (checkout, sparsity, names, version) is dropped:
    the header of this module is the interface. Every edit is asserted, so a CasADi
    release that changes its output fails here rather than generating different C.
    """
    fns = [fns] if isinstance(fns, ca.Function) else list(fns)
    cg = ca.CodeGenerator(f"{cg_prefix}.c", {"casadi_real": precision, "casadi_int": "int",
                                               "prefix": cg_prefix, "with_header": False})
    for fn in fns:
        cg.add(fn)
    text = cg.dump()
    head = text[:text.index(f"/* {fns[0].name()}:(")]
    bodies = [_casadi_body(text, fn, k) for k, fn in enumerate(fns)]
    for k in trusted:
        bodies[k] = _trust_pointers(bodies[k])
    head = _cut(head, "/* Symbol visibility in DLLs */", "  #endif\n#endif\n")
    head = _cut(head, "/* Configuration this file was compiled with */",
                "return (int) sizeof(casadi_real); }\n")
    head = re.sub(r"^static const casadi_int casadi_s\d+\[\d+\] = \{[^}]*\};\n", "", head, flags=re.M)
    head = re.sub(r"^#define casadi_s\d+ CASADI_PREFIX\(s\d+\)\n", "", head, flags=re.M)
    head = _HELPER_RE.sub(r"static casadi_real \1(", head)
    head = _inline_min_max(head)
    head = re.sub(r"\n{3,}", "\n\n", head).strip("\n")
    code = head + "\n\n" + "\n\n".join(bodies)
    if precision == "float":      # single-precision functions and constants: no double left
        code = _FLOAT_MATH_RE.sub(r"\1f(", code)
        code = _FLOAT_LITERAL_RE.sub(r"\1f", code)
    for leftover in ("CASADI_SYMBOL_EXPORT", "casadi_s0", "extern \"C\""):
        if leftover in code:
            raise RuntimeError(f"unexpected CasADi output: {leftover} left (CasADi {ca.__version__})")
    return code


def _inline_min_max(head: str) -> str:
    """CasADi's fmin/fmax helpers as comparisons (one instruction) instead of libm calls.

    ``x < y ? x : y`` is fmin(x, y) unless y is NaN (then it is NaN, fmin gives x). Every
    call in the generated functions has a limit from the validated parameters or a
    constant second (the tilt, thrust, torque and rotor limits, 0.1 m g, ±1), so it gives
    fmin's value; the equivalence tests check it.
    """
    for name, op in (("fmin", "<"), ("fmax", ">")):
        pattern = re.compile(rf"static casadi_real casadi_{name}\(casadi_real x, casadi_real y\) "
                             r"\{\n.*?\n\}\n", re.S)
        head, n = pattern.subn(f"static casadi_real casadi_{name}(casadi_real x, casadi_real y) "
                              f"{{ return x{op}y ? x : y; }}\n", head)
        if n > 1:
            raise RuntimeError(f"unexpected CasADi output: {n} casadi_{name} (CasADi {ca.__version__})")
    return head


_ARG_RE = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES_RE = re.compile(r"if \(res\[(\d+)\]!=0\) res\[\1\]")


def _trust_pointers(body: str) -> str:
    """``body`` without CasADi's NULL tests of its inputs and outputs (asserted present)."""
    out, n_arg = _ARG_RE.subn(r"arg[\1][\2]", body)
    out, n_res = _RES_RE.subn(r"res[\1]", out)
    if not (n_arg and n_res) or re.search(r"arg\[\d+\]\?|res\[\d+\]!=0", out):
        raise RuntimeError(f"unexpected CasADi output: NULL tests not found (CasADi {ca.__version__})")
    return out


def _casadi_body(text: str, fn: ca.Function, k: int) -> str:
    """``static int casadi_f<k>`` of ``fn`` in CasADi's dump ``text``, unused parameters voided."""
    body = text[text.index(f"/* {fn.name()}:("):]
    body = body[:body.index("\n}\n") + 3]          # it ends at its first column-0 brace
    signature = (f"static int casadi_f{k}(const casadi_real** arg, casadi_real** res, "
                 "casadi_int* iw, casadi_real* w, int mem) {\n")
    code = body.split("\n", 1)[1]                   # past the comment naming the inputs
    if signature not in body or re.search(r"\b(w|iw)\[", code):
        raise RuntimeError(f"unexpected CasADi output: {fn.name()} is not a plain SX function "
                           f"(CasADi {ca.__version__})")
    lines = body.split("\n")
    i = lines.index(signature.rstrip("\n")) + 1
    while lines[i].startswith("  casadi_real "):
        i += 1
    lines.insert(i, "  (void)iw; (void)w; (void)mem;")
    return "\n".join(lines)


def updates_in_place(section: str, k: int, arg: int, res: int) -> bool:
    """Whether ``casadi_f<k>`` of ``section`` may write output ``res`` over input ``arg``:
    each entry ``arg[arg][i]`` is read once, before ``res[res][i]`` is written.

    CasADi loads each input entry once, at its first use, and stores each output entry once;
    the step then passes its state as both (no copy, no buffer on the stack).
    """
    start = section.index(f"static int casadi_f{k}(")
    body = section[start:section.index("\n}\n", start)]
    reads, writes = {}, {}
    for n, line in enumerate(body.splitlines()):
        for i in re.findall(rf"\barg\[{arg}\]\[(\d+)\]", line):
            if i in reads:
                return False
            reads[i] = n
        for i in re.findall(rf"\bres\[{res}\]\[(\d+)\]=", line):
            writes[i] = n
    return all(i not in reads or reads[i] < n for i, n in writes.items())


def compiled_in(fn: ca.Function, values, name: str) -> ca.Function:
    """``fn`` with its last input (the parameter vector) replaced by the numbers ``values``:
    CasADi folds every product of parameters and drops the terms they make zero (e.g. the
    gyroscopic term when J_r = 0), so the C loads no parameter and recomputes nothing."""
    # the law's parameter vector is its input "p" (a rotor speed input may follow it)
    at = fn.name_in().index("p") if "p" in fn.name_in() else fn.n_in() - 1
    args = [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in()) if i != at]
    outs = fn.call([*args[:at], ca.DM(np.asarray(values, dtype=np.float64)), *args[at:]])
    names = [n for i, n in enumerate(fn.name_in()) if i != at]
    return ca.Function(name, args, outs, names, fn.name_out(), {"cse": True})
