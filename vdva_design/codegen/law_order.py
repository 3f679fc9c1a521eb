"""The law's CasADi function rearranged for the C: libm calls first, status conditions apart.

CasADi writes an SX function's operations in a depth-first order from its outputs, taken in
order. For the law (:func:`vdva_design.model.discrete_controller.law_step`, outputs ``out``,
``xi_next``, ``flags``) that order computes the wrench, then the next state, then the status
flags as a real, Σ bit_k · (condition_k), from values computed long before: they stay live
over the whole step (spilled to the stack across the libm calls: on x86-64 every
floating-point register is caller-saved, on the Cortex-M4F s0–s15), and each condition is
turned into a real, multiplied and added. :func:`ordered_law` builds the same expressions
as a function whose outputs are, in order,

0. ``calls``: the results of the law's libm calls (cos, atan, …), never stored (the C drops
   the stores, :func:`drop_output`): only there so that CasADi computes them first, with
   little else live across them;
1. ``conds``: condition_k of each status bit, 0 or 1 (:func:`flag_terms`), computed where its
   operands are, and turned into the status word with integer operations by the step;
2. ``out`` and ``xi_next`` (and any further output of the law) as the law has them.

The expressions are the law's own (the same SX nodes, CasADi's common subexpressions shared),
so every output is the same value, bit for bit; only the order of the C and the status word's
arithmetic change. Measured on the paper's design, specialised, wrench only: 689 → 665 host
instructions a step (double), 607 → 578 (float); Cortex-M4F step 1,970 → 1,836 B, frame
184 → 120 B.

Examples
--------
>>> import casadi as ca
>>> x = ca.SX.sym("x")
>>> [(bit, str(c)) for bit, c in flag_terms(8 * (x < 1) + 16 * (x > 2))]
[(8, '(x<1)'), (16, '(2<x)')]
"""

from __future__ import annotations

import re

import casadi as ca

__all__ = ["CALL_OPS", "drop_output", "flag_terms", "libm_calls", "ordered_law"]

#: CasADi operations that the C computes with a libm call.
CALL_OPS = frozenset({ca.OP_COS, ca.OP_SIN, ca.OP_TAN, ca.OP_ATAN, ca.OP_ASIN, ca.OP_ACOS,
                      ca.OP_EXP, ca.OP_LOG, ca.OP_SQRT, ca.OP_ATAN2, ca.OP_SINH, ca.OP_COSH,
                      ca.OP_TANH, ca.OP_EXPM1, ca.OP_POW, ca.OP_FMOD})
#: The comparison operations a status condition may be.
_COMPARISONS = frozenset({ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_OR, ca.OP_AND, ca.OP_NOT})


def flag_terms(flags: ca.SX) -> list[tuple[int, ca.SX]] | None:
    """(bit, condition) of each term of ``flags`` = Σ bit · condition, in the order of the sum;
    None unless it is such a sum of distinct powers of two times comparisons."""
    terms: list[tuple[int, ca.SX]] = []
    stack = [flags.nz[0] if flags.numel() == 1 else None]
    while stack:
        e = stack.pop()
        if e is None:
            return None
        if e.is_op(ca.OP_ADD):
            stack += [e.dep(1), e.dep(0)]
            continue
        if not e.is_op(ca.OP_MUL):
            return None
        const, cond = (e.dep(0), e.dep(1)) if e.dep(0).is_constant() else (e.dep(1), e.dep(0))
        if not const.is_constant() or cond.is_leaf() or cond.op() not in _COMPARISONS:
            return None
        bit = float(const)
        if bit != int(bit) or int(bit) <= 0 or int(bit) & (int(bit) - 1):
            return None
        terms.append((int(bit), ca.SX(cond)))
    bits = [b for b, _ in terms]
    return terms if len(set(bits)) == len(bits) else None


def libm_calls(exprs) -> list[ca.SX]:
    """The nodes of ``exprs`` (SX) that are libm calls (:data:`CALL_OPS`), each once."""
    seen, found = set(), []
    stack = [e.nz[k] for e in exprs for k in range(e.numel())]
    while stack:
        x = stack.pop()
        h = x.element_hash()
        if h in seen or x.is_leaf():
            continue
        seen.add(h)
        if x.op() in CALL_OPS:
            found.append(ca.SX(x))
        stack += [x.dep(i) for i in range(x.n_dep())]
    return found


def ordered_law(law: ca.Function, name: str | None = None) -> tuple[ca.Function, list[int] | None]:
    """``law`` (outputs ``out``, ``xi_next``, ``flags``, …) as (calls, conds, out, xi_next, …)
    (see the module) and the status bit of each entry of ``conds``.

    When ``flags`` is not a sum of bits times conditions (:func:`flag_terms`), ``conds`` is
    ``flags`` itself and the bits are None (the step converts it as before).
    """
    names = law.name_out()
    ins = law.sx_in()
    outs = dict(zip(names, law.call(ins), strict=True))
    terms = flag_terms(outs["flags"])
    conds = ca.vertcat(*[c for _, c in terms]) if terms else outs["flags"]
    rest = [n for n in names if n != "flags"]
    calls = libm_calls([outs[n] for n in names])
    fn = ca.Function(name or law.name(), ins, [ca.vertcat(*calls[::-1]) if calls else ca.SX(0, 1),
                                               conds, *[outs[n] for n in rest]],
                     law.name_in(), ["calls", "conds", *rest], {"cse": True})
    return fn, ([b for b, _ in terms] if terms else None)


def drop_output(section: str, k: int, n_out: int) -> str:
    """``section`` (CasADi's C) with the stores of output 0 of ``casadi_f<k>`` removed and its
    outputs 1, 2, 3, … renumbered: ``conds`` (output 1) becomes ``res[n_out - 1]``, the
    law's outputs (2, 3, …) ``res[0]``, ``res[1]``, …, as the step passes them.

    Raises
    ------
    RuntimeError
        The function or a store of output 0 is not where CasADi writes them.
    """
    start = section.index(f"static int casadi_f{k}(")
    end = section.index("\n}\n", start)
    body = section[start:end]
    body, n = re.subn(r"\n  res\[0\]\[\d+\]=a\d+;", "", body)
    if re.search(r"res\[0\]", body):
        raise RuntimeError("unexpected CasADi output: output 0 (calls) read or tested")
    mapping = {1: n_out - 1, **{j: j - 2 for j in range(2, n_out + 1)}}
    body = re.sub(r"res\[(\d+)\]", lambda m: f"res[{mapping[int(m.group(1))]}]", body)
    del n
    return section[:start] + body + section[end:]
