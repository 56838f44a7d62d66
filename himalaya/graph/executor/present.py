"""Frames that end on a swapchain image: the submitter's semaphores and the screenshot
copy recorded just before the image is presented."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.barriers import BarrierBatch, BufferBarrier, ImageBarrier
from himalaya.rhi.context import Context
from himalaya.rhi.formats import format_info
from himalaya.rhi.handles import BufferHandle
from himalaya.rhi.resources import Image
from himalaya.rhi.swapchain import PresentTarget

__all__ = ["Capture", "PresentSync", "PresentTarget"]


@dataclass(frozen=True)
class PresentSync:
    """The submitter's view of a PresentTarget: which segments wait and signal."""

    acquired: Any
    rendered: Any
    wait_segment: int
    signal_segment: int


class Capture:
    """A host-visible copy of an image taken at the end of a frame's rendering."""

    def __init__(self, ctx: Context, image: Image, frame: int = 0) -> None:
        self.ctx = ctx
        self.image = image
        self.frame = frame
        info = format_info(image.desc.format)
        self.shape = (image.desc.height, image.desc.width, info.channels)
        self.format = image.desc.format
        nbytes = image.desc.width * image.desc.height * info.bytes_per_texel
        self.buffer: BufferHandle | None = ctx.resources.create_buffer(
            f"capture:{image.name}", nbytes, vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT, "readback")

    def record(self, cmd: Any, layout: str) -> None:
        """Copy the image, which is in ``layout`` and stays in it."""
        img = self.image
        assert self.buffer is not None
        to_src = ImageBarrier(img.vk, img.aspect, "COLOR_ATTACHMENT_OUTPUT",
                              "COLOR_ATTACHMENT_WRITE", "COPY", "TRANSFER_READ", layout,
                              "TRANSFER_SRC_OPTIMAL")
        back = ImageBarrier(img.vk, img.aspect, "COPY", "TRANSFER_READ",
                            "COLOR_ATTACHMENT_OUTPUT", "COLOR_ATTACHMENT_WRITE",
                            "TRANSFER_SRC_OPTIMAL", layout)
        BarrierBatch([to_src]).record(cmd)
        region = vk.VkBufferImageCopy(
            bufferOffset=0, bufferRowLength=0, bufferImageHeight=0,
            imageSubresource=vk.VkImageSubresourceLayers(
                aspectMask=img.aspect, mipLevel=0, baseArrayLayer=0, layerCount=1),
            imageOffset=vk.VkOffset3D(x=0, y=0, z=0),
            imageExtent=vk.VkExtent3D(width=img.desc.width, height=img.desc.height, depth=1))
        buf = self.ctx.resources.buffer(self.buffer)
        vk.vkCmdCopyImageToBuffer(cmd, img.vk, vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                                  buf.vk, 1, [region])
        BarrierBatch([back], [BufferBarrier(buf.vk, "COPY", "TRANSFER_WRITE", "HOST",
                                            "HOST_READ")]).record(cmd)

    def result(self) -> np.ndarray:
        """The pixels as RGBA (h, w, 4) uint8 (BGRA swapchain formats are swizzled); call
        after the frame has completed. Frees the copy."""
        assert self.buffer is not None
        buf = self.ctx.resources.buffer(self.buffer)
        pixels = np.array(buf.mapped[: int(np.prod(self.shape))]).reshape(self.shape)
        self.ctx.resources.destroy(self.buffer)
        self.buffer = None
        if self.format.startswith("bgra"):
            pixels = pixels[..., [2, 1, 0, 3]]
        return pixels
