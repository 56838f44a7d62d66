"""Synchronous uploads and readbacks of images and buffers, and the image copy a
readback records (which the executor also records after a frame, without waiting).

Each call records its own synchronization2 barriers (conservative on the far side:
ALL_COMMANDS / MEMORY_READ|WRITE, since the caller's previous and next uses are
unknown), submits through ``ctx.commands.immediate`` and waits.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.barriers import BarrierBatch, BufferBarrier, ImageBarrier
from himalaya.rhi.formats import format_info
from himalaya.rhi.handles import BufferHandle, ImageHandle
from himalaya.rhi.resources import Buffer, Image

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

_ANY_STAGE = "ALL_COMMANDS"
_ANY_READ_WRITE = ("MEMORY_READ", "MEMORY_WRITE")


def _image(ctx: Context, image: ImageHandle | Image) -> Image:
    return image if isinstance(image, Image) else ctx.resources.image(image)


def _buffer(ctx: Context, buffer: BufferHandle | Buffer) -> Buffer:
    return buffer if isinstance(buffer, Buffer) else ctx.resources.buffer(buffer)


def _copy_region(image: Image, mip: int, layer: int, layers: int, buffer_offset: int) -> Any:
    w, h, d = image.desc.mip_size(mip)
    region = vk.ffi.new("VkBufferImageCopy*")
    region.bufferOffset = buffer_offset
    sub = region.imageSubresource
    sub.aspectMask = image.aspect
    sub.mipLevel = mip
    sub.baseArrayLayer = layer
    sub.layerCount = layers
    region.imageExtent.width = w
    region.imageExtent.height = h
    region.imageExtent.depth = d
    return region


class ImageCopy:
    """A host-visible copy of one mip of one layer of an image: ``record`` it into a
    command buffer, read ``texels`` once that command buffer has run. ``readback_image``
    waits for it; a frame's readback (the executor's ``read_later``) polls instead.

    The image is in ``layout`` before the recorded copy and is left in it afterwards.
    """

    def __init__(
        self, ctx: Context, handle: ImageHandle | Image, layout: str, mip: int = 0,
        layer: int = 0
    ) -> None:
        image = _image(ctx, handle)
        if vk.layout(layout) == vk.VK_IMAGE_LAYOUT_UNDEFINED:
            raise ValueError(
                f"cannot read back '{image.name}' from layout UNDEFINED: its contents are "
                "undefined"
            )
        self.ctx = ctx
        self.image = image
        self.layout = layout
        self.mip, self.layer = mip, layer
        self.info = format_info(image.desc.format)
        w, h, d = image.desc.mip_size(mip)
        self.shape = (h, w, self.info.channels) if d == 1 else (d, h, w, self.info.channels)
        self.nbytes = w * h * d * self.info.bytes_per_texel
        self.staging: BufferHandle | None = ctx.resources.create_buffer(
            f"readback:{image.name}", self.nbytes, vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT,
            "readback"
        )

    def record(self, cmd: Any) -> None:
        assert self.staging is not None
        buf = self.ctx.resources.buffer(self.staging)
        sub = {"base_mip": self.mip, "mip_count": 1, "base_layer": self.layer,
               "layer_count": 1}
        before, after = readback_barriers(self.image, self.layout, buf, sub)
        region = _copy_region(self.image, self.mip, self.layer, 1, 0)
        before.record(cmd)
        vk.lib.vkCmdCopyImageToBuffer(
            cmd, self.image.vk, vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buf.vk, 1, region
        )
        after.record(cmd)

    def texels(self, *, widen: bool = True) -> np.ndarray:
        """The copied texels (float16 as float32 when ``widen``); the recorded copy must
        have run. Frees the staging buffer."""
        texels = self.view().copy()
        self.destroy()
        if widen and texels.dtype == np.float16:
            texels = texels.astype(np.float32)
        return texels

    def view(self) -> np.ndarray:
        """The copied texels in place, in the mapped staging memory (read-only, no copy);
        valid until ``destroy``. The recorded copy must have run."""
        assert self.staging is not None, "read once"
        buf = self.ctx.resources.buffer(self.staging)
        assert buf.mapped is not None
        texels = buf.mapped[: self.nbytes].view(self.info.dtype).reshape(self.shape)
        texels.flags.writeable = False
        return texels

    def destroy(self, after: int | None = None) -> None:
        """Free the staging buffer (once the timeline reaches ``after``: a copy that may
        still be running)."""
        if self.staging is not None:
            self.ctx.resources.destroy(self.staging, after=after)
            self.staging = None


def readback_image(
    ctx: Context, handle: ImageHandle | Image, layout: str, mip: int = 0, layer: int = 0
) -> np.ndarray:
    """Copy one mip of one layer to the host as (h, w, channels); float16 becomes float32.

    The image is in ``layout`` before the call and is left in it afterwards.
    """
    copy = ImageCopy(ctx, handle, layout, mip, layer)
    try:
        ctx.commands.immediate(copy.record)
        return copy.texels()
    finally:
        copy.destroy()


def _staging_bytes(
    ctx: Context, data: np.ndarray, name: str
) -> tuple[Any, int, BufferHandle | None]:
    """Place ``data`` in the staging ring, or in a temporary buffer when it is too big."""
    nbytes = data.nbytes
    if nbytes <= ctx.staging.capacity // 2:
        slice_ = ctx.staging.allocate(nbytes, 16)
        slice_.array[:] = data.reshape(-1).view(np.uint8)
        return slice_.buffer, slice_.offset, None
    temp = ctx.resources.create_buffer(
        f"staging:{name}", nbytes, vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "upload"
    )
    buf = ctx.resources.buffer(temp)
    assert buf.mapped is not None
    buf.mapped[:nbytes] = data.reshape(-1).view(np.uint8)
    return buf.vk, 0, temp



def readback_barriers(
    image: Any, layout: str, buffer: Buffer, sub: dict[str, int] | None = None
) -> tuple[BarrierBatch, BarrierBatch]:
    """From ``layout`` into TRANSFER_SRC_OPTIMAL before a copy into ``buffer``, and back
    after it, with the copy made visible to the host; for the subresources ``sub`` names
    (default: all). The far sides are conservative: the callers' uses are unknown."""
    sub = sub or {}
    before = BarrierBatch(images=[ImageBarrier(
        image.vk, image.aspect, _ANY_STAGE, "MEMORY_WRITE", "COPY", "TRANSFER_READ",
        layout, "TRANSFER_SRC_OPTIMAL", **sub)])
    after = BarrierBatch(
        images=[ImageBarrier(
            image.vk, image.aspect, "COPY", "TRANSFER_READ", _ANY_STAGE, _ANY_READ_WRITE,
            "TRANSFER_SRC_OPTIMAL", layout, **sub)],
        buffers=[BufferBarrier(buffer.vk, "COPY", "TRANSFER_WRITE", "HOST", "HOST_READ")])
    return before, after


