"""Buffers, images and samplers behind generation-counted handles."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, overload

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.debug import DebugUtils
from himalaya.rhi.desc import ImageDesc, SamplerDesc
from himalaya.rhi.formats import format_info
from himalaya.rhi.handles import BufferHandle, ImageHandle, SlotTable, StaleHandleError
from himalaya.rhi.memory import Allocation, Allocator, MemoryUsage
from himalaya.rhi.samplers import SamplerCache

__all__ = [
    "Buffer",
    "BufferHandle",
    "Image",
    "ImageDesc",
    "ImageHandle",
    "ResourcePool",
    "SamplerDesc",
    "StaleHandleError",
]

_DEVICE_ADDRESS_USAGES = (
    vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
    | vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT
    | vk.VK_BUFFER_USAGE_INDEX_BUFFER_BIT
    | vk.VK_BUFFER_USAGE_VERTEX_BUFFER_BIT
    | vk.VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT
    | vk.VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_STORAGE_BIT_KHR
    | vk.VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR
    | vk.VK_BUFFER_USAGE_SHADER_BINDING_TABLE_BIT_KHR
)


class Buffer:
    __slots__ = ("address", "allocation", "mapped", "memory", "name", "size", "usage", "vk")

    def __init__(
        self,
        name: str,
        handle: Any,
        size: int,
        usage: int,
        memory: MemoryUsage,
        allocation: Allocation,
        address: int,
    ) -> None:
        self.name = name
        self.vk = handle
        self.size = size
        self.usage = usage
        self.memory = memory
        self.allocation = allocation
        self.address = address
        # host-visible memory: a persistent uint8 view of exactly this buffer's bytes
        self.mapped: np.ndarray | None = (
            allocation.mapped[:size] if allocation.mapped is not None else None
        )

    def __repr__(self) -> str:
        return f"Buffer('{self.name}', {self.size} bytes, {self.memory})"


def _view_type(desc: ImageDesc, layer_count: int) -> int:
    if desc.depth > 1:
        return vk.VK_IMAGE_VIEW_TYPE_3D
    if desc.cube and layer_count % 6 == 0:
        return vk.VK_IMAGE_VIEW_TYPE_CUBE if layer_count == 6 else vk.VK_IMAGE_VIEW_TYPE_CUBE_ARRAY
    return vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY if layer_count > 1 else vk.VK_IMAGE_VIEW_TYPE_2D


class Image:
    __slots__ = (
        "_device",
        "_views",
        "allocation",
        "aspect",
        "desc",
        "format",
        "name",
        "owned",
        "view",
        "vk",
    )

    def __init__(
        self,
        device: Any,
        name: str,
        handle: Any,
        desc: ImageDesc,
        allocation: Allocation | None,
        *,
        owned: bool = True,
    ) -> None:
        self._device = device
        self.name = name
        self.vk = handle
        self.desc = desc
        self.allocation = allocation
        self.owned = owned
        info = format_info(desc.format)
        self.format = vk.vk_format(desc.format)
        self.aspect = vk.VK_IMAGE_ASPECT_DEPTH_BIT if info.depth else vk.VK_IMAGE_ASPECT_COLOR_BIT
        self._views: dict[tuple[int, int, int, int, int], Any] = {}
        self.view = self.subview()

    def subview(
        self,
        base_mip: int = 0,
        mip_count: int | None = None,
        base_layer: int = 0,
        layer_count: int | None = None,
        view_type: int | None = None,
    ) -> Any:
        """A ``VkImageView`` of a mip/layer range, created on first use and cached."""
        d = self.desc
        mips = d.mips - base_mip if mip_count is None else mip_count
        layers = d.layers - base_layer if layer_count is None else layer_count
        if view_type is None:
            view_type = _view_type(d, layers)
        key = (base_mip, mips, base_layer, layers, view_type)
        view = self._views.get(key)
        if view is None:
            info = vk.VkImageViewCreateInfo(
                image=self.vk,
                viewType=view_type,
                format=self.format,
                subresourceRange=vk.VkImageSubresourceRange(
                    aspectMask=self.aspect,
                    baseMipLevel=base_mip,
                    levelCount=mips,
                    baseArrayLayer=base_layer,
                    layerCount=layers,
                ),
            )
            view = vk.vkCreateImageView(self._device, info, None)
            self._views[key] = view
        return view

    def mip_view(self, mip: int) -> Any:
        return self.subview(base_mip=mip, mip_count=1)

    def mip_array_view(self, mip: int, base_layer: int = 0, layer_count: int | None = None) -> Any:
        """One mip of some layers, seen as a 2D array where there are several (as storage
        images and layered attachments see a cube's faces)."""
        layers = self.desc.layers - base_layer if layer_count is None else layer_count
        array = vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY if layers > 1 else None
        return self.subview(mip, 1, base_layer, layers, view_type=array)

    def layer_view(self, layer: int, mip: int = 0) -> Any:
        return self.subview(base_mip=mip, mip_count=1, base_layer=layer, layer_count=1)

    def destroy_views(self) -> None:
        for view in self._views.values():
            vk.vkDestroyImageView(self._device, view, None)
        self._views.clear()

    def __repr__(self) -> str:
        d = self.desc
        size = f"{d.width}x{d.height}"
        return f"Image('{self.name}', {d.format} {size}, mips={d.mips}, layers={d.layers})"


def _sharing(families: tuple[int, ...]) -> dict[str, Any]:
    distinct = sorted(set(families))
    if len(distinct) < 2:
        return {"sharingMode": vk.VK_SHARING_MODE_EXCLUSIVE}
    return {
        "sharingMode": vk.VK_SHARING_MODE_CONCURRENT,
        "queueFamilyIndexCount": len(distinct),
        "pQueueFamilyIndices": distinct,
    }


class ResourcePool:
    def __init__(
        self,
        device: Any,
        allocator: Allocator,
        debug: DebugUtils,
        samplers: SamplerCache,
        *,
        device_address: bool,
        completed_value: Callable[[], int],
    ) -> None:
        self.device = device
        self.memory = allocator
        self.debug = debug
        self.samplers = samplers
        self.device_address = device_address
        self._completed_value = completed_value
        self.images: SlotTable[ImageHandle, Image] = SlotTable("image", ImageHandle)
        self.buffers: SlotTable[BufferHandle, Buffer] = SlotTable("buffer", BufferHandle)
        # objects whose handles are already stale, destroyed once the GPU passes a value
        self._deferred: list[tuple[int, Image | Buffer]] = []

    # -- creation ------------------------------------------------------------------------

    def create_buffer(
        self,
        name: str,
        size: int,
        usage: int,
        memory: MemoryUsage = "device",
        *,
        queue_families: tuple[int, ...] = (),
    ) -> BufferHandle:
        """``queue_families`` with two or more distinct families: concurrent sharing."""
        if size <= 0:
            raise ValueError(f"buffer '{name}': size must be positive, got {size}")
        if self.device_address and usage & _DEVICE_ADDRESS_USAGES:
            usage |= vk.VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT
        info = vk.VkBufferCreateInfo(
            size=size, usage=usage, **_sharing(queue_families)
        )
        handle = vk.vkCreateBuffer(self.device, info, None)
        try:
            allocation = self.memory.allocate_buffer(handle, memory)
        except Exception:
            vk.vkDestroyBuffer(self.device, handle, None)
            raise
        address = 0
        if usage & vk.VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT:
            address = vk.buffer_device_address(self.device, handle)
        self.debug.set_name(handle, vk.VK_OBJECT_TYPE_BUFFER, name)
        return self.buffers.insert(
            Buffer(name, handle, size, usage, memory, allocation, address), name
        )

    def create_image(self, name: str, desc: ImageDesc) -> ImageHandle:
        handle = self._vk_image(desc)
        try:
            allocation = self.memory.allocate_image(handle)
        except Exception:
            vk.vkDestroyImage(self.device, handle, None)
            raise
        return self._insert_image(name, handle, desc, allocation)

    def create_aliased_images(
        self, named: list[tuple[str, ImageDesc]]
    ) -> list[ImageHandle]:
        """Images that share one piece of memory (their uses must not overlap in time).
        The first owns the memory: destroy them together."""
        handles: list[Any] = []
        try:
            for _, desc in named:
                handles.append(self._vk_image(desc))
            allocation = self.memory.allocate_aliased(handles)
        except Exception:
            for h in handles:
                vk.vkDestroyImage(self.device, h, None)
            raise
        return [self._insert_image(name, h, desc, allocation if i == 0 else None)
                for i, ((name, desc), h) in enumerate(zip(named, handles, strict=True))]

    def _insert_image(
        self, name: str, handle: Any, desc: ImageDesc, allocation: Allocation | None
    ) -> ImageHandle:
        image = Image(self.device, name, handle, desc, allocation)
        self.debug.set_name(handle, vk.VK_OBJECT_TYPE_IMAGE, name)
        self.debug.set_name(image.view, vk.VK_OBJECT_TYPE_IMAGE_VIEW, name)
        return self.images.insert(image, name)

    def _vk_image(self, desc: ImageDesc) -> Any:
        flags = vk.VK_IMAGE_CREATE_CUBE_COMPATIBLE_BIT if desc.cube else 0
        info = vk.VkImageCreateInfo(
            flags=flags,
            imageType=vk.VK_IMAGE_TYPE_3D if desc.depth > 1 else vk.VK_IMAGE_TYPE_2D,
            format=vk.vk_format(desc.format),
            extent=vk.VkExtent3D(desc.width, desc.height, desc.depth),
            mipLevels=desc.mips,
            arrayLayers=desc.layers,
            samples=desc.samples,
            tiling=vk.VK_IMAGE_TILING_OPTIMAL,
            usage=desc.usage,
            **_sharing(desc.queue_families),
            initialLayout=vk.VK_IMAGE_LAYOUT_UNDEFINED,
        )
        return vk.vkCreateImage(self.device, info, None)

    def import_image(self, name: str, handle: Any, desc: ImageDesc) -> ImageHandle:
        """Register an image someone else owns (a swapchain image): views only are ours."""
        image = Image(self.device, name, handle, desc, None, owned=False)
        self.debug.set_name(image.view, vk.VK_OBJECT_TYPE_IMAGE_VIEW, name)
        return self.images.insert(image, name)

    def sampler(self, which: str | SamplerDesc) -> Any:
        return self.samplers.get(which)

    # -- lookup --------------------------------------------------------------------------

    @overload
    def get(self, handle: ImageHandle) -> Image: ...
    @overload
    def get(self, handle: BufferHandle) -> Buffer: ...
    def get(self, handle: ImageHandle | BufferHandle) -> Image | Buffer:
        if type(handle) is ImageHandle:
            return self.images.get(handle)
        if type(handle) is BufferHandle:
            return self.buffers.get(handle)
        raise TypeError(f"not a resource handle: {handle!r}")

    def image(self, handle: ImageHandle) -> Image:
        return self.images.get(handle)

    def buffer(self, handle: BufferHandle) -> Buffer:
        return self.buffers.get(handle)

    def live_count(self) -> int:
        return self.images.live + self.buffers.live

    # -- destruction ---------------------------------------------------------------------

    def destroy(self, handle: ImageHandle | BufferHandle, *, after: int | None = None) -> None:
        """Destroy now, or once the context's timeline reaches ``after``.

        Either way the handle goes stale immediately.
        """
        table = self.images if type(handle) is ImageHandle else self.buffers
        obj = table.remove(handle)  # type: ignore[arg-type]
        if after is None or after <= self._completed_value():
            self._destroy_object(obj)
        else:
            self._deferred.append((after, obj))

    def collect(self) -> int:
        """Destroy deferred objects the GPU is done with; returns how many."""
        if not self._deferred:
            return 0
        done = self._completed_value()
        keep, ready = [], []
        for entry in self._deferred:
            (ready if entry[0] <= done else keep).append(entry)
        self._deferred = keep
        for _, obj in ready:
            self._destroy_object(obj)
        return len(ready)

    def _destroy_object(self, obj: Image | Buffer) -> None:
        if isinstance(obj, Image):
            obj.destroy_views()
            if obj.owned:
                vk.vkDestroyImage(self.device, obj.vk, None)
        else:
            vk.vkDestroyBuffer(self.device, obj.vk, None)
        if obj.allocation is not None:
            self.memory.free(obj.allocation)

    def destroy_all(self) -> None:
        """Context shutdown: everything, images before buffers, then samplers."""
        for _, obj in self._deferred:
            self._destroy_object(obj)
        self._deferred.clear()
        for handle, _ in self.images.items():
            self._destroy_object(self.images.remove(handle))
        for handle, _ in self.buffers.items():
            self._destroy_object(self.buffers.remove(handle))
        self.samplers.destroy()
