"""The law's CasADi function rearranged for the C: libm calls first, status conditions apart.

CasADi writes an SX function's operations in a depth-first order from its outputs, taken in
order. For the law (:func:`vdva_design.model.discrete_controller.law_step`, outputs ``out``,
``xi_next``, ``flags``) that order computes the wrench, then the next state, then the status
flags as a real, Σ bit_k · (condition_k), from values computed long before: they stay live
over the whole step (spilled to the stack across the libm calls: on x86-64 every
floating-point register is caller-saved, on the Cortex-M4F s0–s15), and each condition is
turned into a real, multiplied and added. :func:`ordered_law` builds the same expressions
as a function whose outputs are, in order,

0. ``calls``: the results of the law's libm calls (cos, atan, …; none when there are more
   than :data:`MAX_HOISTED_CALLS`), never stored (the C drops the stores,
   :func:`place_outputs`): only there so that CasADi computes them first, with little else
   live across them;
1. the entries of ``xi_next`` that need no libm call (the absorbers' exact ZOH maps), while
   their operands are in registers;
2. ``conds``: condition_k of each status bit, 0 or 1 (:func:`flag_terms`), ORed into the
   status bits as integers, which the function returns (CasADi's functions return 0);
3. ``out`` (and any further output of the law), then the rest of ``xi_next`` (the command
   filter's, which needs the atan of the attitude reference).

The expressions are the law's own (the same SX nodes, CasADi's common subexpressions shared),
so every output is the same value, bit for bit; only the order of the C and the status word's
arithmetic change. Measured on the paper's design, specialised, wrench only: 689 → 635 host
instructions a step (double), 607 → 549 (float); Cortex-M4F step 1,970 → 1,824 B, frame
184 → 120 B; the default build 941 → 877 (double). The order is a heuristic, measured
among a few (calls first, conditions before or after the outputs, the free state first or
last): these figures are sensitive to it (± 30 instructions).

Examples
--------
>>> import casadi as ca
>>> x = ca.SX.sym("x")
>>> [(bit, str(c)) for bit, c in flag_terms(8 * (x < 1) + 16 * (x > 2))]
[(8, '(x<1)'), (16, '(2<x)')]
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import casadi as ca

__all__ = ["CALL_OPS", "MAX_HOISTED_CALLS", "OrderedLaw", "flag_terms", "libm_calls", "ordered_law",
           "place_outputs"]

#: CasADi operations that the C computes with a libm call.
CALL_OPS = frozenset({ca.OP_COS, ca.OP_SIN, ca.OP_TAN, ca.OP_ATAN, ca.OP_ASIN, ca.OP_ACOS,
                      ca.OP_EXP, ca.OP_LOG, ca.OP_SQRT, ca.OP_ATAN2, ca.OP_SINH, ca.OP_COSH,
                      ca.OP_TANH, ca.OP_EXPM1, ca.OP_POW, ca.OP_FMOD})
#: Most libm calls hoisted to the front (none when the law has more): with more (the estimated
#: absorbers' five each), their results stay live across each other's calls. Measured on the
#: specialised wrench-only build (host double / float instructions, Cortex-M4F frame): the
#: paper's design (4 calls) 687 / 603, 144 B not hoisted, 630 / 544, 120 B hoisted; all six
#: absorbers estimated 4,110 / 3,668, 248 B not hoisted, 4,294 / 3,842, 1,104 B hoisted; one
#: estimated 1,307 / 1,140, 152 B not hoisted, 1,280 / 1,102, 320 B hoisted.
MAX_HOISTED_CALLS = 8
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


def _depends_on(e, targets: set) -> bool:
    """Whether the SX element ``e`` is or depends on a node whose hash is in ``targets``."""
    seen, stack = set(), [e]
    while stack:
        x = stack.pop()
        h = x.element_hash()
        if h in seen or x.is_leaf():
            continue
        if h in targets:
            return True
        seen.add(h)
        stack += [x.dep(i) for i in range(x.n_dep())]
    return False


@dataclass(frozen=True)
class OrderedLaw:
    """The law rearranged (:func:`ordered_law`).

    Attributes
    ----------
    function : casadi.Function
        Outputs: the libm calls, the next-state entries that need none, the status
        conditions, the law's other outputs, the rest of the next state.
    flag_bits : list of int or None
        The status bit of each condition; None: the conditions are the law's flags, one real.
    placement : tuple
        For each output of ``function``: None (not stored), ("bits", the status bit of each
        entry: ORed into the function's return value) or (the ``res`` index the step passes,
        the element each entry is stored at).
    """

    function: ca.Function
    flag_bits: list[int] | None
    placement: tuple


def ordered_law(law: ca.Function, name: str | None = None) -> OrderedLaw:
    """``law`` (outputs ``out``, ``xi_next``, ``flags``, …) rearranged for the C (the module):
    the step still passes ``res[0]`` = out, ``res[1]`` = xi_next, … and the conditions last.

    When ``flags`` is not a sum of bits times conditions (:func:`flag_terms`), the conditions
    are ``flags`` itself and :attr:`OrderedLaw.flag_bits` is None (the step converts it).
    """
    names = law.name_out()
    ins = law.sx_in()
    outs = dict(zip(names, law.call(ins), strict=True))
    terms = flag_terms(outs["flags"])
    conds = ca.vertcat(*[c for _, c in terms]) if terms else outs["flags"]
    rest = [n for n in names if n != "flags"]
    calls = libm_calls([outs[n] for n in names])
    if len(calls) > MAX_HOISTED_CALLS:     # their results would be live across each other's
        calls = []
    hashes = {c.nz[0].element_hash() for c in calls}
    xi = outs["xi_next"]
    free = [k for k in range(xi.numel()) if not _depends_on(xi.nz[k], hashes)]
    later = [k for k in range(xi.numel()) if k not in free]
    at = {n: j for j, n in enumerate(rest)}

    def pick(idx):
        return ca.vertcat(*[xi.nz[k] for k in idx]) if idx else ca.SX(0, 1)

    plan = [("calls", ca.vertcat(*calls[::-1]) if calls else ca.SX(0, 1), None),
            ("xi_free", pick(free), (at["xi_next"], tuple(free))),
            ("conds", conds, ("bits", tuple(b for b, _ in terms)) if terms
             else (len(rest), tuple(range(conds.numel())))),
            *((n, outs[n], (at[n], tuple(range(outs[n].numel())))) for n in rest if n != "xi_next"),
            ("xi_later", pick(later), (at["xi_next"], tuple(later)))]
    fn = ca.Function(name or law.name(), ins, [e for _, e, _ in plan], law.name_in(),
                     [n for n, _, _ in plan], {"cse": True})
    return OrderedLaw(fn, [b for b, _ in terms] if terms else None, tuple(q for *_, q in plan))


_STORE_RE = re.compile(r"^  res\[(\d+)\]\[(\d+)\]=(a\d+);\n", re.M)


def place_outputs(section: str, k: int, placement) -> str:
    """``section`` (CasADi's C) with the stores of ``casadi_f<k>`` placed as ``placement``
    says (:attr:`OrderedLaw.placement`): dropped, to ``res[index][element]``, or ORed as
    status bits into an ``unsigned int`` the function returns (instead of CasADi's 0).

    Raises
    ------
    RuntimeError
        The function reads or tests an output, stores one in another form, or does not
        declare and return as CasADi does.
    """
    start = section.index(f"static int casadi_f{k}(")
    end = section.index("\n}\n", start)
    body = section[start:end]

    def place(m: re.Match) -> str:
        where, i, value = placement[int(m.group(1))], int(m.group(2)), m.group(3)
        if where is None:
            return ""
        if where[0] == "bits":
            return f"  bits |= {value}!=0 ? {where[1][i]}u : 0u;\n"
        return f"  res[{where[0]}][{where[1][i]}]={value};\n"

    placed = _STORE_RE.sub(place, body)
    if len(re.findall(r"res\[", body)) != len(_STORE_RE.findall(body)):
        raise RuntimeError("unexpected CasADi output: an output read or tested in the law")
    if any(w is not None and w[0] == "bits" for w in placement):
        voided = "  (void)iw; (void)w; (void)mem;\n"
        if voided not in placed or not placed.endswith("  return 0;"):
            raise RuntimeError("unexpected CasADi output: no (void)iw line or return 0 in the law")
        placed = placed.replace(voided, "  unsigned int bits = 0u;   /* the status bits */\n" + voided, 1)
        placed = placed[:-len("  return 0;")] + "  return (int)bits;"
    return section[:start] + placed + section[end:]
