"""Whole-image uploads and readbacks: every mip and layer in one copy and one submission.

The RHI's ``upload_image``/``readback_image`` move one mip of one layer per submission;
a baked IBL has ~100 such subresources, so the cache moves each image in one go, with
the RHI's barriers for such copies.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.formats import format_info
from himalaya.rhi.handles import ImageHandle
from himalaya.rhi.resources import Image
from himalaya.rhi.transfer import readback_barriers, upload_barriers

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

_ALIGNMENT = 16


def mip_shapes(image: Image) -> list[tuple[int, int, int, int]]:
    """(layers, h, w, channels) of every mip."""
    d = image.desc
    channels = format_info(d.format).channels
    return [(d.layers, *reversed(d.mip_size(m)[:2]), channels) for m in range(d.mips)]


def _layout_regions(image: Image) -> tuple[Any, list[tuple[int, int]]]:
    """Copy regions of every mip (all layers each) and their (offset, nbytes) in a buffer."""
    shapes = mip_shapes(image)
    texel = format_info(image.desc.format).bytes_per_texel
    regions = vk.ffi.new("VkBufferImageCopy[]", len(shapes))
    spans: list[tuple[int, int]] = []
    offset = 0
    for mip, (layers, h, w, _) in enumerate(shapes):
        nbytes = layers * h * w * texel
        r = regions[mip]
        r.bufferOffset = offset
        r.imageSubresource.aspectMask = image.aspect
        r.imageSubresource.mipLevel = mip
        r.imageSubresource.baseArrayLayer = 0
        r.imageSubresource.layerCount = layers
        r.imageExtent.width = w
        r.imageExtent.height = h
        r.imageExtent.depth = 1
        spans.append((offset, nbytes))
        offset += -(-nbytes // _ALIGNMENT) * _ALIGNMENT
    return regions, spans


def read_image(ctx: Context, handle: ImageHandle, layout: str) -> list[np.ndarray]:
    """Every mip as (layers, h, w, channels) in the format's own dtype (float16 stays
    float16, bit for bit); the image is in ``layout`` before and after."""
    image = ctx.resources.image(handle)
    regions, spans = _layout_regions(image)
    total = spans[-1][0] + spans[-1][1]
    staging = ctx.resources.create_buffer(
        f"readback:{image.name}", total, vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT, "readback"
    )
    try:
        buf = ctx.resources.buffer(staging)
        before, after = readback_barriers(image, layout, buf)

        def record(cmd: Any) -> None:
            before.record(cmd)
            vk.lib.vkCmdCopyImageToBuffer(
                cmd, image.vk, vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buf.vk,
                len(spans), regions,
            )
            after.record(cmd)

        ctx.commands.immediate(record)
        assert buf.mapped is not None
        dtype = format_info(image.desc.format).dtype
        return [
            buf.mapped[offset:offset + nbytes].view(dtype).reshape(shape).copy()
            for (offset, nbytes), shape in zip(spans, mip_shapes(image), strict=True)
        ]
    finally:
        ctx.resources.destroy(staging)


def write_image(
    ctx: Context, handle: ImageHandle, mips: Sequence[np.ndarray], final_layout: str
) -> None:
    """Fill every mip from (layers, h, w, channels) arrays; the old contents are discarded
    and the whole image ends in ``final_layout``."""
    image = ctx.resources.image(handle)
    shapes = mip_shapes(image)
    if len(mips) != len(shapes):
        raise ValueError(f"'{image.name}' has {len(shapes)} mips, got {len(mips)} arrays")
    for mip, (array, shape) in enumerate(zip(mips, shapes, strict=True)):
        if tuple(array.shape) != shape:
            raise ValueError(
                f"'{image.name}' mip {mip}: expected shape {shape}, got {tuple(array.shape)}"
            )
    regions, spans = _layout_regions(image)
    total = spans[-1][0] + spans[-1][1]
    staging = ctx.resources.create_buffer(
        f"upload:{image.name}", total, vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "upload"
    )
    try:
        buf = ctx.resources.buffer(staging)
        assert buf.mapped is not None
        dtype = format_info(image.desc.format).dtype
        for (offset, nbytes), array in zip(spans, mips, strict=True):
            data = np.ascontiguousarray(array, dtype=dtype)
            buf.mapped[offset:offset + nbytes] = data.reshape(-1).view(np.uint8)
        before, after = upload_barriers(image, final_layout)

        def record(cmd: Any) -> None:
            before.record(cmd)
            vk.lib.vkCmdCopyBufferToImage(
                cmd, buf.vk, image.vk, vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                len(spans), regions,
            )
            after.record(cmd)

        ctx.commands.immediate(record)
    finally:
        ctx.resources.destroy(staging)
