"""A pass's shaders against its declaration, when its pipelines are built: every set-2
binding a shader uses must be a slot of the pass, of the descriptor kind the slot binds
and, for images, named after it (``u_SLOT`` or ``SLOT``), and the
push-constant block must fit what the pass declared. A mismatch is a GraphError naming the
pass, the slot and the shader's line, instead of garbage or a validation message later."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from himalaya.graph.errors import GraphError
from himalaya.rhi.push_descriptors import PASS_SET
from himalaya.rhi.reflection import Binding, reflect

_KIND_WORDS = {
    "sampled": "a sampled image",
    "storage_image": "a storage image",
    "uniform_buffer": "a uniform buffer",
    "storage_buffer": "a storage buffer",
    "acceleration_structure": "an acceleration structure",
    "sampled_image": "a separate sampled image",
    "sampler": "a sampler",
}


def _line_of(source: Path, b: Binding) -> int | None:
    """The line that declares set 2, binding ``b.binding`` (or, failing that, names it)."""
    try:
        lines = source.read_text().splitlines()
    except OSError:
        return None
    decl = re.compile(rf"set\s*=\s*(?:{PASS_SET}|PASS_SET)\s*,\s*binding\s*=\s*{b.binding}\b")
    for i, line in enumerate(lines, 1):
        if decl.search(line):
            return i
    named = re.compile(rf"\b{re.escape(b.name)}\b")
    for i, line in enumerate(lines, 1):
        if ("uniform" in line or "buffer" in line) and named.search(line):
            return i
    return None


def _declared_name(source: Path, line: int | None) -> str | None:
    """The variable a declaration line names (optimized SPIR-V may have lost it)."""
    if line is None:
        return None
    try:
        text = source.read_text().splitlines()[line - 1]
    except (OSError, IndexError):
        return None
    found = re.findall(r"(\w+)\s*(?:\[[^\]]*\])?\s*;", text.split("//")[0])
    return found[-1] if found else None


def _name_of(b: Binding, source: Path, line: int | None) -> str:
    """The binding's name, from the source where optimized SPIR-V lost it (_123)."""
    if re.fullmatch(r"_\d+(_\d+)*", b.name):
        return _declared_name(source, line) or b.name
    return b.name


def _names_slot(name: str, slot: str) -> bool:
    n = name.lower()
    return n in (slot, f"u_{slot}") or n.removeprefix("u_") == slot


def check_interface(
    pass_name: str,
    pass_type: str,
    shaders: Sequence[tuple[str, Path, bytes]],
    kinds: Sequence[str],
    slots: Sequence[str],
    push_constant_size: int,
) -> None:
    """``shaders``: (as shown to users, resolved path, SPIR-V) of each stage; ``kinds``
    and ``slots``: the descriptor kind and slot name of each set-2 binding, in order."""
    where = f"pass '{pass_name}' (type {pass_type})"
    for shown, source, spirv in shaders:
        info = reflect(spirv)
        if info is None:
            return  # no spirv-cross: nothing to check with
        for b in info.bindings:
            if b.set != PASS_SET:
                continue
            line = _line_of(source, b)
            name = _name_of(b, source, line)
            if b.binding >= len(kinds):
                raise GraphError(
                    f"'{name}' is set {PASS_SET} binding {b.binding}, but {where} declares "
                    f"{len(kinds)} bound slot(s): {', '.join(slots) or 'none'}",
                    file=shown, line=line)
            kind, slot = kinds[b.binding], slots[b.binding]
            if kind != b.kind:
                raise GraphError(
                    f"'{name}' ({b.type}) is {_KIND_WORDS.get(b.kind, b.kind)}, but binding "
                    f"{b.binding} of {where} is slot '{slot}', {_KIND_WORDS.get(kind, kind)}",
                    file=shown, line=line)
            # buffer blocks often reach SPIR-V without their instance name: images only
            named = b.kind in ("sampled", "storage_image", "sampled_image")
            if named and not name.startswith("_") and not _names_slot(name, slot):
                raise GraphError(
                    f"'{name}' is binding {b.binding}, which {where} declares as slot "
                    f"'{slot}': name it u_{slot} (or fix the slot order)", file=shown,
                    line=line)
        if info.push_constant_size > push_constant_size:
            raise GraphError(
                f"the push-constant block is {info.push_constant_size} bytes but {where} "
                f"builds the pipeline with push_constant_size={push_constant_size}",
                file=shown)
