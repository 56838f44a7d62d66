"""Pass types for compiler tests: declarations only, never recorded."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import Field

from himalaya.graph.pass_api import Pass, PassParams, structural
from himalaya.graph.registry import PassRegistry
from himalaya.graph.slots import (
    BufferDesc,
    ImageSpec,
    Size,
    Slot,
    Usage,
    buffer_read,
    buffer_write,
    color_attachment,
    depth_attachment,
    host_uniform,
    resolve,
    sampled,
    storage_read,
    storage_read_write,
    storage_write,
)

REG = PassRegistry()


def fake(type_name: str, kind: str = "compute", requires: tuple[str, ...] = (),
         side_effects: bool = False):
    def deco(fn):
        class P(Pass):
            class Params(PassParams):
                samples: int = structural(1, "MSAA samples", ge=1, le=8)
                strength: float = Field(1.0, ge=0.0, le=10.0, description="strength")

            @classmethod
            def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
                return fn(params, settings)

        P.kind = kind  # type: ignore[assignment]
        P.requires = requires
        P.side_effects = side_effects
        P.__name__ = P.__qualname__ = f"Fake_{type_name}"
        REG.register(type_name, P)
        return P

    return deco


@fake("gen")
def _gen(p, s):
    return [storage_write("out", ImageSpec("rgba16f"))]


@fake("gen8")
def _gen8(p, s):
    return [storage_write("out", ImageSpec("rgba8", Size.absolute(64, 64)))]


@fake("filter")
def _filter(p, s):
    return [sampled("src"), storage_write("out", ImageSpec("rgba16f"))]


@fake("combine")
def _combine(p, s):
    return [sampled("a"), sampled("b"), storage_write("out", ImageSpec("rgba16f"))]


@fake("tonemap")
def _tonemap(p, s):
    return [sampled("color", formats=("rgba16f", "rgba32f")),
            storage_write("ldr", ImageSpec("rgba8"))]


@fake("load_filter")
def _load_filter(p, s):
    return [storage_read("src"), storage_write("out", ImageSpec("rgba16f"))]


@fake("update")
def _update(p, s):
    return [storage_read_write("target")]


@fake("temporal")
def _temporal(p, s):
    return [sampled("current"), sampled("history", history=True),
            storage_write("out", ImageSpec("rgba16f"))]


@fake("raster", kind="graphics")
def _raster(p, s):
    samples = p.samples
    slots = [color_attachment("color", ImageSpec("rgba16f", samples=samples)),
             depth_attachment("depth", ImageSpec("d32f", samples=samples))]
    if samples > 1:
        slots.append(resolve("resolved", of="color", image=ImageSpec("rgba16f"), optional=True))
    return slots


@fake("overlay", kind="graphics")
def _overlay(p, s):
    return [color_attachment("color", load="load")]


@fake("sun_shadow", kind="graphics", requires=("directional_light",))
def _shadow(p, s):
    return [depth_attachment("shadow", ImageSpec("d32f", Size.absolute(512, 512), layers=4))]


@fake("baked_filter", requires=("lightmapped",))
def _baked_filter(p, s):
    return [sampled("src"), storage_write("out", ImageSpec("rgba16f"))]


class _Switchable(Pass):
    """A pass whose params can switch it off (a structural ``enabled``)."""

    class Params(PassParams):
        enabled: bool = structural(True, "off: the pass is culled")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [storage_write("out", ImageSpec("rgba16f"))]


REG.register("switchable", _Switchable)


@fake("lit", kind="graphics")
def _lit(p, s):
    return [sampled("shadow", optional=True), color_attachment("color", ImageSpec("rgba16f"))]


@fake("needs_shadow")
def _needs_shadow(p, s):
    return [sampled("shadow"), storage_write("out", ImageSpec("rgba16f"))]


@fake("cull_buf")
def _cull_buf(p, s):
    return [buffer_write("draws", BufferDesc(size=4096))]


@fake("draw_indirect", kind="graphics")
def _draw_indirect(p, s):
    return [buffer_read("draws", usage=Usage.INDIRECT),
            color_attachment("color", ImageSpec("rgba16f"))]


@fake("buf_reader")
def _buf_reader(p, s):
    return [buffer_read("data"), storage_write("out", ImageSpec("rgba16f"))]


@fake("buf_update")
def _buf_update(p, s):
    return [Slot("data", Usage.STORAGE_BUFFER_READ_WRITE)]


@fake("writer_side", side_effects=True)
def _side(p, s):
    return [sampled("src")]


@fake("history_load")
def _history_load(p, s):
    return [storage_read("src", history=True), storage_write("out", ImageSpec("rgba16f"))]


@fake("history_sample")
def _history_sample(p, s):
    return [sampled("src", history=True), storage_write("out", ImageSpec("rgba16f"))]


_ui = fake("ui", kind="graphics")(lambda p, s: [sampled("background"),
                                                color_attachment("target", ImageSpec("rgba8"))])
_ui.records_every_frame = True


@fake("upmix")
def _upmix(p, s):
    return [sampled("src"), storage_read_write("dst")]


@fake("scratchy")
def _scratchy(p, s):
    from himalaya.graph.slots import internal

    return [sampled("src"),
            internal("tmp", Usage.STORAGE_READ_WRITE, ImageSpec("rgba16f", Size.relative(0.5))),
            internal("counts", Usage.STORAGE_BUFFER_READ_WRITE, buffer=BufferDesc(size=256)),
            storage_write("out", ImageSpec("rgba16f"))]


@fake("host_gen")
def _host_gen(p, s):
    """Fits a block on the host every frame and draws from it (a csm_shadow)."""
    return [host_uniform("block", 64), storage_write("out", ImageSpec("rgba16f"))]


@fake("uniform_reader")
def _uniform_reader(p, s):
    return [buffer_read("block", Usage.UNIFORM), storage_write("out", ImageSpec("rgba16f"))]


@fake("uniform_reader_opt")
def _uniform_reader_opt(p, s):
    return [buffer_read("block", Usage.UNIFORM, optional=True),
            storage_write("out", ImageSpec("rgba16f"))]
