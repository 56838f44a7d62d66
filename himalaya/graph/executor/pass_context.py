"""The executor's side of a pass's `setup` and `record` (see himalaya.graph.recording)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from himalaya.graph.executor.interface import check_interface
from himalaya.graph.subresources import Subrange
from himalaya.rhi import vk
from himalaya.rhi.context import Context
from himalaya.rhi.pipelines import GraphicsDesc, Pipeline
from himalaya.rhi.rendering import DepthAttachment, RenderingScope
from himalaya.rhi.resources import Buffer, Image


class Setup:
    """Pipelines built here get the pass's set-2 layout and its attachment formats."""

    def __init__(
        self,
        ctx: Context,
        push_kinds: tuple[str, ...],
        color_formats: tuple[str, ...],
        depth_format: str | None,
        samples: int,
        *,
        wired: frozenset[str] = frozenset(),
        scene: Any = None,
        settings: Mapping[str, Any] | None = None,
        pass_name: str = "",
        pass_type: str = "",
        slot_names: tuple[str, ...] = (),
        params_binding: int | None = None,
    ) -> None:
        self._ctx = ctx
        # where the uniform Params block is bound, for the shaders' PARAMS_BINDING
        self._params_binding = params_binding
        self._pass = (pass_name, pass_type)
        # the slot of each set-2 binding, for the interface check (none: not checked)
        self._slot_names = slot_names
        self.push_kinds = push_kinds
        self.color_formats = color_formats
        self.depth_format = depth_format
        self.samples = samples
        self._wired = wired
        self.scene = scene
        self.settings = settings or {}

    @property
    def ctx(self) -> Context:
        return self._ctx

    def wired(self, slot: str) -> bool:
        """False for an optional slot the pipeline file left unconnected."""
        return slot in self._wired

    def binding(self, slot: str) -> int:
        """The set-2 binding of a declared slot, as the plan numbered them (for a shader
        whose bindings depend on which slots the pass declares)."""
        return self._slot_names.index(slot)

    def _defines(self, defines: dict[str, str] | None) -> dict[str, str] | None:
        if self._params_binding is None:
            return defines
        return {**(defines or {}), "PARAMS_BINDING": str(self._params_binding)}

    def _check(self, stages: list[tuple[str, str]], defines: dict[str, str] | None,
               push_constant_size: int) -> None:
        """Match the shaders' set-2 bindings and push constants to the pass's slots."""
        if not self._slot_names and self.push_kinds:
            return
        shaders = self._ctx.pipelines.shaders
        compiled = []
        for path, stage in stages:
            source = shaders.resolve(path)
            compiled.append((shaders.display(source), source,
                             shaders.compile(path, defines, stage)))
        check_interface(*self._pass, compiled, self.push_kinds, self._slot_names,
                        push_constant_size)

    def compute(
        self, shader: str, *, defines: dict[str, str] | None = None, push_constant_size: int = 0
    ) -> Pipeline:
        defines = self._defines(defines)
        # checked before the driver sees a layout the shader does not fit
        self._check([(shader, "compute")], defines, push_constant_size)
        return self._ctx.pipelines.compute(
            shader, defines, self.push_kinds, push_constant_size, bound_set=True)

    def graphics(
        self,
        vert: str,
        frag: str | None,
        *,
        defines: dict[str, str] | None = None,
        push_constant_size: int = 0,
        **desc: Any,
    ) -> Pipeline:
        desc.setdefault("depth_test", self.depth_format is not None)
        desc.setdefault("depth_write", self.depth_format is not None)
        desc.setdefault("color_formats", self.color_formats)
        defines = self._defines(defines)
        stages = [(vert, "vertex")] + ([(frag, "fragment")] if frag is not None else [])
        self._check(stages, defines, push_constant_size)
        return self._ctx.pipelines.graphics(GraphicsDesc(
            vert=vert, frag=frag, defines=defines, depth_format=self.depth_format,
            samples=self.samples, push_kinds=self.push_kinds,
            push_constant_size=push_constant_size, bound_set=True, **desc,
        ))


    def ray_tracing(
        self,
        raygen: str,
        miss: tuple[str, ...],
        hit_groups: tuple[tuple[str | None, str | None], ...],
        *,
        defines: dict[str, str] | None = None,
        push_constant_size: int = 0,
    ) -> Pipeline:
        """Hit groups as (closest hit, any hit) pairs; recursion depth 1 (paths are traced
        iteratively in the raygen shader)."""
        from himalaya.rhi.rt_pipeline import HitGroup, RayTracingDesc

        defines = self._defines(defines)
        stages = [(raygen, None), *((m, None) for m in miss)]
        stages += [(h, None) for group in hit_groups for h in group if h is not None]
        self._check(stages, defines, push_constant_size)  # type: ignore[arg-type]
        return self._ctx.pipelines.ray_tracing(RayTracingDesc(
            raygen=raygen, miss=miss,
            hit_groups=tuple(HitGroup(closest_hit=c, any_hit=a) for c, a in hit_groups),
            defines=defines, push_kinds=self.push_kinds,
            push_constant_size=push_constant_size, bound_set=True,
        ))