def upload_barriers(
    image: Any, final_layout: str, sub: dict[str, int] | None = None
) -> tuple[BarrierBatch, BarrierBatch]:
    """Into TRANSFER_DST_OPTIMAL (contents discarded) before a copy, and out to
    ``final_layout`` after it, for the subresources ``sub`` names (default: all)."""
    sub = sub or {}
    before = BarrierBatch(images=[ImageBarrier(
        image.vk, image.aspect, _ANY_STAGE, "MEMORY_WRITE", "COPY", "TRANSFER_WRITE",
        "UNDEFINED", "TRANSFER_DST_OPTIMAL", **sub)])
    after = BarrierBatch(images=[ImageBarrier(
        image.vk, image.aspect, "COPY", "TRANSFER_WRITE", _ANY_STAGE, _ANY_READ_WRITE,
        "TRANSFER_DST_OPTIMAL", final_layout, **sub)])
    return before, after

def upload_image(
    ctx: Context,
    handle: ImageHandle | Image,
    array: np.ndarray,
    final_layout: str,
    mip: int = 0,
    layer: int = 0,
) -> None:
    """Fill one mip of one layer from (h, w, channels), or consecutive layers from
    (layers, h, w, channels); the subresources end in ``final_layout``."""
    image = _image(ctx, handle)
    info = format_info(image.desc.format)
    w, h, _ = image.desc.mip_size(mip)
    data = np.asarray(array)
    if data.ndim == 2:
        data = data[..., None]
    if data.ndim == 3:
        data = data[None]
    layers = data.shape[0]
    expected = (layers, h, w, info.channels)
    if data.shape != expected:
        raise ValueError(
            f"upload to '{image.name}' mip {mip}: expected shape {expected[1:]} per layer, "
            f"got {np.shape(array)}"
        )
    if layer + layers > image.desc.layers:
        raise ValueError(
            f"upload to '{image.name}': layers {layer}..{layer + layers - 1} out of range"
        )
    data = np.ascontiguousarray(data, dtype=info.dtype)
    buffer, offset, temp = _staging_bytes(ctx, data, image.name)
    try:
        sub = {"base_mip": mip, "mip_count": 1, "base_layer": layer, "layer_count": layers}
        before, after = upload_barriers(image, final_layout, sub)
        region = _copy_region(image, mip, layer, layers, offset)

        def record(cmd: Any) -> None:
            before.record(cmd)
            vk.lib.vkCmdCopyBufferToImage(
                cmd, buffer, image.vk, vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, region
            )
            after.record(cmd)

        ctx.commands.immediate(record)
    finally:
        if temp is not None:
            ctx.resources.destroy(temp)


