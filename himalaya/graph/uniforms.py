"""A pass's non-structural Params as a std140 uniform block, generated from the model.

A pass type that sets ``uniform_params`` gets one more set-2 binding after its slots, the
block ``u_params`` declared by ``shaders/common/params/TYPE.glsl`` (generated here and
checked by a test), at binding ``PARAMS_BINDING`` (a define the pipeline build adds).
A parameter change rewrites the block; nothing is re-recorded. Field types: float ->
float, int -> int, bool -> uint, a Literal of strings -> uint (the choice's index, with
a ``TYPE_FIELD_CHOICE`` macro per choice), a tuple of 2-4 floats -> vec2-vec4. A member
whose name GLSL reserves (``sample``) gets a ``_`` after it.

Run ``python -m himalaya.graph.uniforms`` to write the headers of every registered pass.
"""

from __future__ import annotations

import sys
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

import numpy as np

from himalaya.graph.pass_api import Pass, PassParams

HEADER_DIR = "common/params"  # relative to shaders/


# Words GLSL reserves that make good parameter names: such a member is NAME_ in GLSL.
GLSL_RESERVED = frozenset({
    "sample", "input", "output", "filter", "common", "partition", "active", "patch",
    "precise", "shared", "smooth", "flat", "centroid", "invariant", "buffer", "coherent",
    "volatile", "restrict", "readonly", "writeonly", "subroutine", "attribute", "varying",
    "noperspective", "uniform", "layout", "discard", "lowp", "mediump", "highp",
    "precision", "struct", "union", "enum", "typedef", "template", "this", "resource",
    "goto", "inline", "noinline", "public", "static", "extern", "external", "interface",
    "long", "short", "double", "half", "fixed", "unsigned", "superp", "cast", "namespace",
    "using", "sizeof", "row_major", "texture", "image", "sampler", "in", "out", "inout",
})


@dataclass(frozen=True)
class Field:
    name: str
    glsl: str  # float, int, uint, vec2..vec4
    offset: int
    size: int
    choices: tuple[str, ...] = ()  # a Literal's values, by index

    @property
    def member(self) -> str:
        """The block member's name in GLSL: the parameter's, with ``_`` after a reserved
        word (``sample`` is ``u_params.sample_``)."""
        return f"{self.name}_" if self.name in GLSL_RESERVED else self.name


_SCALARS = {float: ("float", "<f4"), int: ("int", "<i4"), bool: ("uint", "<u4")}
_VECTORS = {2: ("vec2", 8), 3: ("vec3", 16), 4: ("vec4", 16)}


def _unwrap(annotation: Any) -> Any:
    origin = get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return annotation


def fields(params: type[PassParams]) -> tuple[Field, ...]:
    """The block's members in declaration order, std140 offsets; structural parameters
    (they change the graph, not uniforms) are left out."""
    structural = set(params.structural_fields())
    out: list[Field] = []
    offset = 0
    for name, info in params.model_fields.items():
        if name in structural:
            continue
        t = _unwrap(info.annotation)
        choices: tuple[str, ...] = ()
        if get_origin(t) is Literal:
            glsl, size, align = "uint", 4, 4
            choices = tuple(str(c) for c in get_args(t))
        elif get_origin(t) is tuple:
            args = get_args(t)
            if len(args) not in _VECTORS or not all(a is float for a in args):
                raise TypeError(f"{params.__qualname__}.{name}: tuples of 2-4 floats only")
            glsl, align = _VECTORS[len(args)]
            size = 4 * len(args)
        elif t in _SCALARS:
            glsl, size, align = _SCALARS[t][0], 4, 4
        else:
            raise TypeError(f"{params.__qualname__}.{name}: {t!r} has no uniform type")
        offset = -(-offset // align) * align
        out.append(Field(name, glsl, offset, size, choices))
        offset += size
    return tuple(out)


def block_size(params: type[PassParams]) -> int:
    fs = fields(params)
    end = max((f.offset + f.size for f in fs), default=0)
    return max(16, -(-end // 16) * 16)


def pack(params: PassParams) -> bytes:
    """The block's bytes for these parameter values."""
    cls = type(params)
    data = bytearray(block_size(cls))
    for f in fields(cls):
        value = getattr(params, f.name)
        if f.choices:
            arr = np.array([f.choices.index(str(value))], "<u4")
        elif f.glsl == "uint":
            arr = np.array([int(bool(value))], "<u4")
        elif f.glsl == "int":
            arr = np.array([value], "<i4")
        else:
            arr = np.asarray(value, "<f4").reshape(-1)
        data[f.offset : f.offset + f.size] = arr.tobytes()
    return bytes(data)


def header_text(type_name: str, cls: type[Pass]) -> str:
    macro = type_name.upper()
    lines = [
        f"// The uniform parameters of pass type '{type_name}' ({cls.__module__}."
        f"{cls.__qualname__}.Params),",
        "// generated by himalaya.graph.uniforms: edit the Params model, then run",
        "// python -m himalaya.graph.uniforms (a test checks this file is current).",
        f"#ifndef PARAMS_{macro}_GLSL",
        f"#define PARAMS_{macro}_GLSL",
        "",
    ]
    for f in fields(cls.Params):
        for i, choice in enumerate(f.choices):
            lines.append(f"#define {macro}_{f.name.upper()}_{choice.upper()} {i}u")
    lines.append("")
    lines.append("layout(set = 2, binding = PARAMS_BINDING, std140) uniform Params {")
    for f in fields(cls.Params):
        unit = (cls.Params.model_fields[f.name].json_schema_extra or {}).get("unit", "")
        note = f"  // {unit}" if unit else ""
        lines.append(f"    {f.glsl} {f.member};{note}")
    lines += ["} u_params;", "", "#endif", ""]
    return "\n".join(lines)


def header_path(shader_root: Path, type_name: str) -> Path:
    return shader_root / HEADER_DIR / f"{type_name}.glsl"


def write_headers(shader_root: Path, registry: Any = None) -> list[Path]:
    """Write the header of every registered pass type with ``uniform_params``."""
    from himalaya.graph.registry import REGISTRY

    registry = registry or REGISTRY
    written = []
    for name in registry.names():
        cls = registry.get(name)
        if cls is not None and cls.uniform_params:
            path = header_path(shader_root, name)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(header_text(name, cls))
            written.append(path)
    return written


if __name__ == "__main__":
    from himalaya.rhi.shaders import default_shader_root

    for p in write_headers(default_shader_root()):
        print(f"wrote {p}", file=sys.stderr)
