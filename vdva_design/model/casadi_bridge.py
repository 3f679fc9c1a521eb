"""Translate the SymPy model into CasADi expressions.

A small tree walk (not ``lambdify``) so that every SymPy node maps to exactly one
CasADi operation and an unsupported node is an error, never a silent fallback to
``math``. Shared subexpressions are translated once.

Examples
--------
>>> import casadi as ca, sympy as sp
>>> x, y = sp.symbols("x y")
>>> X = ca.SX.sym("x"); Y = ca.SX.sym("y")
>>> f = ca.Function("f", [X, Y], [to_casadi(sp.atan(x / y) + x**2, {x: X, y: Y})])
>>> float(f(1.0, 1.0))                    # atan(1) + 1
1.7853981633974483
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as ca
import sympy as sp

__all__ = ["CasadiEvaluator", "casadi_function", "to_casadi"]

_UNARY = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.atan: ca.atan, sp.asin: ca.asin,
    sp.acos: ca.acos, sp.exp: ca.exp, sp.log: ca.log, sp.Abs: ca.fabs, sp.sign: ca.sign,
    sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.tanh: ca.tanh, sp.floor: ca.floor,
    sp.ceiling: ca.ceil,
}


def to_casadi(expr: sp.Expr, mapping: Mapping[sp.Symbol, object], *, _memo=None):
    """The CasADi expression of a SymPy expression.

    Parameters
    ----------
    expr : sympy.Expr
        Built from symbols in ``mapping``, numbers, + × ^, the functions of
        ``_UNARY``, ``atan2``, ``Min``, ``Max``, ``Heaviside`` (H(0) = 1) and
        ``Piecewise`` (→ nested ``if_else``).
    mapping : dict
        SymPy symbol → CasADi SX/MX (or number).

    Raises
    ------
    TypeError
        For a node type without a CasADi counterpart, or a free symbol not in ``mapping``.
    """
    memo = {} if _memo is None else _memo
    if expr in memo:
        return memo[expr]

    def rec(e):
        return to_casadi(e, mapping, _memo=memo)

    if isinstance(expr, sp.Symbol):
        if expr not in mapping:
            raise TypeError(f"free symbol {expr} has no CasADi counterpart")
        out = mapping[expr]
    elif expr.is_Number or isinstance(expr, sp.NumberSymbol):
        out = float(expr)
    elif isinstance(expr, sp.Add):
        args = [rec(a) for a in expr.args]
        out = args[0]
        for a in args[1:]:
            out = out + a
    elif isinstance(expr, sp.Mul):
        args = [rec(a) for a in expr.args]
        out = args[0]
        for a in args[1:]:
            out = out * a
    elif isinstance(expr, sp.Pow):
        base, expo = expr.args
        b = rec(base)
        if expo == sp.Rational(1, 2):
            out = ca.sqrt(b)
        elif expo.is_Integer and expo == -1:
            out = 1.0 / b
        elif expo.is_Integer and 1 < abs(int(expo)) <= 4:
            n = int(expo)
            p = b
            for _ in range(abs(n) - 1):
                p = p * b
            out = p if n > 0 else 1.0 / p
        else:
            out = b ** rec(expo)
    elif expr.func in _UNARY:
        out = _UNARY[expr.func](rec(expr.args[0]))
    elif isinstance(expr, sp.atan2):
        out = ca.atan2(rec(expr.args[0]), rec(expr.args[1]))
    elif isinstance(expr, sp.Min | sp.Max):
        op = ca.fmin if isinstance(expr, sp.Min) else ca.fmax
        args = [rec(a) for a in expr.args]
        out = args[0]
        for a in args[1:]:
            out = op(out, a)
    elif isinstance(expr, sp.Heaviside):
        out = ca.if_else(rec(expr.args[0]) >= 0, 1.0, 0.0)
    elif isinstance(expr, sp.Piecewise):
        out = None
        for value, cond in reversed(expr.args):
            v = rec(value)
            out = v if cond == sp.true or out is None else ca.if_else(_condition(cond, rec), v, out)
    else:
        raise TypeError(f"no CasADi translation for {expr.func.__name__}: {expr}")
    memo[expr] = out
    return out


def _condition(cond, rec):
    """A SymPy relational / boolean as a CasADi 0/1 expression."""
    if isinstance(cond, sp.core.relational.Relational):
        lhs, rhs = rec(cond.lhs), rec(cond.rhs)
        ops = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
               ">=": lambda a, b: a >= b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b}
        return ops[cond.rel_op](lhs, rhs)
    if isinstance(cond, sp.And):
        out = 1.0
        for c in cond.args:
            out = ca.logic_and(out, _condition(c, rec))
        return out
    if isinstance(cond, sp.Or):
        out = 0.0
        for c in cond.args:
            out = ca.logic_or(out, _condition(c, rec))
        return out
    if isinstance(cond, sp.Not):
        return ca.logic_not(_condition(cond.args[0], rec))
    if cond == sp.true:
        return 1.0
    if cond == sp.false:
        return 0.0
    raise TypeError(f"no CasADi translation for condition {cond}")


class CasadiEvaluator:
    """SymPy expressions evaluated on CasADi values through one memoised ``mapping``.

    ``evaluate(expr)`` is :func:`to_casadi` of ``sympify(expr)`` on :attr:`mapping`, sharing one
    memo across calls (a subexpression common to two laws' terms is built once). ``extra``
    binds further symbols first and clears the memo, since values already built may depend
    on them; binding into :attr:`mapping` directly is for symbols not yet evaluated.

    >>> x, y = sp.symbols("x y")
    >>> ev = CasadiEvaluator({x: ca.SX.sym("a")})
    >>> str(ev(2 * x)), str(ev(x + y, {y: 1.0}))
    ('(2.*a)', '(a+1)')
    """

    def __init__(self, mapping: dict):
        self.mapping = mapping
        self._memo: dict = {}

    def __call__(self, expr, extra: Mapping | None = None):
        if extra:
            self.mapping.update(extra)
            self._memo.clear()
        return to_casadi(sp.sympify(expr), self.mapping, _memo=self._memo)


def casadi_function(name: str, inputs: Sequence[tuple[str, Sequence[sp.Symbol]]],
                    outputs: Sequence[tuple[str, Sequence[sp.Expr]]],
                    constants: Mapping[sp.Symbol, float] | None = None, sx=ca.SX) -> ca.Function:
    """A ``casadi.Function`` from named groups of SymPy symbols and expressions.

    Parameters
    ----------
    name : str
        Function name (also the C symbol stem when generated).
    inputs : list of (name, symbols)
        Each group becomes one dense column-vector input.
    outputs : list of (name, expressions)
        Each group becomes one dense column-vector output.
    constants : dict, optional
        Symbols replaced by numbers before translation (e.g. a design's gains).
    """
    mapping: dict = dict(constants or {})
    in_vars = []
    for gname, syms in inputs:
        var = sx.sym(gname, len(syms))
        for k, s in enumerate(syms):
            mapping[s] = var[k]
        in_vars.append(var)
    memo: dict = {}
    out_vals = []
    for _gname, exprs in outputs:
        vals = [to_casadi(sp.sympify(e), mapping, _memo=memo) for e in exprs]
        out_vals.append(ca.vertcat(*vals) if vals else sx(0, 1))
    return ca.Function(name, in_vars, out_vals, [g for g, _ in inputs], [g for g, _ in outputs])