def _as_bytes(data: bytes | bytearray | memoryview | np.ndarray) -> np.ndarray:
    if isinstance(data, np.ndarray):
        return np.ascontiguousarray(data).reshape(-1).view(np.uint8)
    return np.frombuffer(data, dtype=np.uint8)


def upload_buffer(
    ctx: Context,
    handle: BufferHandle | Buffer,
    data: bytes | bytearray | memoryview | np.ndarray,
    offset: int = 0,
) -> None:
    """Write ``data`` at ``offset``: host-visible upload/readback buffers directly,
    device buffers through the staging ring and a copy ordered against other GPU work."""
    buf = _buffer(ctx, handle)
    src = _as_bytes(data)
    n = src.nbytes
    if offset < 0 or offset + n > buf.size:
        raise ValueError(
            f"upload of {n} bytes at {offset} overflows buffer '{buf.name}' ({buf.size} bytes)"
        )
    if n == 0:
        return
    if buf.mapped is not None and buf.memory != "device":
        buf.mapped[offset : offset + n] = src
        return
    chunk = ctx.staging.capacity // 2
    for start in range(0, n, chunk):
        part = src[start : start + chunk]
        buffer, src_offset, temp = _staging_bytes(ctx, part, buf.name)
        region = vk.ffi.new("VkBufferCopy*")
        region.srcOffset = src_offset
        region.dstOffset = offset + start
        region.size = part.nbytes
        span = {"offset": offset + start, "size": part.nbytes}
        before = BarrierBatch(
            buffers=[
                BufferBarrier(buf.vk, _ANY_STAGE, "MEMORY_WRITE", "COPY", "TRANSFER_WRITE", **span)
            ]
        )
        after = BarrierBatch(
            buffers=[
                BufferBarrier(buf.vk, "COPY", "TRANSFER_WRITE", _ANY_STAGE, _ANY_READ_WRITE, **span)
            ]
        )

        def record(
            cmd: Any, buffer: Any = buffer, region: Any = region, before=before, after=after
        ) -> None:
            before.record(cmd)
            vk.lib.vkCmdCopyBuffer(cmd, buffer, buf.vk, 1, region)
            after.record(cmd)

        try:
            ctx.commands.immediate(record)
        finally:
            if temp is not None:
                ctx.resources.destroy(temp)


