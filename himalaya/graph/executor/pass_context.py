"""The executor's side of a pass's `setup` and `record` (see himalaya.graph.recording)."""

from __future__ import annotations

from typing import Any

from himalaya.rhi import vk
from himalaya.rhi.context import Context
from himalaya.rhi.pipelines import GraphicsDesc, Pipeline


class Setup:
    """Pipelines built here get the pass's set-2 layout and its attachment formats."""

    def __init__(
        self,
        ctx: Context,
        push_kinds: tuple[str, ...],
        color_formats: tuple[str, ...],
        depth_format: str | None,
        samples: int,
    ) -> None:
        self._ctx = ctx
        self.push_kinds = push_kinds
        self.color_formats = color_formats
        self.depth_format = depth_format
        self.samples = samples

    @property
    def ctx(self) -> Context:
        return self._ctx

    def compute(
        self, shader: str, *, defines: dict[str, str] | None = None, push_constant_size: int = 0
    ) -> Pipeline:
        return self._ctx.pipelines.compute(
            shader, defines, self.push_kinds, push_constant_size, bound_set=True)

    def graphics(
        self,
        vert: str,
        frag: str,
        *,
        defines: dict[str, str] | None = None,
        push_constant_size: int = 0,
        **desc: Any,
    ) -> Pipeline:
        desc.setdefault("depth_test", self.depth_format is not None)
        desc.setdefault("depth_write", self.depth_format is not None)
        return self._ctx.pipelines.graphics(GraphicsDesc(
            vert=vert, frag=frag, defines=defines, color_formats=self.color_formats,
            depth_format=self.depth_format, samples=self.samples, push_kinds=self.push_kinds,
            push_constant_size=push_constant_size, bound_set=True, **desc,
        ))


class Recording:
    """Records one pass into one command buffer, for one frame parity."""

    def __init__(
        self,
        ctx: Context,
        cmd: Any,
        frame_slot: int,
        descriptors: Any,
        extents: dict[str, tuple[int, int]],
    ) -> None:
        self._ctx = ctx
        self._cmd = cmd
        self._slot = frame_slot
        self._descriptors = descriptors
        self._extents = extents
        self._bound: Any = None

    @property
    def cmd(self) -> Any:
        return self._cmd

    def extent(self, slot: str) -> tuple[int, int]:
        try:
            return self._extents[slot]
        except KeyError:
            wired = ", ".join(self._extents)
            raise KeyError(f"no image wired to slot '{slot}' (images: {wired})") from None

    def bind(self, pipeline: Pipeline) -> None:
        pipeline.bind(self._cmd)
        self._ctx.descriptors.bind_standard_sets(
            self._cmd, pipeline.bind_point, pipeline.layout, self._slot
        )
        self._descriptors.push(self._cmd, pipeline.bind_point, pipeline.layout)
        self._bound = pipeline

    def push_constants(self, pipeline: Pipeline, data: bytes) -> None:
        buf = vk.ffi.new("char[]", bytes(data))  # copied by the driver at record time
        vk.lib.vkCmdPushConstants(
            self._cmd, pipeline.layout, vk.VK_SHADER_STAGE_ALL, 0, len(data), buf
        )

    def dispatch(self, x: int, y: int = 1, z: int = 1) -> None:
        vk.lib.vkCmdDispatch(self._cmd, x, y, z)

    def dispatch_image(self, slot: str, local: tuple[int, int] = (8, 8)) -> None:
        w, h = self.extent(slot)
        self.dispatch(-(-w // local[0]), -(-h // local[1]), 1)

    def draw(self, vertex_count: int, instance_count: int = 1) -> None:
        vk.lib.vkCmdDraw(self._cmd, vertex_count, instance_count, 0, 0)
