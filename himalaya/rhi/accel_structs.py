"""Vulkan plumbing for acceleration structures: extension entry points, the device limits
``Caps`` does not carry, and the build-info structs of one BLAS or TLAS build.

Every struct a build reads is allocated with ``ffi.new`` and owned by the returned
``BuildInput`` until the command buffer has been recorded (the ``vulkan`` package frees
nested data of its own wrappers too early).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from himalaya.rhi import vk
from himalaya.rhi.caps import extension_properties

INDEX_SIZE = 4  # uint32 indices


def align_up(value: int, alignment: int) -> int:
    return (value + alignment - 1) // alignment * alignment


@dataclass(frozen=True)
class TriangleGeometry:
    """One geometry of a BLAS: ``triangle_count`` triangles of uint32 indices starting at
    ``first_index`` of the index buffer at ``index_address``; ``vertex_offset`` is added
    to every index (like ``vkCmdDrawIndexed``) before positions are fetched from
    ``vertex_address + i * vertex_stride`` (R32G32B32_SFLOAT at offset 0).

    ``max_vertex`` is the highest vertex index the geometry reaches after the offset.
    Non-opaque geometry runs any-hit shaders; opaque geometry never does.
    """

    vertex_address: int
    vertex_stride: int
    max_vertex: int
    index_address: int
    first_index: int
    triangle_count: int
    vertex_offset: int = 0
    opaque: bool = True


@dataclass(frozen=True)
class AccelLimits:
    scratch_alignment: int
    max_geometry_count: int
    max_instance_count: int
    max_primitive_count: int


def query_limits(physical_device: Any) -> AccelLimits:
    props = extension_properties(
        physical_device, "VkPhysicalDeviceAccelerationStructurePropertiesKHR",
        vk.VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_PROPERTIES_KHR)
    return AccelLimits(
        scratch_alignment=max(1, props.minAccelerationStructureScratchOffsetAlignment),
        max_geometry_count=props.maxGeometryCount,
        max_instance_count=props.maxInstanceCount,
        max_primitive_count=props.maxPrimitiveCount,
    )


class AccelProcs:
    """The VK_KHR_acceleration_structure entry points as raw function pointers."""

    def __init__(self, device: Any) -> None:
        p = vk.device_proc
        self.create = p(device, "vkCreateAccelerationStructureKHR")
        self.destroy = p(device, "vkDestroyAccelerationStructureKHR")
        self.build_sizes = p(device, "vkGetAccelerationStructureBuildSizesKHR")
        self.cmd_build = p(device, "vkCmdBuildAccelerationStructuresKHR")
        self.cmd_write_properties = p(device, "vkCmdWriteAccelerationStructuresPropertiesKHR")
        self.cmd_copy = p(device, "vkCmdCopyAccelerationStructureKHR")
        # the package's wrapper returns the info struct; the raw pointer returns the address
        self.device_address = p(device, "vkGetAccelerationStructureDeviceAddressKHR")


@dataclass
class BuildInput:
    """One build's geometry info, its ranges and the arrays they point into."""

    level: int  # VK_ACCELERATION_STRUCTURE_TYPE_*
    geometries: Any
    ranges: Any
    primitive_counts: Any
    count: int
    flags: int
    keep: list[Any] = field(default_factory=list)

    def fill_info(self, info: Any) -> None:
        """Write the build's geometry info into ``info`` (an element of an info array)."""
        info.sType = vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR
        info.type = self.level
        info.flags = self.flags
        info.mode = vk.VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR
        info.geometryCount = self.count
        info.pGeometries = self.geometries

    def sizes(self, device: Any, procs: AccelProcs) -> tuple[int, int]:
        """(acceleration structure size, build scratch size) for this input."""
        info = vk.ffi.new("VkAccelerationStructureBuildGeometryInfoKHR*")
        self.fill_info(info)
        out = vk.ffi.new("VkAccelerationStructureBuildSizesInfoKHR*")
        out.sType = vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR
        procs.build_sizes(
            device,
            vk.VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR,
            info,
            self.primitive_counts,
            out,
        )
        return int(out.accelerationStructureSize), int(out.buildScratchSize)


def triangles_input(geometries: Sequence[TriangleGeometry], flags: int) -> BuildInput:
    n = len(geometries)
    if n == 0:
        raise ValueError("a bottom-level acceleration structure needs at least one geometry")
    ffi = vk.ffi
    geoms = ffi.new("VkAccelerationStructureGeometryKHR[]", n)
    ranges = ffi.new("VkAccelerationStructureBuildRangeInfoKHR[]", n)
    counts = ffi.new("uint32_t[]", n)
    for i, g in enumerate(geometries):
        if g.triangle_count <= 0:
            raise ValueError(f"geometry {i} has no triangles")
        if g.max_vertex < g.vertex_offset:
            raise ValueError(f"geometry {i}: max_vertex {g.max_vertex} is below its "
                             f"vertex offset {g.vertex_offset}")
        s = geoms[i]
        s.sType = vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR
        s.geometryType = vk.VK_GEOMETRY_TYPE_TRIANGLES_KHR
        s.flags = vk.VK_GEOMETRY_OPAQUE_BIT_KHR if g.opaque else 0
        t = s.geometry.triangles
        t.sType = vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_TRIANGLES_DATA_KHR
        t.vertexFormat = vk.VK_FORMAT_R32G32B32_SFLOAT
        # The vertex offset moves the vertex data's address instead of going into
        # firstVertex: equivalent by the spec, and lavapipe (Mesa 25.0) applies a
        # non-zero firstVertex twice.
        t.vertexData.deviceAddress = g.vertex_address + g.vertex_offset * g.vertex_stride
        t.vertexStride = g.vertex_stride
        t.maxVertex = g.max_vertex - g.vertex_offset
        t.indexType = vk.VK_INDEX_TYPE_UINT32
        t.indexData.deviceAddress = g.index_address
        r = ranges[i]
        r.primitiveCount = g.triangle_count
        r.primitiveOffset = g.first_index * INDEX_SIZE
        counts[i] = g.triangle_count
    return BuildInput(
        vk.VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR, geoms, ranges, counts, n, flags
    )


def instances_input(instance_address: int, count: int, flags: int) -> BuildInput:
    ffi = vk.ffi
    geoms = ffi.new("VkAccelerationStructureGeometryKHR[1]")
    s = geoms[0]
    s.sType = vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR
    s.geometryType = vk.VK_GEOMETRY_TYPE_INSTANCES_KHR
    inst = s.geometry.instances
    inst.sType = vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_INSTANCES_DATA_KHR
    inst.arrayOfPointers = vk.VK_FALSE
    inst.data.deviceAddress = instance_address
    ranges = ffi.new("VkAccelerationStructureBuildRangeInfoKHR[1]")
    ranges[0].primitiveCount = count
    counts = ffi.new("uint32_t[1]", [count])
    return BuildInput(
        vk.VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR, geoms, ranges, counts, 1, flags
    )
