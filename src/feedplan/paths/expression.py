"""Paths given by one expression in ``u`` per axis, e.g. ``["10*u", "10*u**2"]``.

The text is parsed with Python's :mod:`ast` (which never executes anything) and the
syntax tree is translated node by node into a sympy expression; only numbers, the
symbol ``u``, the constants ``pi`` and ``E`` and a fixed list of elementary functions
are accepted. Nothing is ever passed to ``eval``. Derivatives up to order 3 are
symbolic (sympy) and lambdified to numpy.

The lambdified code is printed by :class:`_ArrayPrinter`, which writes out the powers
numpy's array power would compute by a shortcut (x**2 as x*x, x**-1 as 1/x, x**0.5 as
sqrt(x), as numpy's ``fast_scalar_power`` does) and every other power as
``numpy.power``: the array values are those of the plain numpy printer, and the same
code called on a numpy float scalar (the planners' one-point forms, several times
cheaper than on a one-element array) rounds exactly as the array form, where numpy's
scalar power would call pow() instead (numpy >= 2.4 computes an array's power by a
vectorized loop of its own, which rounds differently).
"""

from __future__ import annotations

import ast
from typing import Any

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from ..errors import InvalidInputError
from .base import Path
from .polynomial import Polynomial

U = sp.Symbol("u", real=True)

_FUNCTIONS = {
    name: getattr(sp, name)
    for name in ("sqrt", "sin", "cos", "tan", "exp", "log", "asin", "acos", "atan",
                 "sinh", "cosh", "tanh", "asinh", "acosh", "atanh")
}
_CONSTANTS = {"u": U, "pi": sp.pi, "E": sp.E}
_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
#: longest accepted expression (characters) and largest |exponent| of a number power
_MAX_CHARS = 2000
_MAX_NUMERIC_EXPONENT = 1000
#: largest exact rational power (bits) sympy is allowed to compute while parsing
_MAX_EXACT_BITS = 100_000


def _check_numeric_power(a: sp.Expr, b: sp.Expr, where: str, text: str) -> None:
    """Refuse number ** number whose exact value would be huge (sympy computes it)."""
    if bool(sp.Abs(b) > _MAX_NUMERIC_EXPONENT):
        raise InvalidInputError(
            f"{where}: numeric power with exponent {b} in {text!r} exceeds "
            f"{_MAX_NUMERIC_EXPONENT} in magnitude"
        )
    if a.is_Rational and b.is_Integer:
        bits = max(int(a.p).bit_length(), int(a.q).bit_length()) * abs(int(b))
        if bits > _MAX_EXACT_BITS:
            raise InvalidInputError(
                f"{where}: an exact numeric power in {text!r} would have about {bits} bits "
                f"(at most {_MAX_EXACT_BITS})"
            )


def _allowed() -> str:
    return ", ".join([*_CONSTANTS, *_FUNCTIONS])


def parse_expression(text: Any, axis: int = 0) -> sp.Expr:
    """Parse one axis expression into sympy without executing the text.

    Raises InvalidInputError naming the axis, the offending name or construct, and the
    rule (the allowed names).
    """
    where = f"ExpressionPath axis {axis}"
    if not isinstance(text, str):
        raise InvalidInputError(f"{where}: expression must be a string; got {text!r}")
    if len(text) > _MAX_CHARS:
        raise InvalidInputError(
            f"{where}: expression is {len(text)} characters long (at most {_MAX_CHARS})"
        )
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise InvalidInputError(f"{where}: cannot parse {text!r}: {exc.msg}") from None

    def build(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Expression):
            return build(node.body)
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise InvalidInputError(
                    f"{where}: constant {v!r} in {text!r} is not a real number"
                )
            return sp.Integer(v) if isinstance(v, int) else sp.Float(repr(v), 17)
        if isinstance(node, ast.Name):
            if node.id in _CONSTANTS:
                return _CONSTANTS[node.id]
            raise InvalidInputError(
                f"{where}: name {node.id!r} in {text!r} is not allowed; allowed names: "
                f"{_allowed()}"
            )
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            x = build(node.operand)
            return -x if isinstance(node.op, ast.USub) else x
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            a, b = build(node.left), build(node.right)
            if isinstance(node.op, ast.Pow) and a.is_number and b.is_number:
                _check_numeric_power(a, b, where, text)
            return _BINOPS[type(node.op)](a, b)
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.BitXor):
            raise InvalidInputError(f"{where}: '^' in {text!r} is not allowed; write ** for powers")
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in _FUNCTIONS:
                name = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
                raise InvalidInputError(
                    f"{where}: function {name!r} in {text!r} is not allowed; allowed names: "
                    f"{_allowed()}"
                )
            if node.keywords or len(node.args) != 1:
                raise InvalidInputError(
                    f"{where}: {node.func.id}() in {text!r} takes exactly one argument"
                )
            return _FUNCTIONS[node.func.id](build(node.args[0]))
        raise InvalidInputError(
            f"{where}: construct {ast.unparse(node)!r} in {text!r} is not allowed (only "
            f"numbers, + - * / **, parentheses and the names {_allowed()})"
        )

    expr = build(tree)
    if not isinstance(expr, sp.Expr) or expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        raise InvalidInputError(f"{where}: {text!r} is not a finite expression")
    if expr.has(sp.I):
        raise InvalidInputError(f"{where}: {text!r} is not real (it simplifies to {expr})")
    return expr


