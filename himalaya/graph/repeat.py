"""Passes repeated over an index: one YAML entry for every level of a chain.

```yaml
down:
  type: downsample
  repeat: {m: [1, "settings.mips - 1"]}      # m = 1, 2, ..., mips - 1 (inclusive)
  reads: {src: "chain@mip{m - 1}"}
  writes: {dst: "chain@mip{m}"}
```

becomes the passes ``down_1``, ``down_2``, ... in the template's place (``[last, first]``
counts down), each with ``{...}``
in its wiring replaced by the value of the integer expression inside (the index, integer
literals, ``settings.NAME``, ``+ - * //``); a parameter whose whole value is ``"{...}"``
takes the number. The bounds may be such expressions too, so the chain's length can
follow a setting; and any pass may use ``{settings.NAME ...}`` the same way. Errors in
an expanded pass point at the template's lines.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Mapping
from typing import Any

from himalaya.graph.errors import GraphError
from himalaya.graph.schema import NAME, PassSpec, PipelineDoc
from himalaya.graph.yaml_source import YamlSource

MAX_REPEAT = 256  # copies of one pass
_FIELD = re.compile(r"\{([^{}]*)\}")
_OPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
        ast.Mult: lambda a, b: a * b, ast.FloorDiv: lambda a, b: a // b}


def evaluate(text: str, names: Mapping[str, int], settings: Mapping[str, Any]) -> int:
    """An integer expression over ``names``, literals and ``settings.X``; ValueError."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise ValueError(f"'{text}' is not an integer expression") from None

    def ev(node: ast.AST) -> int:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and type(node.value) is int:
            return node.value
        if isinstance(node, ast.Name):
            if node.id not in names:
                raise ValueError(f"unknown name '{node.id}' in '{text}' "
                                 f"(known: {', '.join(names) or 'none'}, settings.NAME)")
            return names[node.id]
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id == "settings":
            value = settings.get(node.attr)
            if type(value) is not int:
                raise ValueError(f"settings.{node.attr} is {value!r}, not an integer")
            return value
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            right = ev(node.right)
            if isinstance(node.op, ast.FloorDiv) and right == 0:
                raise ValueError(f"division by zero in '{text}'")
            return _OPS[type(node.op)](ev(node.left), right)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -ev(node.operand)
        raise ValueError(f"'{text}': only integers, names, settings.NAME and + - * // "
                         "are allowed")

    return ev(tree)


def _bound(value: int | str, settings: Mapping[str, Any]) -> int:
    return value if isinstance(value, int) else evaluate(value, {}, settings)


def _fill(text: str, names: Mapping[str, int], settings: Mapping[str, Any]) -> str:
    return _FIELD.sub(lambda m: str(evaluate(m.group(1), names, settings)), text)


def _has_fields(p: PassSpec) -> bool:
    """Whether a pass's wiring or a parameter holds a {...} to fill in."""
    texts = [*p.reads.values(), *p.writes.values()]
    return any(_FIELD.search(t) for t in texts) or any(
        isinstance(v, str) and _FIELD.fullmatch(v) for v in p.params.values())


def _filled(p: PassSpec, names: Mapping[str, int], settings: Mapping[str, Any]) -> PassSpec:
    reads = {k: _fill(v, names, settings) for k, v in p.reads.items()}
    writes = {k: _fill(v, names, settings) for k, v in p.writes.items()}
    params = {k: (evaluate(v[1:-1], names, settings)
                  if isinstance(v, str) and _FIELD.fullmatch(v) else v)
              for k, v in p.params.items()}
    return p.model_copy(update={"reads": reads, "writes": writes, "params": params,
                                "repeat": None})


def expand(doc: PipelineDoc, settings: Mapping[str, Any]) -> PipelineDoc:
    """The document with every repeated pass replaced by its copies (itself when none)."""
    spec = doc.spec
    if not any(p.repeat or _has_fields(p) for p in spec.passes.values()):
        return doc
    passes: dict[str, PassSpec] = {}
    lines = dict(doc.source.lines)
    for name, p in spec.passes.items():
        if not p.repeat:
            try:
                passes[name] = _filled(p, {}, settings) if _has_fields(p) else p
            except ValueError as exc:
                raise doc.error(("passes", name), str(exc)) from None
            continue
        loc = ("passes", name, "repeat")
        if len(p.repeat) != 1:
            raise doc.error(loc, "repeat takes one index: {NAME: [first, last]}")
        (var, (first, last)), = p.repeat.items()
        if not NAME.match(var) or var == "settings":
            raise doc.error(loc, f"'{var}' is not a valid index name")
        try:
            lo, hi = _bound(first, settings), _bound(last, settings)
        except ValueError as exc:
            raise doc.error(loc, str(exc)) from None
        # [first, last] counts down when first > last (an upsample chain runs back up)
        values = range(lo, hi + 1) if lo <= hi else range(lo, hi - 1, -1)
        if len(values) > MAX_REPEAT:
            raise doc.error(loc, f"repeats {len(values)} times; at most {MAX_REPEAT}")
        for i in values:
            copy_name = f"{name}_{i}"
            if copy_name in spec.passes:
                raise doc.error(loc, f"its copy '{copy_name}' has the name of another pass")
            try:
                passes[copy_name] = _filled(p, {var: i}, settings)
            except ValueError as exc:
                raise doc.error(("passes", name), f"{var} = {i}: {exc}") from None
            # an error in a copy names the template's lines
            prefix = ("passes", name)
            for key, line in doc.source.lines.items():
                if key[:2] == prefix:
                    lines[("passes", copy_name, *key[2:])] = line
    if len(passes) > 1024:
        raise GraphError(f"repeat makes {len(passes)} passes; a pipeline has at most 1024",
                         file=doc.file)
    source = YamlSource(doc.source.file, doc.source.text, doc.source.data, lines)
    return PipelineDoc(spec.model_copy(update={"passes": passes}), source, doc.content_hash)
