"""Shaders are checked against their pass's declaration when pipelines are built: a
binding of the wrong kind, beyond the slots, named after another slot, or a push-constant
block larger than declared is an error naming the pass, the slot and the shader's line."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import pytest

from himalaya.graph.errors import GraphError
from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import PassRegistry
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write
from himalaya.graph.state import CompileOptions
from himalaya.passes.examples.pattern import Pattern
from himalaya.rhi import reflection

pytestmark = pytest.mark.gpu
REG = PassRegistry()
REG.register("pattern", Pattern)


def _bad(type_name: str, slots: list[Slot], push: int = 8) -> None:
    class Bad(Pass):
        kind = "compute"
        side_effects = True  # kept without a consumer: its pipeline is what is tested

        @classmethod
        def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
            return slots

        def setup(self, setup: PassSetup) -> None:
            self.pipeline = setup.compute("tests/two_step.comp", push_constant_size=push)

        def record(self, rec: PassRecording) -> None:
            rec.bind(self.pipeline)

    REG.register(type_name, Bad)


OUT = ImageSpec("rgba16f")
# tests/two_step.comp binds u_src (sampled), u_scratch and u_out (storage), 4 push bytes
_bad("kind_mismatch", [storage_write("src", OUT), storage_write("scratch", OUT),
                       storage_write("out", OUT)], push=4)
_bad("too_few", [sampled("src"), storage_write("scratch", OUT)], push=4)
_bad("misnamed", [sampled("x"), storage_write("scratch", OUT), storage_write("out", OUT)],
     push=4)
_bad("small_push", [sampled("src"), storage_write("scratch", OUT), storage_write("out", OUT)],
     push=0)


def _build(ctx: Any, type_name: str) -> None:
    from himalaya.graph.executor import Executor

    slots = {s.name: s for s in REG.get(type_name).declare(PassParams(), {})}
    reads = {n: "p" for n, s in slots.items() if not s.writes}
    writes = {n: f"w_{n}" for n, s in slots.items() if s.writes}
    text = f"""
pipeline: bad
passes:
  p: {{type: pattern, writes: {{out: p}}}}
  bad: {{type: {type_name}, reads: {reads}, writes: {writes}}}
outputs: [p]
"""
    doc = parse_pipeline(text.replace("'", ""), "bad.yaml")
    with Executor(ctx, doc, CompileOptions(viewport=(8, 8)), registry=REG):
        pass


def test_spirv_cross_is_installed():
    assert reflection.tool() is not None, "spirv-cross is missing: run tools/setup_system.sh"


@pytest.mark.parametrize("type_name, phrases", [
    ("kind_mismatch", ["two_step.comp:5", "'u_src' (sampler2D) is a sampled image",
                       "slot 'src', a storage image"]),
    ("too_few", ["two_step.comp:7", "'u_out' is set 2 binding 2",
                 "declares 2 bound slot(s): src, scratch"]),
    ("misnamed", ["two_step.comp:5", "'u_src' is binding 0", "slot 'x': name it u_x"]),
    ("small_push", ["push-constant block is 4 bytes", "push_constant_size=0"]),
])
def test_interface_mismatch_is_an_error(vk_ctx, type_name, phrases):
    with pytest.raises(GraphError) as info:
        _build(vk_ctx, type_name)
    text = str(info.value)
    assert "pass 'bad'" in text and f"type {type_name}" in text, text
    for phrase in phrases:
        assert phrase in text, text


def test_push_constant_sizes_from_reflection():
    data = {
        "types": {"_1": {"name": "Push", "members": [
            {"name": "m", "type": "mat4", "offset": 0},
            {"name": "v", "type": "vec3", "offset": 64},
            {"name": "f", "type": "float", "offset": 76},
            {"name": "a", "type": "uint", "offset": 80, "array": [3], "array_stride": 4},
        ]}},
        "push_constants": [{"type": "_1", "name": "pc", "push_constant": True}],
        "textures": [{"type": "sampler2D", "name": "u_x", "set": 2, "binding": 0}],
    }
    info = reflection.parse(data)
    assert info.push_constant_size == 92
    assert info.bindings[0].kind == "sampled" and info.bindings[0].name == "u_x"


def test_a_buffer_reference_in_push_constants_is_an_address():
    """spirv-cross marks a buffer_reference member as a physical pointer: 8 bytes, not
    the size of the block it points to."""
    data = {
        "types": {
            "_1": {"name": "Push", "members": [
                {"name": "rows", "type": "_2", "offset": 0, "physical_pointer": True},
                {"name": "n", "type": "uint", "offset": 8},
            ]},
            "_2": {"name": "Rows", "members": [
                {"name": "r", "type": "vec4", "offset": 0, "array": [0], "array_stride": 16},
                {"name": "s", "type": "vec4", "offset": 16},
            ]},
        },
        "push_constants": [{"type": "_1", "name": "pc", "push_constant": True}],
    }
    assert reflection.parse(data).push_constant_size == 12
