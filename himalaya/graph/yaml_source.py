"""YAML loading that remembers where every key and item came from (1-based lines)."""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import MarkedYAMLError

from himalaya.graph.errors import GraphError

Loc = tuple[str | int, ...]


@dataclass
class YamlSource:
    file: str
    text: str
    data: Any
    lines: dict[Loc, int] = field(default_factory=dict)

    def line_of(self, loc: Loc) -> int | None:
        """The line of ``loc``, or of its nearest enclosing element that has one."""
        loc = tuple(loc)
        while loc:
            if loc in self.lines:
                return self.lines[loc]
            loc = loc[:-1]
        return self.lines.get((), 1)

    def error(self, loc: Loc, message: str) -> GraphError:
        return GraphError(message, file=self.file, line=self.line_of(loc), field=dotted(loc))


def dotted(loc: Loc) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _plain(node: Any, loc: Loc, lines: dict[Loc, int]) -> Any:
    if isinstance(node, CommentedMap):
        out = {}
        for key, value in node.items():
            child = (*loc, str(key))
            with contextlib.suppress(KeyError, TypeError):
                lines[child] = node.lc.key(key)[0] + 1
            out[str(key)] = _plain(value, child, lines)
        return out
    if isinstance(node, CommentedSeq):
        items = []
        for i, value in enumerate(node):
            child = (*loc, i)
            with contextlib.suppress(KeyError, TypeError):
                lines[child] = node.lc.item(i)[0] + 1
            items.append(_plain(value, child, lines))
        return items
    if isinstance(node, str):
        return str(node)
    return node


def load_yaml(text: str, file: str) -> YamlSource:
    yaml = YAML(typ="rt")
    try:
        node = yaml.load(text)
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        problem = exc.problem or exc.context or "invalid YAML"
        raise GraphError(f"YAML syntax error: {problem}", file=file, line=line) from None
    except Exception as exc:  # ruamel raises a few unmarked errors (duplicate keys, tabs)
        raise GraphError(f"YAML error: {exc}", file=file) from None
    lines: dict[Loc, int] = {(): 1}
    if isinstance(node, CommentedMap | CommentedSeq):
        lines[()] = node.lc.line + 1
    return YamlSource(file, text, _plain(node, (), lines), lines)


def load_yaml_file(path: str | Path) -> YamlSource:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise GraphError(f"cannot read pipeline file: {exc.strerror}", file=str(path)) from None
    return load_yaml(text, str(path))
