"""Synchronization2 barrier batches built once and recorded with one raw call.

Stages, accesses and layouts may be given as the graph compiler's symbolic names
(``"COMPUTE_SHADER"``, ``["SHADER_SAMPLED_READ", "SHADER_STORAGE_READ"]``,
``"GENERAL"``) or as Vulkan integers.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from himalaya.rhi import vk

Flags = str | int | Iterable[str | int]


@dataclass(frozen=True)
class ImageBarrier:
    image: Any  # VkImage
    aspect: int
    src_stage: Flags
    src_access: Flags
    dst_stage: Flags
    dst_access: Flags
    old_layout: str | int
    new_layout: str | int
    base_mip: int = 0
    mip_count: int = vk.VK_REMAINING_MIP_LEVELS
    base_layer: int = 0
    layer_count: int = vk.VK_REMAINING_ARRAY_LAYERS
    src_queue: int = vk.VK_QUEUE_FAMILY_IGNORED
    dst_queue: int = vk.VK_QUEUE_FAMILY_IGNORED


@dataclass(frozen=True)
class BufferBarrier:
    buffer: Any  # VkBuffer
    src_stage: Flags
    src_access: Flags
    dst_stage: Flags
    dst_access: Flags
    offset: int = 0
    size: int = vk.VK_WHOLE_SIZE
    src_queue: int = vk.VK_QUEUE_FAMILY_IGNORED
    dst_queue: int = vk.VK_QUEUE_FAMILY_IGNORED


@dataclass(frozen=True)
class MemoryBarrier:
    src_stage: Flags
    src_access: Flags
    dst_stage: Flags
    dst_access: Flags


def _set_masks(s: Any, b: ImageBarrier | BufferBarrier | MemoryBarrier) -> None:
    """The stage and access masks every kind of synchronization2 barrier shares."""
    s.srcStageMask = vk.stage2(b.src_stage)
    s.srcAccessMask = vk.access2(b.src_access)
    s.dstStageMask = vk.stage2(b.dst_stage)
    s.dstAccessMask = vk.access2(b.dst_access)


class BarrierBatch:
    """One ``VkDependencyInfo`` over prepared barrier arrays; ``record`` builds nothing."""

    def __init__(
        self,
        images: Sequence[ImageBarrier] = (),
        buffers: Sequence[BufferBarrier] = (),
        memory: Sequence[MemoryBarrier] = (),
    ) -> None:
        ffi = vk.ffi
        self.dependency = ffi.new("VkDependencyInfo*")
        self.dependency.sType = vk.VK_STRUCTURE_TYPE_DEPENDENCY_INFO
        self.images = ffi.new("VkImageMemoryBarrier2[]", max(1, len(images)))
        self.buffers = ffi.new("VkBufferMemoryBarrier2[]", max(1, len(buffers)))
        self.memory = ffi.new("VkMemoryBarrier2[]", max(1, len(memory)))
        for i, b in enumerate(images):
            s = self.images[i]
            s.sType = vk.VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2
            _set_masks(s, b)
            s.oldLayout = vk.layout(b.old_layout)
            s.newLayout = vk.layout(b.new_layout)
            s.srcQueueFamilyIndex = b.src_queue
            s.dstQueueFamilyIndex = b.dst_queue
            s.image = b.image
            r = s.subresourceRange
            r.aspectMask = b.aspect
            r.baseMipLevel = b.base_mip
            r.levelCount = b.mip_count
            r.baseArrayLayer = b.base_layer
            r.layerCount = b.layer_count
        for i, b in enumerate(buffers):
            s = self.buffers[i]
            s.sType = vk.VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER_2
            _set_masks(s, b)
            s.srcQueueFamilyIndex = b.src_queue
            s.dstQueueFamilyIndex = b.dst_queue
            s.buffer = b.buffer
            s.offset = b.offset
            s.size = b.size
        for i, b in enumerate(memory):
            s = self.memory[i]
            s.sType = vk.VK_STRUCTURE_TYPE_MEMORY_BARRIER_2
            _set_masks(s, b)
        d = self.dependency
        d.imageMemoryBarrierCount = len(images)
        d.pImageMemoryBarriers = self.images if images else ffi.NULL
        d.bufferMemoryBarrierCount = len(buffers)
        d.pBufferMemoryBarriers = self.buffers if buffers else ffi.NULL
        d.memoryBarrierCount = len(memory)
        d.pMemoryBarriers = self.memory if memory else ffi.NULL
        self.empty = not (images or buffers or memory)

    def set_image(self, index: int, image: Any) -> None:
        """Point barrier ``index`` at another ``VkImage`` (resize, temporal swap)."""
        self.images[index].image = image

    def set_buffer(self, index: int, buffer: Any) -> None:
        self.buffers[index].buffer = buffer

    def record(self, cmd: Any) -> None:
        if not self.empty:
            vk.lib.vkCmdPipelineBarrier2(cmd, self.dependency)
