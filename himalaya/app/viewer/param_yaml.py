"""Saving a pass's parameters into its pipeline file and reading what the file says, for
the viewer's "save to YAML" and "reset to YAML": only the changed values' text is
replaced, so comments, order and flow/block style of everything else stay as they were.
"""

from __future__ import annotations

import enum
import os
import tempfile
from collections.abc import Mapping
from io import StringIO
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from ruamel.yaml import YAML
from ruamel.yaml.nodes import CollectionNode, MappingNode, Node, ScalarNode

from himalaya.graph.pass_api import PassParams
from himalaya.graph.registry import REGISTRY
from himalaya.graph.schema import load_pipeline, parse_pipeline


def yaml_params(path: str | Path, pass_name: str) -> dict[str, Any]:
    """The ``params:`` pass ``pass_name`` has in the pipeline file now (for "reset")."""
    doc = load_pipeline(path)
    if pass_name not in doc.spec.passes:
        raise KeyError(f"{path}: no pass named '{pass_name}'")
    return dict(doc.spec.passes[pass_name].params)


def save_params_to_yaml(path: str | Path, pass_name: str, values: Mapping[str, Any]) -> bool:
    """Write ``values`` into pass ``pass_name``'s ``params:`` in the pipeline file.

    A value is written if the file already names it or if it differs from the model's
    default, so saving every field does not fill the file with defaults. Only the text of
    the changed values is replaced (located by ruamel.yaml's round-trip composer); every
    other byte, comments and flow/block style included, stays as it was. The new file is
    checked to load with these params, then replaces the old one atomically.
    Returns False when the file already said all that (nothing written).
    """
    path = Path(path)
    with path.open(encoding="utf-8", newline="") as f:  # CRLF files stay CRLF
        text = f.read()
    pass_node, params_node, type_name = _locate(text, path, pass_name)
    params_cls = _params_class(type_name, path, pass_name)
    existing = plain(_file_params(text, pass_name))
    wanted = dict(existing)
    for name, value in values.items():
        value = plain(value)
        info = params_cls.model_fields.get(name)
        if name in existing or info is None or value != plain(info.default):
            wanted[name] = value  # unknown names stay in, for the model to refuse
    if wanted == existing:
        return False
    try:
        params_cls.model_validate(wanted)
    except ValidationError as exc:
        raise ValueError(f"{path}: pass '{pass_name}': invalid params: {exc}") from exc
    new_text = _edit(text, pass_name, pass_node, params_node, existing, wanted)
    if plain(parse_pipeline(new_text, str(path)).spec.passes[pass_name].params) != wanted:
        raise RuntimeError(f"{path}: editing pass '{pass_name}' did not give its params")
    _write_atomically(path, new_text)
    return True


def _locate(text: str, path: Path, pass_name: str) -> tuple[MappingNode, Node | None, str]:
    """The pass's mapping node, its ``params`` value node (None: absent) and its type."""
    root = YAML(typ="rt").compose(text)
    passes = _child(root, "passes")
    pass_node = _child(passes, pass_name) if isinstance(passes, MappingNode) else None
    if not isinstance(pass_node, MappingNode):
        raise KeyError(f"{path}: no pass named '{pass_name}'")
    type_node = _child(pass_node, "type")
    if not isinstance(type_node, ScalarNode):
        raise ValueError(f"{path}: pass '{pass_name}' has no type")
    return pass_node, _child(pass_node, "params"), str(type_node.value)


def _params_class(type_name: str, path: Path, pass_name: str) -> type[PassParams]:
    cls = REGISTRY.get(type_name)
    if cls is None:
        raise ValueError(f"{path}: pass '{pass_name}' has unknown type '{type_name}'")
    return cls.Params


def _child(node: Node | None, key: str) -> Node | None:
    if not isinstance(node, MappingNode):
        return None
    for k, v in node.value:
        if isinstance(k, ScalarNode) and k.value == key:
            return v
    return None


def _file_params(text: str, pass_name: str) -> dict[str, Any]:
    params = YAML(typ="safe").load(text)["passes"][pass_name].get("params")
    if params is None:
        return {}
    if not isinstance(params, dict):
        raise ValueError(f"pass '{pass_name}': params must be a mapping")
    return params


def _is_null(node: Node) -> bool:
    return isinstance(node, ScalarNode) and node.tag.endswith(":null")