class Recording:
    """Records one pass into one command buffer, for one frame slot (= temporal parity)."""

    def __init__(
        self,
        ctx: Context,
        cmd: Any,
        frame_slot: int,
        descriptors: Any,
        resources: dict[str, Image | Buffer],
        scene: Any = None,
        subresources: Mapping[str, Subrange] | None = None,
    ) -> None:
        self._ctx = ctx
        self._cmd = cmd
        self._slot = frame_slot
        self._descriptors = descriptors
        self._resources = resources
        self._subs = subresources or {}
        self.scene = scene

    @property
    def cmd(self) -> Any:
        return self._cmd

    def _get(self, slot: str) -> Image | Buffer:
        try:
            return self._resources[slot]
        except KeyError:
            wired = ", ".join(self._resources)
            raise KeyError(f"nothing is wired to slot '{slot}' (wired: {wired})") from None

    def image(self, slot: str) -> Image:
        obj = self._get(slot)
        assert isinstance(obj, Image), f"slot '{slot}' is a buffer"
        return obj

    def buffer(self, slot: str) -> Buffer:
        obj = self._get(slot)
        assert isinstance(obj, Buffer), f"slot '{slot}' is an image"
        return obj

    def subresource(self, slot: str) -> Subrange:
        """The mips and layers of the image wired to ``slot`` that the pass may touch."""
        img = self.image(slot)
        return self._subs.get(slot) or Subrange(0, img.desc.mips, 0, img.desc.layers)

    def extent(self, slot: str, mip: int = 0) -> tuple[int, int]:
        """The size of mip ``mip`` of the slot's range (0: its first)."""
        img = self.image(slot)
        w, h, _ = img.desc.mip_size(self.subresource(slot).mip + mip)
        return (w, h)

    def view(self, slot: str, mip: int = 0, layer: int | None = None) -> Any:
        """A view of one mip of the slot's range (``mip`` counts from the range's first),
        all of its layers, or one (``layer``, likewise from the range's first)."""
        img = self.image(slot)
        sub = self.subresource(slot)
        if not 0 <= mip < sub.mips:
            raise IndexError(f"slot '{slot}' has mips 0-{sub.mips - 1}, not {mip}")
        if layer is None:
            return img.mip_array_view(sub.mip + mip, sub.layer, sub.layers)
        if not 0 <= layer < sub.layers:
            raise IndexError(f"slot '{slot}' has layers 0-{sub.layers - 1}, not {layer}")
        return img.layer_view(sub.layer + layer, sub.mip + mip)

    def bind(self, pipeline: Pipeline) -> None:
        pipeline.bind(self._cmd)
        self._ctx.descriptors.bind_standard_sets(
            self._cmd, pipeline.bind_point, pipeline.layout, self._slot
        )
        self._descriptors.push(self._cmd, pipeline.bind_point, pipeline.layout)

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

    def trace(self, pipeline: Any, width: int, height: int, depth: int = 1) -> None:
        pipeline.trace(self._cmd, width, height, depth)

    def draw(self, vertex_count: int, instance_count: int = 1) -> None:
        vk.lib.vkCmdDraw(self._cmd, vertex_count, instance_count, 0, 0)

    def draw_indexed_indirect_count(
        self, slot: str, offset: int, count_offset: int, max_draws: int
    ) -> None:
        """Indirect commands and their count both from the buffer wired to ``slot``."""
        buf = self.buffer(slot).vk
        vk.lib.vkCmdDrawIndexedIndirectCount(
            self._cmd, buf, offset, buf, count_offset, max_draws, 20)

    def set_depth_bias(self, constant: float, slope: float) -> None:
        vk.lib.vkCmdSetDepthBias(self._cmd, constant, 0.0, slope)

    def compute_barrier(self) -> None:
        """Orders this pass's own compute writes before its next dispatch reads them
        (a hazard inside one pass, which the graph cannot see)."""
        b = vk.ffi.new("VkMemoryBarrier2*")
        b.sType = vk.VK_STRUCTURE_TYPE_MEMORY_BARRIER_2
        b.srcStageMask = b.dstStageMask = vk.VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT
        b.srcAccessMask = vk.VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT
        b.dstAccessMask = (vk.VK_ACCESS_2_SHADER_STORAGE_READ_BIT
                           | vk.VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT)
        dep = vk.ffi.new("VkDependencyInfo*")
        dep.sType = vk.VK_STRUCTURE_TYPE_DEPENDENCY_INFO
        dep.memoryBarrierCount = 1
        dep.pMemoryBarriers = b
        vk.lib.vkCmdPipelineBarrier2(self._cmd, dep)

    @contextmanager
    def depth_layer(self, slot: str, layer: int) -> Iterator[None]:
        """Render into one layer of the depth image wired to ``slot`` (a pass that sets
        ``manual_rendering`` opens its own scopes, e.g. one per shadow cascade)."""
        img = self.image(slot)
        scope = RenderingScope(img.desc.width, img.desc.height, (),
                               DepthAttachment(img.layer_view(layer), load="clear", clear=0.0))
        scope.begin(self._cmd)
        try:
            yield
        finally:
            scope.end(self._cmd)
