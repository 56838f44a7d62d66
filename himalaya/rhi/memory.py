"""Device-memory sub-allocator.

Large blocks per memory type, carved by a best-fit free list that honours alignment and
``bufferImageGranularity`` (linear and optimal-tiling resources never share a page).
Big images, and resources the driver wants dedicated, get their own ``VkDeviceMemory``.
Host-visible memory is mapped once, when the block is created, and stays mapped.
"""

from __future__ import annotations

import bisect
import logging
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from himalaya.rhi import vk

log = logging.getLogger("himalaya.vulkan")

MemoryUsage = Literal["device", "upload", "readback"]
ResourceKind = Literal["linear", "optimal"]

MiB = 1024 * 1024
DEFAULT_BLOCK_SIZE = 64 * MiB
DEDICATED_IMAGE_THRESHOLD = 16 * MiB

_DEVICE_LOCAL = vk.VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT
_HOST_VISIBLE = vk.VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT
_HOST_COHERENT = vk.VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
_HOST_CACHED = vk.VK_MEMORY_PROPERTY_HOST_CACHED_BIT

# usage -> (required, preferred, avoided) property flags
_USAGE_FLAGS: dict[str, tuple[int, int, int]] = {
    "device": (_DEVICE_LOCAL, 0, _HOST_VISIBLE),
    "upload": (_HOST_VISIBLE | _HOST_COHERENT, 0, _HOST_CACHED | _DEVICE_LOCAL),
    "readback": (_HOST_VISIBLE | _HOST_COHERENT, _HOST_CACHED, _DEVICE_LOCAL),
}


def _align_up(value: int, alignment: int) -> int:
    return (value + alignment - 1) // alignment * alignment


@dataclass(frozen=True)
class MemoryStats:
    """``bytes_allocated``/``allocation_count`` count sub-allocations inside blocks;
    ``bytes_reserved`` is all device memory held (blocks plus dedicated allocations)."""

    bytes_allocated: int
    bytes_reserved: int
    block_count: int
    dedicated_count: int
    allocation_count: int
    dedicated_bytes: int


@dataclass
class Allocation:
    memory: Any
    offset: int
    size: int
    memory_type: int
    # uint8 view of the mapped bytes, None for memory the host cannot see
    mapped: np.ndarray | None
    block: Block | None
    kind: ResourceKind

    @property
    def dedicated(self) -> bool:
        return self.block is None


class Block:
    """One ``VkDeviceMemory`` with a sorted free list and a map of live sub-allocations."""

    def __init__(self, memory: Any, size: int, memory_type: int, mapped: np.ndarray | None) -> None:
        self.memory = memory
        self.size = size
        self.memory_type = memory_type
        self.mapped = mapped
        self.free_offsets: list[int] = [0]
        self.free_sizes: dict[int, int] = {0: size}
        self.alloc_offsets: list[int] = []
        self.allocs: dict[int, tuple[int, ResourceKind]] = {}
        self.used = 0

    @property
    def empty(self) -> bool:
        return not self.allocs

    def _conflicts(self, kind: ResourceKind, other: ResourceKind, granularity: int) -> bool:
        return granularity > 1 and kind != other

    def try_allocate(
        self, size: int, alignment: int, kind: ResourceKind, granularity: int
    ) -> int | None:
        best: tuple[int, int, int] | None = None  # (free size, free offset, start)
        for off in self.free_offsets:
            free = self.free_sizes[off]
            if free < size or (best is not None and free >= best[0]):
                continue
            start = _align_up(off, alignment)
            i = bisect.bisect_left(self.alloc_offsets, off)
            if i > 0:
                prev = self.alloc_offsets[i - 1]
                prev_size, prev_kind = self.allocs[prev]
                prev_end = prev + prev_size
                if (
                    self._conflicts(kind, prev_kind, granularity)
                    and (prev_end - 1) // granularity == start // granularity
                ):
                    start = _align_up(start, granularity)
            end = start + size
            if end > off + free:
                continue
            if i < len(self.alloc_offsets):
                nxt = self.alloc_offsets[i]
                _, next_kind = self.allocs[nxt]
                if (
                    self._conflicts(kind, next_kind, granularity)
                    and (end - 1) // granularity == nxt // granularity
                ):
                    continue
            best = (free, off, start)
        if best is None:
            return None
        free, off, start = best
        self._take(off, free, start, size)
        bisect.insort(self.alloc_offsets, start)
        self.allocs[start] = (size, kind)
        self.used += size
        return start

    def _take(self, off: int, free: int, start: int, size: int) -> None:
        idx = bisect.bisect_left(self.free_offsets, off)
        del self.free_offsets[idx]
        del self.free_sizes[off]
        if start > off:
            self._insert_free(off, start - off)
        end = start + size
        if off + free > end:
            self._insert_free(end, off + free - end)

    def _insert_free(self, off: int, size: int) -> None:
        bisect.insort(self.free_offsets, off)
        self.free_sizes[off] = size

    def release(self, offset: int) -> None:
        size, _ = self.allocs.pop(offset)
        del self.alloc_offsets[bisect.bisect_left(self.alloc_offsets, offset)]
        self.used -= size
        start, end = offset, offset + size
        idx = bisect.bisect_left(self.free_offsets, start)
        # merge with the free range that ends where this one starts
        if idx > 0:
            prev = self.free_offsets[idx - 1]
            if prev + self.free_sizes[prev] == start:
                start = prev
                del self.free_offsets[idx - 1]
                del self.free_sizes[prev]
                idx -= 1
        # ... and with the one that starts where this one ends
        if idx < len(self.free_offsets) and self.free_offsets[idx] == end:
            end += self.free_sizes.pop(end)
            del self.free_offsets[idx]
        self._insert_free(start, end - start)


