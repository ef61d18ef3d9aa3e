"""A restricted expression of measured channels, for a channel map's ``expr:`` (no ``eval``).

Grammar (Python syntax, parsed with :mod:`ast`, every other node rejected): numbers; channel names, either plain
or dotted identifiers (``WHEEL_SPEEDS.WHEEL_SPEED_FL`` is the DBC signal ``WHEEL_SPEED_FL`` of message
``WHEEL_SPEEDS``) or any text in back-quotes (```Wheel speed FL [km/h]```, for MDF channel names that are not
identifiers); ``+ - * /`` and unary ``-``/``+``; the functions ``mean(a, b, ...)``, ``min(...)``, ``max(...)``
(element-wise over their arguments) and ``abs(a)``. Evaluation is element-wise on numpy arrays; NaN propagates.
"""

from __future__ import annotations

import ast
import operator
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["ExpressionError", "Expression", "parse_expression"]

_BINARY: dict[type, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}
_UNARY: dict[type, Callable[[np.ndarray], np.ndarray]] = {ast.USub: operator.neg, ast.UAdd: operator.pos}
_FUNCTIONS: dict[str, tuple[Callable[..., np.ndarray], int | None]] = {
    "mean": (lambda *a: np.mean(np.stack(np.broadcast_arrays(*a)), axis=0), None),
    "min": (lambda *a: np.min(np.stack(np.broadcast_arrays(*a)), axis=0), None),
    "max": (lambda *a: np.max(np.stack(np.broadcast_arrays(*a)), axis=0), None),
    "abs": (np.abs, 1),
}
_QUOTED = re.compile(r"`([^`]+)`")
_EXPECTED = "numbers, channel names, + - * /, mean(...), min(...), max(...), abs(...)"


class ExpressionError(ValueError):
    """An expression that is not in the grammar (module doc); the message says what is allowed."""


@dataclass(frozen=True)
class Expression:
    """A parsed expression: its source ``text`` and the channel ``names`` it reads (in order of appearance)."""

    text: str
    names: tuple[str, ...]
    _tree: ast.expr
    _quoted: tuple[str, ...]

    def evaluate(self, values: Mapping[str, np.ndarray]) -> np.ndarray:
        """The expression's value, element-wise on ``values[name]`` (arrays of one length)."""
        return np.asarray(self._eval(self._tree, values), dtype=float)

    def _eval(self, node: ast.expr, values: Mapping[str, np.ndarray]) -> np.ndarray | float:
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name | ast.Attribute):
            return values[_dotted(node, self._quoted)]
        if isinstance(node, ast.BinOp):
            return _BINARY[type(node.op)](self._eval(node.left, values), self._eval(node.right, values))
        if isinstance(node, ast.UnaryOp):
            return _UNARY[type(node.op)](self._eval(node.operand, values))
        assert isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        fn, _ = _FUNCTIONS[node.func.id]
        return fn(*(self._eval(a, values) for a in node.args))


def _dotted(node: ast.expr, quoted: tuple[str, ...]) -> str:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        raise ExpressionError(f"{ast.unparse(node)!r} is not a channel name")
    parts.append(node.id)
    name = ".".join(reversed(parts))
    m = re.fullmatch(r"__q(\d+)__", name)
    return quoted[int(m.group(1))] if m else name


def _check(node: ast.AST, quoted: tuple[str, ...], names: list[str]) -> None:
    """Reject every node outside the grammar; collect the channel names."""
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float) and not isinstance(node.value, bool):
        return
    if isinstance(node, ast.Name | ast.Attribute):
        name = _dotted(node, quoted)
        if name not in names:
            names.append(name)
        return
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        _check(node.left, quoted, names)
        _check(node.right, quoted, names)
        return
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        _check(node.operand, quoted, names)
        return
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCTIONS:
        n_args = _FUNCTIONS[node.func.id][1]
        if node.keywords or not node.args or (n_args is not None and len(node.args) != n_args):
            raise ExpressionError(f"{ast.unparse(node)!r}: wrong arguments for {node.func.id}()")
        for a in node.args:
            _check(a, quoted, names)
        return
    raise ExpressionError(f"{ast.unparse(node)!r} is not allowed; expected {_EXPECTED}")


def parse_expression(text: str) -> Expression:
    """Parse ``text`` (grammar: module doc); :class:`ExpressionError` says what is wrong."""
    quoted = tuple(_QUOTED.findall(text))
    it = iter(range(len(quoted)))
    plain = _QUOTED.sub(lambda _: f"__q{next(it)}__", text)
    try:
        tree = ast.parse(plain.strip(), mode="eval").body
    except SyntaxError as e:
        raise ExpressionError(f"{text!r} does not parse ({e.msg}); expected {_EXPECTED}") from None
    names: list[str] = []
    _check(tree, quoted, names)
    if not names:
        raise ExpressionError(f"{text!r} names no channel")
    return Expression(text=text, names=tuple(names), _tree=tree, _quoted=quoted)
