"""`when:` expressions: a small, safe boolean language over features and settings.

Grammar is Python's expression syntax restricted to: names of features (true when
present), ``settings.NAME``, literals, ``not``/``and``/``or``, comparisons.
Example: ``alpha_mask and settings.msaa > 1``.
"""

from __future__ import annotations

import ast
import operator
import warnings
from collections.abc import Mapping
from typing import Any

from himalaya.graph.features import FEATURES

_ALLOWED = (
    ast.Expression, ast.BoolOp, ast.And, ast.Or, ast.UnaryOp, ast.Not, ast.Compare,
    ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.Name, ast.Load,
    ast.Constant, ast.Attribute,
)


_COMPARE = {
    ast.Eq: operator.eq, ast.NotEq: operator.ne, ast.Lt: operator.lt,
    ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge,
}


class ExpressionError(ValueError):
    pass


MAX_EXPRESSION = 1000  # characters: a condition on features and settings, not a program


def parse_when(text: str, settings: Mapping[str, Any]) -> ast.Expression:
    """Parse and check an expression; unknown names are errors, found before any scene."""
    if len(text) > MAX_EXPRESSION:
        raise ExpressionError(f"a when: expression is at most {MAX_EXPRESSION} characters, "
                              f"not {len(text)}")
    try:
        # Python's own warnings ("invalid decimal literal" for 1and) are errors here
        with warnings.catch_warnings():
            warnings.simplefilter("error", SyntaxWarning)
            tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"invalid expression '{text}': {exc.msg}") from None
    except SyntaxWarning as exc:
        raise ExpressionError(f"invalid expression '{text}': {exc}") from None
    except (RecursionError, MemoryError):
        raise ExpressionError("the when: expression is nested too deeply") from None
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED):
            raise ExpressionError(
                f"'{ast.unparse(node)}' is not allowed in a when: expression "
                "(use feature names, settings.NAME, literals, not/and/or and comparisons)"
            )
        if isinstance(node, ast.Attribute):
            if not (isinstance(node.value, ast.Name) and node.value.id == "settings"):
                raise ExpressionError(f"'{ast.unparse(node)}': only settings.NAME is allowed")
            if node.attr not in settings:
                known = ", ".join(sorted(settings)) or "none"
                raise ExpressionError(f"unknown setting '{node.attr}' (settings: {known})")
        elif isinstance(node, ast.Name) and node.id != "settings" and node.id not in FEATURES:
            raise ExpressionError(
                f"unknown feature '{node.id}' (features: {', '.join(sorted(FEATURES))})"
            )
    return tree


def evaluate(tree: ast.Expression, features: frozenset[str], settings: Mapping[str, Any]) -> bool:
    def ev(node: ast.AST) -> Any:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.BoolOp):
            values = (ev(v) for v in node.values)
            return all(values) if isinstance(node.op, ast.And) else any(values)
        if isinstance(node, ast.UnaryOp):
            return not ev(node.operand)
        if isinstance(node, ast.Compare):
            left = ev(node.left)
            for op, comp in zip(node.ops, node.comparators, strict=True):
                right = ev(comp)
                try:
                    ok = _COMPARE[type(op)](left, right)
                except TypeError:
                    raise ExpressionError(f"cannot compare {left!r} with {right!r}") from None
                if not ok:
                    return False
                left = right
            return True
        if isinstance(node, ast.Attribute):
            return settings[node.attr]
        if isinstance(node, ast.Name):
            return node.id in features
        if isinstance(node, ast.Constant):
            return node.value
        raise ExpressionError(f"cannot evaluate {ast.dump(node)}")

    return bool(ev(tree))
