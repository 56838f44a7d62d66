"""What a SPIR-V module binds, read by SPIRV-Cross (``spirv-cross --reflect``).

Only what the graph checks: the descriptor bindings (set, binding, name, the descriptor
kind they need) and the size of the push-constant block. Results are cached in memory by
the module's hash; without the ``spirv-cross`` tool reflection is unavailable and
``reflect`` returns None (``himalaya doctor`` and the setup scripts install it).
"""

from __future__ import annotations

import functools
import hashlib
import json
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

# reflection section -> the descriptor kind of himalaya.graph.slots.DESCRIPTOR_KIND
_SECTIONS = {
    "textures": "sampled",
    "images": "storage_image",
    "ubos": "uniform_buffer",
    "ssbos": "storage_buffer",
    "acceleration_structures": "acceleration_structure",
    "separate_images": "sampled_image",
    "separate_samplers": "sampler",
}
_SCALAR = {"float": 4, "int": 4, "uint": 4, "bool": 4, "double": 8, "int64_t": 8,
           "uint64_t": 8, "float16_t": 2, "int16_t": 2, "uint16_t": 2}


@dataclass(frozen=True)
class Binding:
    set: int
    binding: int
    name: str
    kind: str  # sampled | storage_image | uniform_buffer | storage_buffer | ...
    type: str  # as GLSL spells it: sampler2D, image2DArray, or the block's name


@dataclass(frozen=True)
class Reflection:
    bindings: tuple[Binding, ...]
    push_constant_size: int  # bytes; 0: no push-constant block


@functools.cache
def tool() -> str | None:
    return shutil.which("spirv-cross")


_CACHE: dict[bytes, Reflection] = {}


def reflect(spirv: bytes) -> Reflection | None:
    exe = tool()
    if exe is None:
        return None
    key = hashlib.sha256(spirv).digest()
    cached = _CACHE.get(key)
    if cached is not None:
        return cached
    with tempfile.TemporaryDirectory(prefix="himalaya-reflect-") as tmp:
        path = Path(tmp) / "module.spv"
        path.write_bytes(spirv)
        out = subprocess.run([exe, str(path), "--reflect"], capture_output=True, text=True,
                             check=True)
    result = parse(json.loads(out.stdout))
    _CACHE[key] = result
    return result


def parse(data: dict[str, Any]) -> Reflection:
    """A reflection from ``spirv-cross --reflect``'s JSON."""
    types = data.get("types", {})
    bindings = []
    for section, kind in _SECTIONS.items():
        for b in data.get(section, []):
            type_name = b.get("type", "")
            if type_name in types:
                type_name = types[type_name].get("name", type_name)
            bindings.append(Binding(int(b.get("set", 0)), int(b.get("binding", 0)),
                                    b.get("name", ""), kind, type_name))
    push = 0
    for block in data.get("push_constants", []):
        push = max(push, _struct_size(types, block["type"]))
    bindings.sort(key=lambda b: (b.set, b.binding))
    return Reflection(tuple(bindings), push)


def _type_size(types: dict[str, Any], member: dict[str, Any]) -> int:
    """Bytes one member spans: scalars, vectors, matrices, arrays and nested blocks."""
    t = member["type"]
    if member.get("physical_pointer"):
        size = 8  # a buffer reference: a device address, whatever it points to
    elif t in types:
        size = _struct_size(types, t)
    else:
        base = t.rstrip("0123456789x")
        scalar = _SCALAR.get({"vec": "float", "ivec": "int", "uvec": "uint", "bvec": "bool",
                              "dvec": "double", "mat": "float", "dmat": "double"}.get(base, base),
                             4)
        dims = t[len(base):]
        if base in ("mat", "dmat"):
            cols, _, rows = dims.partition("x")
            rows = rows or cols
            # columns padded to vec4 in std140 and std430 push constants alike for vec3
            size = int(cols) * scalar * (4 if int(rows) == 3 else int(rows))
        else:
            size = scalar * (int(dims) if dims else 1)
    stride = member.get("array_stride", size)
    for n in member.get("array", []):
        size = stride * max(int(n), 1)
    return size


def _struct_size(types: dict[str, Any], name: str) -> int:
    members = types[name].get("members", [])
    return max((m.get("offset", 0) + _type_size(types, m) for m in members), default=0)