def _edit(text: str, pass_name: str, pass_node: MappingNode, params_node: Node | None,
          existing: dict[str, Any], wanted: dict[str, Any]) -> str:
    """Splice the changes into ``text``, from the end backwards so earlier offsets hold."""
    added = {k: v for k, v in wanted.items() if k not in existing}
    if params_node is None or _is_null(params_node):
        return _add_params(text, pass_node, params_node, wanted)
    assert isinstance(params_node, MappingNode)
    edits: list[tuple[int, int, str]] = []
    for key, value_node in params_node.value:
        name = key.value
        if name in wanted and wanted[name] != existing.get(name):
            if isinstance(value_node, CollectionNode) and not value_node.flow_style:
                return _round_trip_edit(text, pass_name, wanted)  # a block collection
            edits.append((value_node.start_mark.index, value_node.end_mark.index,
                          flow_yaml(wanted[name])))
    if added:
        last = params_node.value[-1][1] if params_node.value else None
        if isinstance(last, CollectionNode) and not last.flow_style:
            return _round_trip_edit(text, pass_name, wanted)  # its end is not marked exactly
        edits.append(_insertion(text, params_node, added))
    for start, end, new in sorted(edits, reverse=True):
        text = text[:start] + new + text[end:]
    return text


def _insertion(text: str, mapping: MappingNode, added: dict[str, Any]) -> tuple[int, int, str]:
    """Where and what to insert for new keys of ``mapping``, in its own style."""
    pairs = [f"{k}: {flow_yaml(v)}" for k, v in added.items()]
    if mapping.flow_style:
        if not mapping.value:  # "{}": right after the brace
            at_ = mapping.start_mark.index + 1
            return at_, at_, ", ".join(pairs)
        at_ = mapping.value[-1][1].end_mark.index
        return at_, at_, "".join(f", {p}" for p in pairs)
    indent = " " * mapping.value[0][0].start_mark.column
    at_ = _line_end(text, mapping.value[-1][1].end_mark.index)
    return at_, at_, "".join(f"{_newline(text)}{indent}{p}" for p in pairs)


def _add_params(text: str, pass_node: MappingNode, null_node: Node | None,
                wanted: dict[str, Any]) -> str:
    """A pass without ``params:`` gets ``params: {...}`` after its ``type``/``when``."""
    flow = flow_yaml(wanted)
    if null_node is not None:
        # "params:" with nothing after it: the empty value's mark is the next token's, so
        # write right after the key's colon instead.
        key = next(k for k, v in pass_node.value if v is null_node)
        at_ = text.index(":", key.end_mark.index) + 1
        return text[:at_] + f" {flow}" + text[at_:]
    anchors = [(k, v) for k, v in pass_node.value if k.value in ("type", "when")]
    key, value = max(anchors, key=lambda kv: kv[1].end_mark.index)
    if pass_node.flow_style:
        at_ = value.end_mark.index
        return text[:at_] + f", params: {flow}" + text[at_:]
    at_ = _line_end(text, value.end_mark.index)
    line = f"{_newline(text)}{' ' * key.start_mark.column}params: {flow}"
    return text[:at_] + line + text[at_:]


def _line_end(text: str, index: int) -> int:
    """The end of the line holding ``index`` (before its line break): past a trailing
    comment."""
    newline = text.find("\n", index)
    if newline < 0:
        return len(text)
    return newline - 1 if newline > 0 and text[newline - 1] == "\r" else newline


def _newline(text: str) -> str:
    return "\r\n" if "\r\n" in text else "\n"


def _round_trip_edit(text: str, pass_name: str, wanted: dict[str, Any]) -> str:
    """Fallback for a value written as a block collection, whose end the composer does not
    mark exactly: a ruamel round trip, which keeps comments and order but may re-wrap long
    flow collections elsewhere."""
    yaml = YAML(typ="rt")
    yaml.width = 4096
    yaml.preserve_quotes = True
    data = yaml.load(text)
    params = data["passes"][pass_name]["params"]
    for k, v in wanted.items():
        params[k] = v
    buf = StringIO()
    yaml.dump(data, buf)
    return buf.getvalue()


def plain(value: Any) -> Any:
    """A value as YAML holds it: lists for tuples, enum values, Python scalars."""
    if isinstance(value, enum.Enum):
        return plain(value.value)
    if isinstance(value, tuple | list):
        return [plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if hasattr(value, "item") and not isinstance(value, str | bytes):
        return value.item()  # numpy scalars
    return value


def flow_yaml(value: Any) -> str:
    """``value`` as one line of flow-style YAML, as ruamel would write it."""
    yaml = YAML(typ="rt")
    yaml.default_flow_style = True
    yaml.width = 1 << 30  # one line, whatever its length
    buf = StringIO()
    # Inside a mapping: in a flow list ruamel writes a one-pair map without its braces.
    yaml.dump({"v": plain(value)}, buf)
    return buf.getvalue().strip()[len("{v: "):-1]


def _write_atomically(path: Path, text: str) -> None:
    """Write a temporary file next to ``path``, then rename it over: a reader (the viewer's
    file watcher) sees the old file or the new one, never half of one."""
    mode = path.stat().st_mode & 0o777
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise

