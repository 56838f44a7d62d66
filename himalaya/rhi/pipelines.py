"""Compute and graphics pipelines on the shared layout convention, with hot reload.

Graphics pipelines use dynamic rendering (``VkPipelineRenderingCreateInfo``) and
dynamic viewport/scissor. All create-info structs are built with ``ffi`` and every
nested array and string is held in a local ``keep`` list until the create call has
returned (the ``vulkan`` wrappers free nested data too early).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from himalaya.rhi import vk
from himalaya.rhi.formats import FORMATS
from himalaya.rhi.pipeline_cache import PersistentPipelineCache
from himalaya.rhi.shaders import ShaderCompileError, ShaderCompiler

if TYPE_CHECKING:
    from himalaya.rhi.context import Context
    from himalaya.rhi.rt_pipeline import RayTracingDesc, RayTracingPipeline

log = logging.getLogger("himalaya.vulkan")

_ENTRY_POINT = vk.ffi.new("char[]", b"main")  # module lifetime: never freed under a pipeline

_STAGE_BITS = {
    "vertex": vk.VK_SHADER_STAGE_VERTEX_BIT,
    "fragment": vk.VK_SHADER_STAGE_FRAGMENT_BIT,
    "compute": vk.VK_SHADER_STAGE_COMPUTE_BIT,
    "geometry": vk.VK_SHADER_STAGE_GEOMETRY_BIT,
}
_TOPOLOGY = {
    "triangle_list": vk.VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST,
    "triangle_strip": vk.VK_PRIMITIVE_TOPOLOGY_TRIANGLE_STRIP,
    "line_list": vk.VK_PRIMITIVE_TOPOLOGY_LINE_LIST,
    "line_strip": vk.VK_PRIMITIVE_TOPOLOGY_LINE_STRIP,
    "point_list": vk.VK_PRIMITIVE_TOPOLOGY_POINT_LIST,
}
_CULL = {
    "none": vk.VK_CULL_MODE_NONE,
    "back": vk.VK_CULL_MODE_BACK_BIT,
    "front": vk.VK_CULL_MODE_FRONT_BIT,
}
_FRONT = {"ccw": vk.VK_FRONT_FACE_COUNTER_CLOCKWISE, "cw": vk.VK_FRONT_FACE_CLOCKWISE}
_POLYGON = {"fill": vk.VK_POLYGON_MODE_FILL, "line": vk.VK_POLYGON_MODE_LINE}
_COLOR_ALL = (
    vk.VK_COLOR_COMPONENT_R_BIT
    | vk.VK_COLOR_COMPONENT_G_BIT
    | vk.VK_COLOR_COMPONENT_B_BIT
    | vk.VK_COLOR_COMPONENT_A_BIT
)
# blend name -> (src color, dst color, src alpha, dst alpha), all with op ADD
_BLEND = {
    "alpha": (
        vk.VK_BLEND_FACTOR_SRC_ALPHA,
        vk.VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA,
        vk.VK_BLEND_FACTOR_ONE,
        vk.VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA,
    ),
    "premultiplied": (
        vk.VK_BLEND_FACTOR_ONE,
        vk.VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA,
        vk.VK_BLEND_FACTOR_ONE,
        vk.VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA,
    ),
    "additive": (
        vk.VK_BLEND_FACTOR_ONE,
        vk.VK_BLEND_FACTOR_ONE,
        vk.VK_BLEND_FACTOR_ONE,
        vk.VK_BLEND_FACTOR_ONE,
    ),
}


def _vk_format(name: str) -> int:
    """Short names from formats.py, or a VkFormat suffix such as ``R32G32B32_SFLOAT``."""
    if name in FORMATS:
        return vk.vk_format(name)
    value = getattr(vk, f"VK_FORMAT_{name.upper()}", None)
    if not isinstance(value, int):
        raise vk.UnknownVulkanNameError(f"unknown format '{name}'")
    return value


def create_shader_module(device: Any, spirv: bytes) -> Any:
    ffi = vk.ffi
    code = ffi.new("uint32_t[]", len(spirv) // 4)
    ffi.memmove(code, spirv, len(spirv))
    info = ffi.new("VkShaderModuleCreateInfo*")
    info.sType = vk.VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO
    info.codeSize = len(spirv)
    info.pCode = code
    out = ffi.new("VkShaderModule*")
    vk.check(vk.lib.vkCreateShaderModule(device, info, ffi.NULL, out), "vkCreateShaderModule")
    return out[0]


@dataclass(frozen=True)
class VertexBinding:
    binding: int
    stride: int
    per_instance: bool = False


@dataclass(frozen=True)
class VertexAttribute:
    location: int
    binding: int
    format: str  # "rg32f", or a VkFormat suffix like "R32G32B32_SFLOAT"
    offset: int


@dataclass(frozen=True)
class GraphicsDesc:
    vert: str
    frag: str | None = None
    defines: Mapping[str, str] | None = None
    color_formats: tuple[str, ...] = ()  # short names from formats.py
    depth_format: str | None = None
    samples: int = 1
    vertex_bindings: tuple[VertexBinding, ...] = ()
    vertex_attributes: tuple[VertexAttribute, ...] = ()
    topology: str = "triangle_list"
    cull: str = "back"
    front_face: str = "ccw"
    polygon_mode: str = "fill"
    depth_test: bool = True
    depth_write: bool = True
    # reverse-Z: near = 1, far = 0, cleared to 0
    depth_compare: str = "GREATER_OR_EQUAL"
    depth_clamp: bool = False
    depth_bias: tuple[float, float] | None = None  # (constant, slope)
    # one of none/alpha/premultiplied/additive, for all attachments or one per attachment
    blend: str | tuple[str, ...] = "none"
    push_kinds: tuple[str, ...] = ()
    # set 2 as an ordinary bound set instead of push descriptors (see PassDescriptorSet)
    bound_set: bool = False
    push_constant_size: int = 0
    name: str = ""

    def key(self) -> tuple[Any, ...]:
        """Hashable identity for the pipeline cache (lists and dicts are accepted too)."""

        def freeze(value: Any) -> Any:
            if isinstance(value, Mapping):
                return tuple(sorted((str(k), str(v)) for k, v in value.items()))
            if isinstance(value, list | tuple):
                return tuple(freeze(v) for v in value)
            return value

        return tuple(freeze(getattr(self, f)) for f in self.__dataclass_fields__)

    def blend_modes(self) -> tuple[str, ...]:
        if isinstance(self.blend, str):
            return (self.blend,) * len(self.color_formats)
        if len(self.blend) != len(self.color_formats):
            raise ValueError(
                f"{len(self.blend)} blend modes for {len(self.color_formats)} color attachments"
            )
        return self.blend


@dataclass(eq=False)
class Pipeline:
    """``vk`` is replaced in place when a hot reload rebuilds the pipeline."""

    name: str
    vk: Any
    layout: Any
    bind_point: int
    sources: frozenset[Path]
    build: Callable[[], Any] = field(repr=False)
    stale: bool = False

    def bind(self, cmd: Any) -> None:
        vk.lib.vkCmdBindPipeline(cmd, self.bind_point, self.vk)


class PipelineCache:
    def __init__(self, ctx: Context, shaders: ShaderCompiler) -> None:
        self.ctx = ctx
        self.device = ctx.device
        self.shaders = shaders
        self.disk = PersistentPipelineCache(ctx.device, ctx.caps)
        self._pipelines: dict[tuple[Any, ...], Pipeline] = {}
        self._retired: list[Any] = []
        shaders.add_reload_listener(self._on_sources_changed)

    # -- public API ----------------------------------------------------------------------

    def compute(
        self,
        shader: str,
        defines: Mapping[str, str] | None = None,
        push_kinds: tuple[str, ...] = (),
        push_constant_size: int = 0,
        *,
        bound_set: bool = False,
    ) -> Pipeline:
        define_key = tuple(sorted((defines or {}).items()))
        key = ("compute", shader, define_key, tuple(push_kinds), push_constant_size, bound_set)
        found = self._pipelines.get(key)
        if found is not None:
            return found
        layout = self.ctx.descriptors.pipeline_layout(
            tuple(push_kinds), push_constant_size, bound_set=bound_set
        )
        source = self.shaders.resolve(shader)

        frozen_defines = dict(defines or {})

        def build() -> Any:
            return self._build_compute(shader, frozen_defines, layout)

        pipeline = Pipeline(
            shader, build(), layout, vk.VK_PIPELINE_BIND_POINT_COMPUTE, frozenset([source]), build
        )
        self.ctx.debug.set_name(pipeline.vk, vk.VK_OBJECT_TYPE_PIPELINE, shader)
        self._pipelines[key] = pipeline
        return pipeline

    def graphics(self, desc: GraphicsDesc) -> Pipeline:
        key = ("graphics", *desc.key())
        found = self._pipelines.get(key)
        if found is not None:
            return found
        layout = self.ctx.descriptors.pipeline_layout(
            tuple(desc.push_kinds), desc.push_constant_size, bound_set=desc.bound_set
        )
        sources = [self.shaders.resolve(desc.vert)]
        if desc.frag is not None:
            sources.append(self.shaders.resolve(desc.frag))

        def build() -> Any:
            return self._build_graphics(desc, layout)

        name = desc.name or f"{desc.vert}+{desc.frag}"
        pipeline = Pipeline(
            name, build(), layout, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, frozenset(sources), build
        )
        self.ctx.debug.set_name(pipeline.vk, vk.VK_OBJECT_TYPE_PIPELINE, name)
        self._pipelines[key] = pipeline
        return pipeline

    def ray_tracing(self, desc: RayTracingDesc) -> RayTracingPipeline:
        """A ray-tracing pipeline with its shader binding table (see rt_pipeline)."""
        # rt_pipeline builds on Pipeline, so it is imported here rather than at the top
        from himalaya.rhi.rt_pipeline import RayTracingPipeline, create_ray_tracing_pipeline

        key = ("ray_tracing", *desc.key())
        found = self._pipelines.get(key)
        if found is not None:
            assert isinstance(found, RayTracingPipeline)
            return found
        pipeline = create_ray_tracing_pipeline(self.ctx, self.shaders, self.disk.handle, desc)
        self.ctx.debug.set_name(pipeline.vk, vk.VK_OBJECT_TYPE_PIPELINE, pipeline.name)
        self._pipelines[key] = pipeline
        return pipeline

    def reload_stale(self) -> list[ShaderCompileError]:
        """Rebuild pipelines whose shaders changed; a failed rebuild keeps the old
        pipeline (and stays stale) and its error is returned."""
        stale = [p for p in self._pipelines.values() if p.stale]
        if not stale:
            return []
        errors: list[ShaderCompileError] = []
        rebuilt: list[tuple[Pipeline, Any]] = []
        for pipeline in stale:
            try:
                rebuilt.append((pipeline, pipeline.build()))
            except ShaderCompileError as exc:
                log.error("reload of %s failed: %s", pipeline.name, exc)
                errors.append(exc)
        if rebuilt:
            # the old pipelines may still be referenced by work in flight
            vk.lib.vkDeviceWaitIdle(self.device)
            for pipeline, new in rebuilt:
                vk.lib.vkDestroyPipeline(self.device, pipeline.vk, vk.ffi.NULL)
                pipeline.vk = new
                pipeline.stale = False
                self.ctx.debug.set_name(new, vk.VK_OBJECT_TYPE_PIPELINE, pipeline.name)
                log.info("reloaded pipeline %s", pipeline.name)
        return errors

    def stale(self) -> list[Pipeline]:
        return [p for p in self._pipelines.values() if p.stale]

    def destroy(self) -> None:
        self.shaders.remove_reload_listener(self._on_sources_changed)
        for pipeline in self._pipelines.values():
            vk.lib.vkDestroyPipeline(self.device, pipeline.vk, vk.ffi.NULL)
        self._pipelines.clear()
        self.disk.destroy()

    # -- internals -----------------------------------------------------------------------

    def _on_sources_changed(self, sources: set[Path]) -> None:
        for pipeline in self._pipelines.values():
            if pipeline.sources & sources:
                pipeline.stale = True

    def _module(self, spirv: bytes) -> Any:
        return create_shader_module(self.device, spirv)

    def _stage_info(self, target: Any, stage: str, module: Any) -> None:
        target.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO
        target.stage = _STAGE_BITS[stage]
        target.module = module
        target.pName = _ENTRY_POINT

    def _build_compute(self, shader: str, defines: Mapping[str, str] | None, layout: Any) -> Any:
        spirv = self.shaders.compile(shader, defines, "compute")
        module = self._module(spirv)
        try:
            info = vk.ffi.new("VkComputePipelineCreateInfo*")
            info.sType = vk.VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO
            self._stage_info(info.stage, "compute", module)
            info.layout = layout
            out = vk.ffi.new("VkPipeline*")
            vk.check(
                vk.lib.vkCreateComputePipelines(
                    self.device, self.disk.handle, 1, info, vk.ffi.NULL, out
                ),
                "vkCreateComputePipelines",
            )
            return out[0]
        finally:
            vk.lib.vkDestroyShaderModule(self.device, module, vk.ffi.NULL)

    def _build_graphics(self, d: GraphicsDesc, layout: Any) -> Any:
        ffi = vk.ffi
        vert = self.shaders.compile(d.vert, d.defines, "vertex")
        frag = self.shaders.compile(d.frag, d.defines, "fragment") if d.frag is not None else None
        modules = [self._module(vert)] + ([self._module(frag)] if frag is not None else [])
        keep: list[Any] = []

        def new(ctype: str, init: Any = None) -> Any:
            obj = ffi.new(ctype, init)
            keep.append(obj)
            return obj

        try:
            stages = new("VkPipelineShaderStageCreateInfo[]", len(modules))
            self._stage_info(stages[0], "vertex", modules[0])
            if frag is not None:
                self._stage_info(stages[1], "fragment", modules[1])

            vertex_input = new("VkPipelineVertexInputStateCreateInfo*")
            vertex_input.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO
            if d.vertex_bindings:
                bindings = new("VkVertexInputBindingDescription[]", len(d.vertex_bindings))
                for i, b in enumerate(d.vertex_bindings):
                    bindings[i].binding = b.binding
                    bindings[i].stride = b.stride
                    bindings[i].inputRate = (
                        vk.VK_VERTEX_INPUT_RATE_INSTANCE
                        if b.per_instance
                        else vk.VK_VERTEX_INPUT_RATE_VERTEX
                    )
                vertex_input.vertexBindingDescriptionCount = len(d.vertex_bindings)
                vertex_input.pVertexBindingDescriptions = bindings
            if d.vertex_attributes:
                attrs = new("VkVertexInputAttributeDescription[]", len(d.vertex_attributes))
                for i, a in enumerate(d.vertex_attributes):
                    attrs[i].location = a.location
                    attrs[i].binding = a.binding
                    attrs[i].format = _vk_format(a.format)
                    attrs[i].offset = a.offset
                vertex_input.vertexAttributeDescriptionCount = len(d.vertex_attributes)
                vertex_input.pVertexAttributeDescriptions = attrs

            assembly = new("VkPipelineInputAssemblyStateCreateInfo*")
            assembly.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO
            assembly.topology = _TOPOLOGY[d.topology]

            viewport = new("VkPipelineViewportStateCreateInfo*")
            viewport.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO
            viewport.viewportCount = 1
            viewport.scissorCount = 1

            raster = new("VkPipelineRasterizationStateCreateInfo*")
            raster.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO
            raster.polygonMode = _POLYGON[d.polygon_mode]
            raster.cullMode = _CULL[d.cull]
            raster.frontFace = _FRONT[d.front_face]
            raster.depthClampEnable = vk.VK_TRUE if d.depth_clamp else vk.VK_FALSE
            raster.lineWidth = 1.0
            if d.depth_bias is not None:
                raster.depthBiasEnable = vk.VK_TRUE
                raster.depthBiasConstantFactor = d.depth_bias[0]
                raster.depthBiasSlopeFactor = d.depth_bias[1]

            multisample = new("VkPipelineMultisampleStateCreateInfo*")
            multisample.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO
            multisample.rasterizationSamples = d.samples

            depth = new("VkPipelineDepthStencilStateCreateInfo*")
            depth.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO
            has_depth = d.depth_format is not None
            depth.depthTestEnable = vk.VK_TRUE if has_depth and d.depth_test else vk.VK_FALSE
            depth.depthWriteEnable = vk.VK_TRUE if has_depth and d.depth_write else vk.VK_FALSE
            depth.depthCompareOp = getattr(vk, f"VK_COMPARE_OP_{d.depth_compare.upper()}")

            modes = d.blend_modes()
            attachments = new("VkPipelineColorBlendAttachmentState[]", max(1, len(modes)))
            for i, mode in enumerate(modes):
                a = attachments[i]
                a.colorWriteMask = _COLOR_ALL
                if mode != "none":
                    if mode not in _BLEND:
                        raise ValueError(f"unknown blend mode '{mode}' (none, {', '.join(_BLEND)})")
                    src, dst, src_a, dst_a = _BLEND[mode]
                    a.blendEnable = vk.VK_TRUE
                    a.srcColorBlendFactor, a.dstColorBlendFactor = src, dst
                    a.srcAlphaBlendFactor, a.dstAlphaBlendFactor = src_a, dst_a
                    a.colorBlendOp = a.alphaBlendOp = vk.VK_BLEND_OP_ADD
            blend = new("VkPipelineColorBlendStateCreateInfo*")
            blend.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO
            blend.attachmentCount = len(modes)
            blend.pAttachments = attachments if modes else ffi.NULL

            dynamic_states = new(
                "VkDynamicState[]", [vk.VK_DYNAMIC_STATE_VIEWPORT, vk.VK_DYNAMIC_STATE_SCISSOR]
            )
            dynamic = new("VkPipelineDynamicStateCreateInfo*")
            dynamic.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO
            dynamic.dynamicStateCount = 2
            dynamic.pDynamicStates = dynamic_states

            color_formats = new("VkFormat[]", [vk.vk_format(f) for f in d.color_formats] or [0])
            rendering = new("VkPipelineRenderingCreateInfo*")
            rendering.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO
            rendering.colorAttachmentCount = len(d.color_formats)
            rendering.pColorAttachmentFormats = color_formats if d.color_formats else ffi.NULL
            rendering.depthAttachmentFormat = vk.vk_format(d.depth_format) if has_depth else 0

            info = new("VkGraphicsPipelineCreateInfo*")
            info.sType = vk.VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO
            info.pNext = rendering
            info.stageCount = len(modules)
            info.pStages = stages
            info.pVertexInputState = vertex_input
            info.pInputAssemblyState = assembly
            info.pViewportState = viewport
            info.pRasterizationState = raster
            info.pMultisampleState = multisample
            info.pDepthStencilState = depth
            info.pColorBlendState = blend
            info.pDynamicState = dynamic
            info.layout = layout
            out = ffi.new("VkPipeline*")
            vk.check(
                vk.lib.vkCreateGraphicsPipelines(
                    self.device, self.disk.handle, 1, info, ffi.NULL, out
                ),
                "vkCreateGraphicsPipelines",
            )
            return out[0]
        finally:
            for module in modules:
                vk.lib.vkDestroyShaderModule(self.device, module, ffi.NULL)
