"""Field readers for scenario files: numbers, lists, flags and choices, each error naming its field.

Numbers must be finite, and 0 or of magnitude :data:`MIN_MAGNITUDE` .. :data:`MAX_MAGNITUDE`.
Every reader takes the value and the dotted path of the field (``controller.params.lam``) and
raises :class:`ScenarioError` whose message starts with that path. Numbers may be written as small
arithmetic expressions of ``pi`` (``2*pi/180``); nothing else is evaluated.
"""
from __future__ import annotations

import ast
import copy
import math
import operator
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from ..errors import SplineMsgsError

__all__ = ["ScenarioError", "number", "numbers", "section", "check_keys", "flag", "choice", "integer"]


class ScenarioError(SplineMsgsError, ValueError):
    """A scenario file is malformed; the message starts with the dotted path of the field."""

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


_OPS: dict[type, Callable[..., float]] = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
    ast.Pow: operator.pow, ast.USub: operator.neg, ast.UAdd: operator.pos,
}


def _eval_expr(node: ast.AST) -> float:
    if isinstance(node, ast.Expression):
        return _eval_expr(node.body)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id == "pi":
        return math.pi
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_eval_expr(node.left), _eval_expr(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_eval_expr(node.operand))
    raise ValueError("only numbers, pi and + - * / ** are allowed")


#: Range of the magnitude of a nonzero scenario number: far beyond any physical value, and narrow
#: enough that the builders' squares, cubes and reciprocals of it neither overflow nor vanish.
MAX_MAGNITUDE = 1e100
MIN_MAGNITUDE = 1e-100
#: Longest number expression read (``2*pi/180`` and the like are short).
_MAX_EXPR = 200


def number(value: Any, field: str, *, positive: bool = False, nonneg: bool = False,
           integer: bool = False, maximum: float | None = None) -> float:
    """A scenario number (or ``pi`` expression), at most ``maximum`` if given; :class:`ScenarioError`
    naming ``field``."""
    if isinstance(value, bool) or value is None:
        raise ScenarioError(field, f"expected a number, got {value!r}")
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        if len(value) > _MAX_EXPR:
            raise ScenarioError(field, f"cannot read {shown!r} as a number (longer than {_MAX_EXPR} characters)")
        try:
            v = _eval_expr(ast.parse(value, mode="eval"))
        except (SyntaxError, ValueError, ZeroDivisionError, OverflowError, TypeError) as exc:
            raise ScenarioError(field, f"cannot read {shown!r} as a number ({exc})") from None
        except (RecursionError, MemoryError):
            raise ScenarioError(field, f"cannot read {shown!r} as a number (nested too deeply)") from None
    elif isinstance(value, (int, float)):
        try:
            v = float(value)
        except OverflowError:
            raise ScenarioError(field, "must be finite, got an integer beyond the float range") from None
    else:
        raise ScenarioError(field, f"expected a number, got {type(value).__name__}")
    if not math.isfinite(v):
        raise ScenarioError(field, f"must be finite, got {v}")
    if v and not MIN_MAGNITUDE <= abs(v) <= MAX_MAGNITUDE:  # squares and cubes of it stay finite and nonzero
        raise ScenarioError(field, f"must be 0 or of magnitude {MIN_MAGNITUDE:g}..{MAX_MAGNITUDE:g}, got {v:g}")
    if positive and v <= 0:
        raise ScenarioError(field, f"must be > 0, got {v}")
    if nonneg and v < 0:
        raise ScenarioError(field, f"must be >= 0, got {v}")
    if integer and v != int(v):
        raise ScenarioError(field, f"must be an integer, got {v}")
    if maximum is not None and v > maximum:
        raise ScenarioError(field, f"must be <= {maximum:g}, got {v:g}")
    return v


def integer(value: Any, field: str, *, positive: bool = False, nonneg: bool = False,
            maximum: int | None = None) -> int:
    """:func:`number` that must be integral, as an ``int``."""
    return int(number(value, field, positive=positive, nonneg=nonneg, integer=True, maximum=maximum))


def numbers(value: Any, field: str, length: int | None = None) -> list[float]:
    """A list of numbers (a single number is a list of one), optionally of a given length."""
    if isinstance(value, (int, float, str)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(field, f"expected a list of numbers, got {value!r}")
    out = [number(v, f"{field}[{i}]") for i, v in enumerate(value)]
    if length is not None and len(out) != length:
        raise ScenarioError(field, f"expected {length} numbers, got {len(out)}")
    return out


def section(d: Mapping[str, Any], key: str, field: str, *, required: bool = True,
            default: Any = None) -> Any:
    """``d[key]``; a missing required key is an error naming ``field.key``."""
    if not isinstance(d, Mapping):
        raise ScenarioError(field, f"expected a mapping, got {type(d).__name__}")
    if key not in d:
        if required:
            raise ScenarioError(f"{field}.{key}" if field else key, "missing")
        return copy.deepcopy(default)
    return d[key]


def check_keys(d: Mapping[str, Any], allowed: Iterable[str], field: str) -> None:
    """Every key of ``d`` is in ``allowed``; else an error naming the unknown field."""
    if not isinstance(d, Mapping):
        raise ScenarioError(field, f"expected a mapping, got {type(d).__name__}")
    allowed = set(allowed)
    for k in d:
        if k not in allowed:
            raise ScenarioError(f"{field}.{k}" if field else str(k), f"unknown field (allowed: {sorted(allowed)})")


def flag(d: Mapping[str, Any], key: str, default: bool, field: str) -> bool:
    """A true/false field ``d[key]`` (``default`` when absent)."""
    v = d.get(key, default)
    if not isinstance(v, bool):
        raise ScenarioError(f"{field}.{key}", f"expected true or false, got {v!r}")
    return v


def choice(d: Mapping[str, Any], key: str, default: str, allowed: Iterable[str], field: str) -> str:
    """A field ``d[key]`` that must be one of ``allowed`` (``default`` when absent)."""
    allowed = tuple(allowed)
    v = d.get(key, default)
    if v not in allowed:
        raise ScenarioError(f"{field}.{key}", f"must be one of {list(allowed)}, got {v!r}")
    return str(v)