class _ArrayPrinter(NumPyPrinter):
    """numpy's printer with the powers of numpy's array shortcut written out (see the
    module docstring): the printed code rounds the same on arrays and on numpy scalars."""

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        e = float(expr.exp) if expr.exp.is_number and expr.exp.is_real else None
        if e in (1.0, 2.0, -1.0, 0.5):  # (an integer, rational or float exponent)
            base = f"({self._print(expr.base)})"
            if e == 1.0:
                return f"(+{base})"
            if e == 2.0:
                return f"({base}*{base})"
            if e == -1.0:
                return f"(1.0/{base})"
            return f"{self._module_format('numpy.sqrt')}({base})"
        # every other power through the ufunc: numpy >= 2.4 computes an array's power by
        # its own vectorized loop, which rounds differently from the pow() a scalar's **
        # calls (1 point in 20 for x**1.5); numpy.power on a scalar runs the array loop
        return (f"{self._module_format('numpy.power')}({self._print(expr.base)}, "
                f"{self._print(expr.exp)})")


def _lambdify(expr: Any) -> Any:
    """``expr`` (an expression or a nested list of them) as a function of u, printed by
    :class:`_ArrayPrinter`."""
    return sp.lambdify(U, expr, modules="numpy", printer=_ArrayPrinter)


def _power_form(exprs: list[sp.Expr]) -> Polynomial | None:
    """The Polynomial of ``exprs`` where every one is a polynomial in u, else None."""
    if not all(e.is_polynomial(U) for e in exprs):
        return None
    rows = [[float(c) for c in reversed(sp.Poly(sp.expand(e), U).all_coeffs())] for e in exprs]
    return Polynomial(rows)


class ExpressionPath(Path):
    """r_k(u) given by one expression in ``u`` per axis, u in [0, 1] [mm].

    Parameters
    ----------
    expressions : sequence of str
        One expression per axis, e.g. ``["10*u", "10*u**2"]``. Allowed: numbers,
        ``u``, ``pi``, ``E``, + - * / ** and parentheses, and the functions sqrt, sin,
        cos, tan, exp, log, asin, acos, atan, sinh, cosh, tanh, asinh, acosh, atanh.
        Any other name is rejected.

    Attributes
    ----------
    symbolic : list of list of sympy.Expr
        ``symbolic[k][i]`` is d^k x_i / du^k.

    Where every expression is a polynomial in ``u``, the path is evaluated as the
    :class:`Polynomial` of its expanded coefficients (each the float nearest to its
    exact value): the planners' roundings, and so their plans, are those of the same
    curve written as a Polynomial.
    """

    def __init__(self, expressions: Any):
        if isinstance(expressions, str) or not isinstance(expressions, list | tuple) or (
                len(expressions) == 0):
            raise InvalidInputError(
                f"ExpressionPath expressions must be a non-empty list of strings (one per "
                f"axis); got {expressions!r}"
            )
        self.expressions = [str(e) for e in expressions]
        exprs = [parse_expression(e, k) for k, e in enumerate(expressions)]
        self.dim = len(exprs)
        self.breakpoints = np.empty(0)
        self.symbolic = [exprs]
        for _ in range(3):
            self.symbolic.append([sp.diff(e, U) for e in self.symbolic[-1]])
        self._funcs = [[_lambdify(e) for e in row] for row in self.symbolic]
        #: every order and axis at one point, in one call (the planners' one-point form)
        self._all_orders = _lambdify(self.symbolic)
        self._power: Polynomial | None = None
        self._check_finite()
        self._check_regular("ExpressionPath")
        self._power = _power_form(exprs)

    def _check_finite(self) -> None:
        g = np.linspace(0.0, 1.0, 1025)
        with np.errstate(all="ignore"):
            for k in range(4):
                try:
                    vals = self._evaluate(g, k, "right")
                except (ArithmeticError, TypeError, ValueError) as exc:
                    what = "position" if k == 0 else f"derivative of order {k}"
                    raise InvalidInputError(
                        f"ExpressionPath: {what} cannot be evaluated in floating point on "
                        f"[0, 1] ({type(exc).__name__}: {exc})"
                    ) from None
                bad = ~np.isfinite(vals)
                if bad.any():
                    j, i = np.argwhere(bad)[0]
                    what = "position" if k == 0 else f"derivative of order {k}"
                    raise InvalidInputError(
                        f"ExpressionPath axis {i} ({self.expressions[i]!r}): {what} is not "
                        f"finite at u = {g[j]:.6g}; the path must be smooth on [0, 1]"
                    )

    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        if self._power is not None:  # its float forms round as the array forms do
            return self._power._evaluate(u, order, side)
        out = np.empty((u.size, self.dim), dtype=np.result_type(u, float))
        for i, f in enumerate(self._funcs[order]):  # loop over axes, not points
            out[:, i] = f(u)  # a constant derivative comes back as a scalar
        return out

    def _derivatives(self, u: np.ndarray, side: str) -> np.ndarray:
        if self._power is not None:
            return self._power._derivatives(u, side)
        return super()._derivatives(u, side)

    # one point and one axis (the planners' root solves and margins): the same code on a
    # numpy float scalar, which rounds as the array form (module docstring)
    def _evaluate_axis(self, u: float, order: int, side: str, k: int) -> float:
        if self._power is not None:
            return self._power._evaluate_axis(u, order, side, k)
        return float(self._funcs[order][k](np.float64(u)))

    def _derivatives_at(self, u: float, side: str) -> list[list[float]]:
        if self._power is not None:
            return self._power._derivatives_at(u, side)
        return [[float(v) for v in row] for row in self._all_orders(np.float64(u))]

    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        if self._power is not None:
            return self._power._evaluate_axes(u, order, side, k)
        out = np.empty(u.size, dtype=np.result_type(u, float))
        out[:] = self._funcs[order][k](u)  # a constant derivative comes back as a scalar
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"type": "ExpressionPath", "expressions": list(self.expressions)}