class Allocator:
    def __init__(
        self,
        device: Any,
        physical_device: Any,
        *,
        device_address: bool,
        buffer_image_granularity: int,
        block_size: int = DEFAULT_BLOCK_SIZE,
    ) -> None:
        self.device = device
        self.device_address = device_address
        self.granularity = max(1, buffer_image_granularity)
        props = vk.vkGetPhysicalDeviceMemoryProperties(physical_device)
        self.type_flags = [props.memoryTypes[i].propertyFlags for i in range(props.memoryTypeCount)]
        type_heaps = [props.memoryTypes[i].heapIndex for i in range(props.memoryTypeCount)]
        heap_sizes = [props.memoryHeaps[i].size for i in range(props.memoryHeapCount)]
        # Small heaps (integrated GPUs' carve-outs, BAR windows) get proportionally small blocks.
        self.block_sizes = [
            block_size if heap_sizes[h] > 1024 * MiB else max(MiB, heap_sizes[h] // 8)
            for h in type_heaps
        ]
        self.blocks: dict[int, list[Block]] = {}
        self.dedicated: dict[int, Allocation] = {}
        self._type_cache: dict[tuple[int, str], list[int]] = {}

        # Requirement queries run for every resource; their structs are built once.
        self._dedicated_req = vk.ffi.new("VkMemoryDedicatedRequirements*")
        self._dedicated_req.sType = vk.VK_STRUCTURE_TYPE_MEMORY_DEDICATED_REQUIREMENTS
        self._req2 = vk.ffi.new("VkMemoryRequirements2*")
        self._req2.sType = vk.VK_STRUCTURE_TYPE_MEMORY_REQUIREMENTS_2
        self._req2.pNext = self._dedicated_req
        self._buffer_req_info = vk.ffi.new("VkBufferMemoryRequirementsInfo2*")
        self._buffer_req_info.sType = vk.VK_STRUCTURE_TYPE_BUFFER_MEMORY_REQUIREMENTS_INFO_2
        self._image_req_info = vk.ffi.new("VkImageMemoryRequirementsInfo2*")
        self._image_req_info.sType = vk.VK_STRUCTURE_TYPE_IMAGE_MEMORY_REQUIREMENTS_INFO_2

    # -- memory type choice ------------------------------------------------------------

    def memory_types(self, type_bits: int, usage: MemoryUsage) -> list[int]:
        """Acceptable memory types for ``usage``, best first."""
        key = (type_bits, usage)
        cached = self._type_cache.get(key)
        if cached is not None:
            return cached
        required, preferred, avoided = _USAGE_FLAGS[usage]
        scored = []
        for i, flags in enumerate(self.type_flags):
            if not type_bits & (1 << i) or flags & required != required:
                continue
            score = bin(preferred & ~flags).count("1") + bin(avoided & flags).count("1")
            scored.append((score, i))
        if not scored and usage == "device":
            # no device-local type accepts this resource: any type will do
            scored = [(0, i) for i in range(len(self.type_flags)) if type_bits & (1 << i)]
        if not scored:
            raise RuntimeError(f"no memory type for usage '{usage}' in type bits {type_bits:#x}")
        result = [i for _, i in sorted(scored)]
        self._type_cache[key] = result
        return result

    def host_visible(self, memory_type: int) -> bool:
        return bool(self.type_flags[memory_type] & _HOST_VISIBLE)

    # -- raw device memory ---------------------------------------------------------------

    def _allocate_memory(
        self, size: int, memory_type: int, *, buffer: Any = None, image: Any = None
    ) -> tuple[Any, np.ndarray | None]:
        info = vk.ffi.new("VkMemoryAllocateInfo*")
        info.sType = vk.VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO
        info.allocationSize = size
        info.memoryTypeIndex = memory_type
        chain: Any = vk.ffi.NULL
        flags_info = dedicated_info = None
        if buffer is not None or image is not None:
            dedicated_info = vk.ffi.new("VkMemoryDedicatedAllocateInfo*")
            dedicated_info.sType = vk.VK_STRUCTURE_TYPE_MEMORY_DEDICATED_ALLOCATE_INFO
            if buffer is not None:
                dedicated_info.buffer = buffer
            if image is not None:
                dedicated_info.image = image
            chain = dedicated_info
        if self.device_address:
            flags_info = vk.ffi.new("VkMemoryAllocateFlagsInfo*")
            flags_info.sType = vk.VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO
            flags_info.flags = vk.VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT
            flags_info.pNext = chain
            chain = flags_info
        info.pNext = chain
        out = vk.ffi.new("VkDeviceMemory*")
        vk.check(vk.lib.vkAllocateMemory(self.device, info, vk.ffi.NULL, out), "vkAllocateMemory")
        memory = out[0]
        mapped = None
        if self.host_visible(memory_type):
            raw = vk.vkMapMemory(self.device, memory, 0, size, 0)
            mapped = np.frombuffer(raw, dtype=np.uint8)
        return memory, mapped

    # -- allocation ----------------------------------------------------------------------

    def allocate(
        self,
        size: int,
        alignment: int,
        type_bits: int,
        usage: MemoryUsage,
        *,
        kind: ResourceKind = "linear",
        dedicated: bool = False,
        buffer: Any = None,
        image: Any = None,
    ) -> Allocation:
        for memory_type in self.memory_types(type_bits, usage):
            try:
                if dedicated or size > self.block_sizes[memory_type] // 2:
                    return self._allocate_dedicated(size, memory_type, kind, buffer, image)
                return self._sub_allocate(size, alignment, memory_type, kind)
            except vk.VkErrorOutOfDeviceMemory:
                continue  # the heap is full: the next acceptable type may not be
        raise vk.VkErrorOutOfDeviceMemory(f"out of device memory allocating {size} bytes ({usage})")

    def _allocate_dedicated(
        self, size: int, memory_type: int, kind: ResourceKind, buffer: Any, image: Any
    ) -> Allocation:
        memory, mapped = self._allocate_memory(size, memory_type, buffer=buffer, image=image)
        alloc = Allocation(memory, 0, size, memory_type, mapped, None, kind)
        self.dedicated[id(alloc)] = alloc
        return alloc

    def _sub_allocate(
        self, size: int, alignment: int, memory_type: int, kind: ResourceKind
    ) -> Allocation:
        blocks = self.blocks.setdefault(memory_type, [])
        for block in blocks:
            if block.size - block.used < size:
                continue
            offset = block.try_allocate(size, alignment, kind, self.granularity)
            if offset is not None:
                return self._wrap(block, offset, size, kind)
        block_size = self.block_sizes[memory_type]
        memory, mapped = self._allocate_memory(block_size, memory_type)
        block = Block(memory, block_size, memory_type, mapped)
        blocks.append(block)
        offset = block.try_allocate(size, alignment, kind, self.granularity)
        if offset is None:
            raise RuntimeError(
                f"allocation of {size} bytes does not fit a fresh {block_size}-byte block"
            )
        return self._wrap(block, offset, size, kind)

    def _wrap(self, block: Block, offset: int, size: int, kind: ResourceKind) -> Allocation:
        mapped = block.mapped[offset : offset + size] if block.mapped is not None else None
        return Allocation(block.memory, offset, size, block.memory_type, mapped, block, kind)

    def free(self, alloc: Allocation) -> None:
        block = alloc.block
        if block is None:
            self.dedicated.pop(id(alloc))
            vk.lib.vkFreeMemory(self.device, alloc.memory, vk.ffi.NULL)
            return
        block.release(alloc.offset)
        if block.empty:
            blocks = self.blocks[block.memory_type]
            # keep one empty block per type so a free/allocate cycle does not thrash
            if sum(1 for b in blocks if b.empty) > 1:
                blocks.remove(block)
                vk.lib.vkFreeMemory(self.device, block.memory, vk.ffi.NULL)

    # -- resources -----------------------------------------------------------------------

    def allocate_buffer(self, buffer: Any, usage: MemoryUsage) -> Allocation:
        self._buffer_req_info.buffer = buffer
        vk.lib.vkGetBufferMemoryRequirements2(self.device, self._buffer_req_info, self._req2)
        req = self._req2.memoryRequirements
        dedicated = bool(
            self._dedicated_req.requiresDedicatedAllocation
            or self._dedicated_req.prefersDedicatedAllocation
        )
        alloc = self.allocate(
            req.size,
            req.alignment,
            req.memoryTypeBits,
            usage,
            kind="linear",
            dedicated=dedicated,
            buffer=buffer if dedicated else None,
        )
        vk.check(
            vk.lib.vkBindBufferMemory(self.device, buffer, alloc.memory, alloc.offset),
            "vkBindBufferMemory",
        )
        return alloc

    def allocate_image(
        self, image: Any, usage: MemoryUsage = "device", *, linear: bool = False
    ) -> Allocation:
        self._image_req_info.image = image
        vk.lib.vkGetImageMemoryRequirements2(self.device, self._image_req_info, self._req2)
        req = self._req2.memoryRequirements
        dedicated = bool(
            self._dedicated_req.requiresDedicatedAllocation
            or self._dedicated_req.prefersDedicatedAllocation
            or req.size > DEDICATED_IMAGE_THRESHOLD
        )
        alloc = self.allocate(
            req.size,
            req.alignment,
            req.memoryTypeBits,
            usage,
            kind="linear" if linear else "optimal",
            dedicated=dedicated,
            image=image if dedicated else None,
        )
        vk.check(
            vk.lib.vkBindImageMemory(self.device, image, alloc.memory, alloc.offset),
            "vkBindImageMemory",
        )
        return alloc

    def allocate_aliased(self, images: list[Any]) -> Allocation:
        """One allocation that every image of ``images`` is bound to, at its start: as
        large as the largest, aligned for the strictest, of a type all accept. The caller
        keeps their uses apart in time (render-graph aliasing)."""
        size, alignment, type_bits = 0, 1, ~0
        for image in images:
            self._image_req_info.image = image
            vk.lib.vkGetImageMemoryRequirements2(self.device, self._image_req_info, self._req2)
            req = self._req2.memoryRequirements
            size, alignment = max(size, req.size), max(alignment, req.alignment)
            type_bits &= req.memoryTypeBits
        if not type_bits & ((1 << len(self.type_flags)) - 1):
            raise ValueError("the images accept no memory type in common: they cannot alias")
        alloc = self.allocate(size, alignment, type_bits, "device", kind="optimal")
        for image in images:
            vk.check(vk.lib.vkBindImageMemory(self.device, image, alloc.memory, alloc.offset),
                     "vkBindImageMemory")
        return alloc

    # -- bookkeeping ---------------------------------------------------------------------

    def stats(self) -> MemoryStats:
        blocks = [b for bs in self.blocks.values() for b in bs]
        dedicated_bytes = sum(a.size for a in self.dedicated.values())
        return MemoryStats(
            bytes_allocated=sum(b.used for b in blocks),
            bytes_reserved=sum(b.size for b in blocks) + dedicated_bytes,
            block_count=len(blocks),
            dedicated_count=len(self.dedicated),
            allocation_count=sum(len(b.allocs) for b in blocks),
            dedicated_bytes=dedicated_bytes,
        )

    def destroy(self) -> None:
        live = sum(len(b.allocs) for bs in self.blocks.values() for b in bs) + len(self.dedicated)
        if live:
            log.warning("memory allocator destroyed with %d live allocations", live)
        for alloc in list(self.dedicated.values()):
            vk.lib.vkFreeMemory(self.device, alloc.memory, vk.ffi.NULL)
        self.dedicated.clear()
        for blocks in self.blocks.values():
            for block in blocks:
                vk.lib.vkFreeMemory(self.device, block.memory, vk.ffi.NULL)
        self.blocks.clear()
