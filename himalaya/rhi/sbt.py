"""The shader binding table of a ray-tracing pipeline.

Layout: the raygen record, then the miss records, then the hit-group records (no
callables). Each record is one group handle padded to ``shaderGroupHandleAlignment``;
each region starts at a multiple of ``shaderGroupBaseAlignment``. The table lives in a
device-local buffer (SHADER_BINDING_TABLE | SHADER_DEVICE_ADDRESS), filled through the
staging ring, and the four ``VkStridedDeviceAddressRegionKHR`` that ``vkCmdTraceRaysKHR``
takes are built once, so a trace passes four prepared pointers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.accel_structs import align_up
from himalaya.rhi.caps import extension_properties
from himalaya.rhi.transfer import upload_buffer

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

_USAGE = vk.VK_BUFFER_USAGE_SHADER_BINDING_TABLE_BIT_KHR | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT


@dataclass(frozen=True)
class SbtLimits:
    handle_size: int
    handle_alignment: int
    base_alignment: int
    max_stride: int


def query_sbt_limits(physical_device: Any) -> SbtLimits:
    props = extension_properties(
        physical_device, "VkPhysicalDeviceRayTracingPipelinePropertiesKHR",
        vk.VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_TRACING_PIPELINE_PROPERTIES_KHR)
    return SbtLimits(
        handle_size=props.shaderGroupHandleSize,
        handle_alignment=max(1, props.shaderGroupHandleAlignment),
        base_alignment=max(1, props.shaderGroupBaseAlignment),
        max_stride=props.maxShaderGroupStride,
    )


@dataclass(frozen=True)
class SbtLayout:
    """Byte offsets of the regions inside the table and their record stride."""

    stride: int
    miss_count: int
    hit_count: int
    raygen_offset: int
    miss_offset: int
    hit_offset: int
    size: int

    @classmethod
    def create(cls, limits: SbtLimits, miss_count: int, hit_count: int) -> SbtLayout:
        stride = align_up(limits.handle_size, limits.handle_alignment)
        if stride > limits.max_stride:
            raise ValueError(f"SBT stride {stride} exceeds maxShaderGroupStride")
        base = limits.base_alignment
        # the raygen region is one record whose size equals its stride
        miss_offset = align_up(stride, base)
        hit_offset = align_up(miss_offset + miss_count * stride, base)
        size = hit_offset + hit_count * stride
        return cls(stride, miss_count, hit_count, 0, miss_offset, hit_offset, size)

    @property
    def group_count(self) -> int:
        return 1 + self.miss_count + self.hit_count

    def record_offsets(self) -> list[int]:
        """Table offset of every group's record, in group order (raygen, miss, hit)."""
        return (
            [self.raygen_offset]
            + [self.miss_offset + i * self.stride for i in range(self.miss_count)]
            + [self.hit_offset + i * self.stride for i in range(self.hit_count)]
        )


class ShaderBindingTable:
    def __init__(self, ctx: Context, layout: SbtLayout, limits: SbtLimits, name: str) -> None:
        self.ctx = ctx
        self.layout = layout
        self.limits = limits
        self.name = name
        self.buffer = ctx.resources.create_buffer(
            f"{name}.sbt", layout.size + limits.base_alignment, _USAGE, "device")
        buf = ctx.resources.buffer(self.buffer)
        base_address = align_up(buf.address, limits.base_alignment)
        self._start = base_address - buf.address
        self.regions = vk.ffi.new("VkStridedDeviceAddressRegionKHR[4]")
        raygen, miss, hit, _callable = (self.regions[i] for i in range(4))
        raygen.deviceAddress = base_address + layout.raygen_offset
        raygen.stride = raygen.size = layout.stride
        if layout.miss_count:
            miss.deviceAddress = base_address + layout.miss_offset
            miss.stride = layout.stride
            miss.size = layout.miss_count * layout.stride
        if layout.hit_count:
            hit.deviceAddress = base_address + layout.hit_offset
            hit.stride = layout.stride
            hit.size = layout.hit_count * layout.stride
        # the pointers vkCmdTraceRaysKHR takes: raygen, miss, hit, callable
        self.pointers = tuple(vk.ffi.addressof(self.regions, i) for i in range(4))

    def write(self, handles: bytes) -> None:
        """Fill the records from ``vkGetRayTracingShaderGroupHandlesKHR``'s output.

        The upload is a copy on the graphics queue ordered after all work submitted
        before it, so traces already in flight finish reading the old records first.
        """
        size = self.limits.handle_size
        layout = self.layout
        if len(handles) != size * layout.group_count:
            raise ValueError(f"{len(handles)} bytes of handles for {layout.group_count} groups")
        table = np.zeros(layout.size, np.uint8)
        src = np.frombuffer(handles, np.uint8)
        for group, offset in enumerate(layout.record_offsets()):
            table[offset:offset + size] = src[group * size:(group + 1) * size]
        upload_buffer(self.ctx, self.buffer, table, self._start)

    def destroy(self) -> None:
        if self.buffer is not None:
            self.ctx.resources.destroy(self.buffer)
            self.buffer = None
