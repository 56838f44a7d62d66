"""Set 1: bindless arrays of 2D textures and cubemaps, with default textures."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.handles import ImageHandle
from himalaya.rhi.resources import Image

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

TEXTURE_BINDING = 0
CUBEMAP_BINDING = 1

WHITE = 0
BLACK = 1
FLAT_NORMAL = 2
CUBE_BLACK = 0

# position of the black cubemap in BindlessTable.defaults (after the three 2D defaults)
_CUBE_DEFAULT_SLOT = 3


class _Slots:
    def __init__(self, capacity: int, reserved: int) -> None:
        self.capacity = capacity
        self.reserved = reserved
        self.next = reserved
        self.free: list[int] = []
        self.live: set[int] = set()

    def take(self, what: str) -> int:
        if self.free:
            index = self.free.pop()
        elif self.next < self.capacity:
            index = self.next
            self.next += 1
        else:
            raise RuntimeError(f"bindless {what} table is full ({self.capacity} entries)")
        self.live.add(index)
        return index

    def give(self, index: int, what: str) -> None:
        if index < self.reserved:
            raise ValueError(f"bindless {what} {index} is a default and cannot be released")
        if index not in self.live:
            raise ValueError(f"bindless {what} {index} is not registered")
        self.live.remove(index)
        self.free.append(index)


class BindlessTable:
    """Indices into the set-1 arrays; shaders use them straight from material data.

    Released entries are pointed back at the default white texture / black cubemap so
    that a stale index samples something valid instead of a destroyed view.
    """

    def __init__(
        self, ctx: Context, descriptor_set: Any, texture_capacity: int, cube_capacity: int
    ) -> None:
        self.ctx = ctx
        self.device = ctx.device
        self.set = descriptor_set
        self.textures = _Slots(texture_capacity, 3)
        self.cubemaps = _Slots(cube_capacity, 1)
        self._image_info = vk.ffi.new("VkDescriptorImageInfo*")
        self._write = vk.ffi.new("VkWriteDescriptorSet*")
        self._write.sType = vk.VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET
        self._write.dstSet = descriptor_set
        self._write.descriptorCount = 1
        self._write.descriptorType = vk.VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER
        self._write.pImageInfo = self._image_info
        self.defaults: list[ImageHandle] = []
        self._create_defaults()

    def _create_defaults(self) -> None:
        from himalaya.rhi.transfer import upload_image

        res = self.ctx.resources
        texels = {
            WHITE: ("default_white", (255, 255, 255, 255)),
            BLACK: ("default_black", (0, 0, 0, 255)),
            FLAT_NORMAL: ("default_flat_normal", (128, 128, 255, 255)),
        }
        for name, rgba in texels.values():
            handle = res.create_image(name, ImageDesc("rgba8", 1, 1))
            upload_image(
                self.ctx,
                handle,
                np.array(rgba, np.uint8).reshape(1, 1, 4),
                "SHADER_READ_ONLY_OPTIMAL",
            )
            self.defaults.append(handle)
        cube = res.create_image("default_cube_black", ImageDesc("rgba8", 1, 1, layers=6, cube=True))
        upload_image(
            self.ctx,
            cube,
            np.tile(np.array([0, 0, 0, 255], np.uint8), (6, 1, 1, 1)),
            "SHADER_READ_ONLY_OPTIMAL",
        )
        self.defaults.append(cube)
        # Every entry starts as a default, so any in-range index samples something valid.
        white, cube_black = res.image(self.defaults[WHITE]), res.image(cube)
        self._fill(TEXTURE_BINDING, 0, self.textures.capacity, white, res.sampler("linear_repeat"))
        self._fill(
            CUBEMAP_BINDING, 0, self.cubemaps.capacity, cube_black, res.sampler("linear_clamp")
        )
        for index in (BLACK, FLAT_NORMAL):
            self._put(
                TEXTURE_BINDING,
                index,
                res.image(self.defaults[index]),
                res.sampler("linear_repeat"),
            )

    def _fill(self, binding: int, first: int, count: int, image: Image, sampler: Any) -> None:
        infos = vk.ffi.new("VkDescriptorImageInfo[]", count)
        layout = vk.layout("SHADER_READ_ONLY_OPTIMAL")
        for i in range(count):
            infos[i].imageView = image.view
            infos[i].sampler = sampler
            infos[i].imageLayout = layout
        write = vk.ffi.new("VkWriteDescriptorSet*")
        write.sType = vk.VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET
        write.dstSet = self.set
        write.dstBinding = binding
        write.dstArrayElement = first
        write.descriptorCount = count
        write.descriptorType = vk.VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER
        write.pImageInfo = infos
        vk.lib.vkUpdateDescriptorSets(self.device, 1, write, 0, vk.ffi.NULL)

    def _put(
        self,
        binding: int,
        index: int,
        image: Image,
        sampler: Any,
        layout: str = "SHADER_READ_ONLY_OPTIMAL",
    ) -> None:
        self._image_info.imageView = image.view
        self._image_info.sampler = sampler
        self._image_info.imageLayout = vk.layout(layout)
        self._write.dstBinding = binding
        self._write.dstArrayElement = index
        vk.lib.vkUpdateDescriptorSets(self.device, 1, self._write, 0, vk.ffi.NULL)

    def _resolve(self, image: ImageHandle | Image) -> Image:
        return image if isinstance(image, Image) else self.ctx.resources.image(image)

    def _sampler(self, sampler: str | Any) -> Any:
        return self.ctx.resources.sampler(sampler) if isinstance(sampler, str) else sampler

    def register_texture(
        self,
        image: ImageHandle | Image,
        sampler: str | Any = "linear_repeat",
        layout: str = "SHADER_READ_ONLY_OPTIMAL",
    ) -> int:
        """Index of ``image`` in ``textures[]``; the image must be in ``layout`` when sampled."""
        img = self._resolve(image)
        if img.desc.cube:
            raise ValueError(f"'{img.name}' is a cubemap: use register_cubemap")
        index = self.textures.take("texture")
        self._put(TEXTURE_BINDING, index, img, self._sampler(sampler), layout)
        return index

    def register_cubemap(
        self,
        image: ImageHandle | Image,
        sampler: str | Any = "linear_clamp",
        layout: str = "SHADER_READ_ONLY_OPTIMAL",
    ) -> int:
        img = self._resolve(image)
        if not img.desc.cube:
            raise ValueError(f"'{img.name}' is not a cubemap")
        index = self.cubemaps.take("cubemap")
        self._put(CUBEMAP_BINDING, index, img, self._sampler(sampler), layout)
        return index

    def release_texture(self, index: int) -> None:
        self.textures.give(index, "texture")
        res = self.ctx.resources
        self._put(
            TEXTURE_BINDING, index, res.image(self.defaults[WHITE]), res.sampler("linear_repeat")
        )

    def release_cubemap(self, index: int) -> None:
        self.cubemaps.give(index, "cubemap")
        res = self.ctx.resources
        self._put(
            CUBEMAP_BINDING,
            index,
            res.image(self.defaults[_CUBE_DEFAULT_SLOT]),
            res.sampler("linear_clamp"),
        )

    @property
    def texture_count(self) -> int:
        return len(self.textures.live)

    def destroy(self) -> None:
        for handle in self.defaults:
            self.ctx.resources.destroy(handle)
        self.defaults.clear()