def readback_buffer(
    ctx: Context, handle: BufferHandle | Buffer, offset: int = 0, size: int | None = None
) -> np.ndarray:
    """A uint8 copy of the buffer's bytes, after all GPU work submitted before it."""
    buf = _buffer(ctx, handle)
    n = buf.size - offset if size is None else size
    if offset < 0 or offset + n > buf.size:
        raise ValueError(f"readback of {n} bytes at {offset} overflows buffer '{buf.name}'")
    staging = ctx.resources.create_buffer(
        f"readback:{buf.name}", n, vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT, "readback"
    )
    try:
        dst = ctx.resources.buffer(staging)
        region = vk.ffi.new("VkBufferCopy*")
        region.srcOffset = offset
        region.size = n
        before = BarrierBatch(
            buffers=[
                BufferBarrier(
                    buf.vk, _ANY_STAGE, "MEMORY_WRITE", "COPY", "TRANSFER_READ", offset, n
                )
            ]
        )
        after = BarrierBatch(
            buffers=[
                BufferBarrier(
                    buf.vk, "COPY", "TRANSFER_READ", _ANY_STAGE, _ANY_READ_WRITE, offset, n
                ),
                BufferBarrier(dst.vk, "COPY", "TRANSFER_WRITE", "HOST", "HOST_READ"),
            ]
        )

        def record(cmd: Any) -> None:
            before.record(cmd)
            vk.lib.vkCmdCopyBuffer(cmd, buf.vk, dst.vk, 1, region)
            after.record(cmd)

        ctx.commands.immediate(record)
        assert dst.mapped is not None
        return dst.mapped[:n].copy()
    finally:
        ctx.resources.destroy(staging)


LevelData = bytes | bytearray | memoryview | np.ndarray


def _level_bytes(image: Image, mip: int, level: LevelData) -> np.ndarray:
    """One mip's bytes, checked against the size the format and mip extent require."""
    info = format_info(image.desc.format)
    w, h, d = image.desc.mip_size(mip)
    if isinstance(level, np.ndarray) and not info.compressed:
        expected_shape = (h, w, info.channels) if d == 1 else (d, h, w, info.channels)
        shaped = level[..., None] if level.ndim == len(expected_shape) - 1 else level
        if shaped.shape != expected_shape:
            raise ValueError(
                f"upload to '{image.name}' mip {mip}: expected shape {expected_shape}, "
                f"got {level.shape}"
            )
        level = np.ascontiguousarray(shaped, dtype=info.dtype)
    data = _as_bytes(level)
    expected = info.level_size(w, h, d)
    if data.nbytes != expected:
        raise ValueError(
            f"upload to '{image.name}' mip {mip} ({w}x{h} {info.name}): expected "
            f"{expected} bytes, got {data.nbytes}"
        )
    return data


def upload_mips(
    ctx: Context,
    handle: ImageHandle | Image,
    levels: Sequence[LevelData],
    final_layout: str,
    layer: int = 0,
) -> None:
    """Fill mips ``0..len(levels)-1`` of one layer in a single submission; they end in
    ``final_layout``.

    A level is tightly packed bytes (rows of texel blocks for compressed formats: partial
    blocks at the right and bottom edges count whole) or, for uncompressed formats, an
    (h, w, channels) array.
    """
    image = _image(ctx, handle)
    if not levels:
        raise ValueError(f"upload to '{image.name}': no mip levels given")
    if len(levels) > image.desc.mips:
        raise ValueError(
            f"upload to '{image.name}': {len(levels)} levels given, it has {image.desc.mips}"
        )
    if not 0 <= layer < image.desc.layers:
        raise ValueError(f"upload to '{image.name}': layer {layer} out of range")
    info = format_info(image.desc.format)
    datas = [_level_bytes(image, mip, level) for mip, level in enumerate(levels)]
    # vkCmdCopyBufferToImage wants bufferOffset a multiple of the texel block size and of 4
    align = max(16, info.bytes_per_block)
    offsets, total = [], 0
    for data in datas:
        offsets.append(total)
        total += -(-data.nbytes // align) * align
    packed = np.zeros(total, np.uint8)
    for data, start in zip(datas, offsets, strict=True):
        packed[start : start + data.nbytes] = data
    buffer, base, temp = _staging_bytes(ctx, packed, image.name)
    try:
        sub = {"base_mip": 0, "mip_count": len(levels), "base_layer": layer, "layer_count": 1}
        before, after = upload_barriers(image, final_layout, sub)
        regions = vk.ffi.new("VkBufferImageCopy[]", len(levels))
        for mip, start in enumerate(offsets):
            one = _copy_region(image, mip, layer, 1, base + start)
            regions[mip] = one[0]

        def record(cmd: Any) -> None:
            before.record(cmd)
            vk.lib.vkCmdCopyBufferToImage(
                cmd,
                buffer,
                image.vk,
                vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                len(levels),
                regions,
            )
            after.record(cmd)

        ctx.commands.immediate(record)
    finally:
        if temp is not None:
            ctx.resources.destroy(temp)
