"""Ray-tracing pipelines on the shared layout convention, with their shader binding table.

A ``RayTracingDesc`` names a raygen shader, the miss shaders (miss index i of
``traceRayEXT`` is ``miss[i]``) and triangle hit groups (closest hit and/or any hit; hit
group i is SBT record i). Recursion depth defaults to 1: the path tracer traces
iteratively from raygen, never from a hit shader. Set 2 is an ordinary bound set by
default (``PassDescriptorSet``), which synchronization validation can follow.

Create through ``ctx.pipelines.ray_tracing(desc)``: the pipeline is cached and
hot-reloaded like compute and graphics pipelines, and a rebuild rewrites the SBT records
with the new group handles before the new pipeline replaces the old one.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from himalaya.rhi import vk
from himalaya.rhi.pipelines import Pipeline, create_shader_module
from himalaya.rhi.sbt import SbtLayout, ShaderBindingTable, query_sbt_limits

if TYPE_CHECKING:
    from himalaya.rhi.context import Context
    from himalaya.rhi.shaders import ShaderCompiler

_ENTRY_POINT = vk.ffi.new("char[]", b"main")  # module lifetime: never freed under a pipeline

_STAGE_BITS = {
    ".rgen": vk.VK_SHADER_STAGE_RAYGEN_BIT_KHR,
    ".rmiss": vk.VK_SHADER_STAGE_MISS_BIT_KHR,
    ".rchit": vk.VK_SHADER_STAGE_CLOSEST_HIT_BIT_KHR,
    ".rahit": vk.VK_SHADER_STAGE_ANY_HIT_BIT_KHR,
}
_UNUSED = vk.VK_SHADER_UNUSED_KHR

# vulkan 1.3.275.1 numbers these from VK_KHR_ray_tracing_pipeline's extension (1000347xxx);
# the registry keeps the values they had in VK_KHR_ray_tracing and VK_NV_ray_tracing.
RAY_TRACING_BIND_POINT = vk.VK_PIPELINE_BIND_POINT_RAY_TRACING_KHR
_PIPELINE_CREATE_INFO = vk.VK_STRUCTURE_TYPE_RAY_TRACING_PIPELINE_CREATE_INFO_KHR
_GROUP_CREATE_INFO = vk.VK_STRUCTURE_TYPE_RAY_TRACING_SHADER_GROUP_CREATE_INFO_KHR


@dataclass(frozen=True)
class HitGroup:
    """A triangles hit group: either shader may be omitted (not both)."""

    closest_hit: str | None = None
    any_hit: str | None = None


@dataclass(frozen=True)
class RayTracingDesc:
    raygen: str
    miss: tuple[str, ...] = ()
    hit_groups: tuple[HitGroup, ...] = ()
    defines: Mapping[str, str] | None = None
    push_kinds: tuple[str, ...] = ()
    push_constant_size: int = 0
    bound_set: bool = True
    max_recursion_depth: int = 1
    name: str = ""

    def key(self) -> tuple[Any, ...]:
        defines = tuple(sorted((str(k), str(v)) for k, v in (self.defines or {}).items()))
        return (self.raygen, tuple(self.miss), tuple(self.hit_groups), defines,
                tuple(self.push_kinds), self.push_constant_size, self.bound_set,
                self.max_recursion_depth, self.name)

    def shader_paths(self) -> list[str]:
        """Every distinct shader, in stage order: raygen, miss, then hit-group shaders."""
        paths = [self.raygen, *self.miss]
        for g in self.hit_groups:
            if g.closest_hit is None and g.any_hit is None:
                raise ValueError("a hit group needs a closest-hit or an any-hit shader")
            paths += [p for p in (g.closest_hit, g.any_hit) if p is not None]
        return list(dict.fromkeys(paths))


@dataclass(eq=False)
class RayTracingPipeline(Pipeline):
    """A pipeline plus its SBT; ``trace`` records one ``vkCmdTraceRaysKHR``."""

    sbt: ShaderBindingTable = field(default=None, repr=False)  # type: ignore[assignment]
    trace_rays: Any = field(default=None, repr=False)

    def trace(self, cmd: Any, width: int, height: int, depth: int = 1) -> None:
        raygen, miss, hit, callable_ = self.sbt.pointers
        self.trace_rays(cmd, raygen, miss, hit, callable_, width, height, depth)


def _stage_bit(path: str) -> int:
    for suffix, bit in _STAGE_BITS.items():
        if path.endswith(suffix):
            return bit
    raise ValueError(f"'{path}' is not a raygen, miss, closest-hit or any-hit shader "
                     f"({', '.join(_STAGE_BITS)})")


class _Builder:
    """Compiles the stages and creates the VkPipeline; called again on hot reload."""

    def __init__(self, ctx: Context, shaders: ShaderCompiler, cache: Any,
                 desc: RayTracingDesc, layout: Any) -> None:
        self.ctx = ctx
        self.device = ctx.device
        self.shaders = shaders
        self.cache = cache
        self.desc = desc
        self.layout = layout
        self.paths = desc.shader_paths()
        self.bits = [_stage_bit(p) for p in self.paths]
        self.create = vk.device_proc(ctx.device, "vkCreateRayTracingPipelinesKHR")
        self.group_handles = vk.device_proc(ctx.device, "vkGetRayTracingShaderGroupHandlesKHR")
        depth = desc.max_recursion_depth
        if not 1 <= depth <= ctx.caps.max_ray_recursion_depth:
            raise ValueError(f"ray recursion depth {depth} outside 1.."
                             f"{ctx.caps.max_ray_recursion_depth}")

    def groups(self, target: Any) -> None:
        index = {p: i for i, p in enumerate(self.paths)}
        general = [self.desc.raygen, *self.desc.miss]
        for i, path in enumerate(general):
            g = target[i]
            g.sType = _GROUP_CREATE_INFO
            g.type = vk.VK_RAY_TRACING_SHADER_GROUP_TYPE_GENERAL_KHR
            g.generalShader = index[path]
            g.closestHitShader = g.anyHitShader = g.intersectionShader = _UNUSED
        for j, hit in enumerate(self.desc.hit_groups):
            g = target[len(general) + j]
            g.sType = _GROUP_CREATE_INFO
            g.type = vk.VK_RAY_TRACING_SHADER_GROUP_TYPE_TRIANGLES_HIT_GROUP_KHR
            g.generalShader = g.intersectionShader = _UNUSED
            g.closestHitShader = index[hit.closest_hit] if hit.closest_hit else _UNUSED
            g.anyHitShader = index[hit.any_hit] if hit.any_hit else _UNUSED

    def pipeline(self) -> Any:
        ffi = vk.ffi
        d = self.desc
        spirv = [self.shaders.compile(p, d.defines) for p in self.paths]
        modules = [create_shader_module(self.device, s) for s in spirv]
        try:
            stages = ffi.new("VkPipelineShaderStageCreateInfo[]", len(modules))
            for i, (module, bit) in enumerate(zip(modules, self.bits, strict=True)):
                stages[i].sType = vk.VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO
                stages[i].stage = bit
                stages[i].module = module
                stages[i].pName = _ENTRY_POINT
            group_count = 1 + len(d.miss) + len(d.hit_groups)
            groups = ffi.new("VkRayTracingShaderGroupCreateInfoKHR[]", group_count)
            self.groups(groups)
            info = ffi.new("VkRayTracingPipelineCreateInfoKHR*")
            info.sType = _PIPELINE_CREATE_INFO
            info.stageCount = len(modules)
            info.pStages = stages
            info.groupCount = group_count
            info.pGroups = groups
            info.maxPipelineRayRecursionDepth = d.max_recursion_depth
            info.layout = self.layout
            out = ffi.new("VkPipeline*")
            vk.check(self.create(self.device, ffi.NULL, self.cache, 1, info, ffi.NULL, out),
                     "vkCreateRayTracingPipelinesKHR")
            return out[0]
        finally:
            for module in modules:
                vk.lib.vkDestroyShaderModule(self.device, module, ffi.NULL)

    def handles(self, pipeline: Any, group_count: int, handle_size: int) -> bytes:
        size = group_count * handle_size
        data = vk.ffi.new("char[]", size)
        vk.check(self.group_handles(self.device, pipeline, 0, group_count, size, data),
                 "vkGetRayTracingShaderGroupHandlesKHR")
        return bytes(vk.ffi.buffer(data, size))


def create_ray_tracing_pipeline(
    ctx: Context, shaders: ShaderCompiler, cache: Any, desc: RayTracingDesc
) -> RayTracingPipeline:
    """Build the pipeline and its SBT (``PipelineCache.ray_tracing`` caches the result)."""
    if not ctx.caps.ray_tracing:
        raise RuntimeError("ray-tracing pipelines need ray tracing, which this device lacks")
    layout = ctx.descriptors.pipeline_layout(
        tuple(desc.push_kinds), desc.push_constant_size, bound_set=desc.bound_set)
    builder = _Builder(ctx, shaders, cache, desc, layout)
    limits = query_sbt_limits(ctx.physical_device)
    sbt_layout = SbtLayout.create(limits, len(desc.miss), len(desc.hit_groups))
    name = desc.name or desc.raygen
    sbt = ShaderBindingTable(ctx, sbt_layout, limits, name)

    def build() -> Any:
        pipeline = builder.pipeline()
        try:
            sbt.write(builder.handles(pipeline, sbt_layout.group_count, limits.handle_size))
        except BaseException:
            vk.lib.vkDestroyPipeline(ctx.device, pipeline, vk.ffi.NULL)
            raise
        return pipeline

    try:
        first = build()
    except BaseException:
        sbt.destroy()
        raise
    sources = frozenset(shaders.resolve(p) for p in builder.paths)
    return RayTracingPipeline(
        name, first, layout, RAY_TRACING_BIND_POINT, sources, build, sbt=sbt,
        trace_rays=vk.device_proc(ctx.device, "vkCmdTraceRaysKHR"),
    )
