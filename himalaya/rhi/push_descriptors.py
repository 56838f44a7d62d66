"""Per-pass push descriptors (set 2), prepared once and pushed with one raw call."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from himalaya.rhi import vk
from himalaya.rhi.handles import BufferHandle, ImageHandle
from himalaya.rhi.resources import Buffer, Image

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

# set 2: a pass's own slots, a bound set (PassDescriptorSet) or pushed descriptors
PASS_SET = 2

KIND_TO_TYPE: dict[str, int] = {
    "sampled": vk.VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
    "storage_image": vk.VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,
    "uniform_buffer": vk.VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
    "storage_buffer": vk.VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
    "acceleration_structure": vk.VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR,
}

_DEFAULT_LAYOUT = {"sampled": "SHADER_READ_ONLY_OPTIMAL", "storage_image": "GENERAL"}


def descriptor_type(kind: str) -> int:
    try:
        return KIND_TO_TYPE[kind]
    except KeyError:
        raise ValueError(
            f"unknown descriptor kind '{kind}' (known: {', '.join(KIND_TO_TYPE)})"
        ) from None


class PushDescriptorWriter:
    """The ``VkWriteDescriptorSet`` array of one pass's slots, binding i = kinds[i].

    Every nested struct (image/buffer infos, acceleration-structure writes) is owned
    here, so ``push`` issues ``vkCmdPushDescriptorSetKHR`` without building anything,
    and ``update`` patches one entry in place when a resource is recreated or swapped.
    """

    def __init__(
        self,
        ctx: Context,
        kinds: Sequence[str],
        resources: Sequence[Any] | None = None,
        *,
        sampler: str | Any = "linear_clamp",
    ) -> None:
        self.ctx = ctx
        self.kinds = tuple(kinds)
        self._push = ctx.descriptors.push_descriptor_fn
        self._default_sampler = (
            ctx.resources.sampler(sampler) if isinstance(sampler, str) else sampler
        )
        n = len(self.kinds)
        self.count = n
        ffi = vk.ffi
        self.writes = ffi.new("VkWriteDescriptorSet[]", max(1, n))
        self.image_infos = ffi.new("VkDescriptorImageInfo[]", max(1, n))
        self.buffer_infos = ffi.new("VkDescriptorBufferInfo[]", max(1, n))
        self.as_writes = ffi.new("VkWriteDescriptorSetAccelerationStructureKHR[]", max(1, n))
        self.as_handles = ffi.new("VkAccelerationStructureKHR[]", max(1, n))
        self._unset = set(range(n))
        for i, kind in enumerate(self.kinds):
            w = self.writes[i]
            w.sType = vk.VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET
            w.dstBinding = i
            w.descriptorCount = 1
            w.descriptorType = descriptor_type(kind)
            if kind in ("sampled", "storage_image"):
                w.pImageInfo = ffi.addressof(self.image_infos, i)
            elif kind in ("uniform_buffer", "storage_buffer"):
                w.pBufferInfo = ffi.addressof(self.buffer_infos, i)
            else:
                a = self.as_writes[i]
                a.sType = vk.VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET_ACCELERATION_STRUCTURE_KHR
                a.accelerationStructureCount = 1
                a.pAccelerationStructures = ffi.addressof(self.as_handles, i)
                w.pNext = ffi.addressof(self.as_writes, i)
        if resources is not None:
            if len(resources) != n:
                raise ValueError(f"{n} descriptor kinds but {len(resources)} resources")
            for i, resource in enumerate(resources):
                if resource is not None:
                    self.update(i, resource)

    def update(
        self,
        i: int,
        resource: Any,
        *,
        sampler: Any = None,
        layout: str | int | None = None,
        view: Any = None,
        offset: int = 0,
        size: int | None = None,
    ) -> None:
        """Point binding ``i`` at an image, a buffer (object or handle) or an AS."""
        kind = self.kinds[i]
        if isinstance(resource, ImageHandle | BufferHandle):
            resource = self.ctx.resources.get(resource)
        if kind in ("sampled", "storage_image"):
            if not isinstance(resource, Image):
                raise TypeError(f"binding {i} ({kind}) needs an image, got {resource!r}")
            info = self.image_infos[i]
            info.imageView = view if view is not None else resource.view
            if layout is None:
                depth = resource.aspect & vk.VK_IMAGE_ASPECT_DEPTH_BIT
                layout = (
                    "DEPTH_READ_ONLY_OPTIMAL"
                    if depth and kind == "sampled"
                    else _DEFAULT_LAYOUT[kind]
                )
            info.imageLayout = vk.layout(layout)
            if kind == "sampled":
                info.sampler = (
                    self._default_sampler
                    if sampler is None
                    else (
                        self.ctx.resources.sampler(sampler) if isinstance(sampler, str) else sampler
                    )
                )
        elif kind in ("uniform_buffer", "storage_buffer"):
            if not isinstance(resource, Buffer):
                raise TypeError(f"binding {i} ({kind}) needs a buffer, got {resource!r}")
            info = self.buffer_infos[i]
            info.buffer = resource.vk
            info.offset = offset
            info.range = vk.VK_WHOLE_SIZE if size is None else size
        else:
            self.as_handles[i] = getattr(resource, "vk", resource)
        self._unset.discard(i)

    def push(self, cmd: Any, bind_point: int, layout: Any) -> None:
        if self._unset:
            missing = ", ".join(f"{i} ({self.kinds[i]})" for i in sorted(self._unset))
            raise RuntimeError(f"push descriptors: bindings never written: {missing}")
        if self.count:
            self._push(cmd, bind_point, layout, PASS_SET, self.count, self.writes)
