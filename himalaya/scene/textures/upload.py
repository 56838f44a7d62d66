"""Prepared textures onto the GPU: one sampled image with every mip level."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from himalaya.rhi import vk
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.formats import format_info
from himalaya.rhi.handles import ImageHandle
from himalaya.rhi.transfer import upload_mips
from himalaya.scene.textures.cache import PreparedTexture
from himalaya.scene.textures.compress import decompress_level

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

log = logging.getLogger("himalaya.textures")

TEXTURE_IMAGE_USAGE = vk.VK_IMAGE_USAGE_SAMPLED_BIT | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
_TRANSFER_DST_FEATURE = vk.VK_FORMAT_FEATURE_TRANSFER_DST_BIT
# materials are sampled with linear (mip-)filtering
_REQUIRED_FEATURES = (
    vk.VK_FORMAT_FEATURE_SAMPLED_IMAGE_BIT
    | _TRANSFER_DST_FEATURE
    | vk.VK_FORMAT_FEATURE_SAMPLED_IMAGE_FILTER_LINEAR_BIT
)


def supports_format(ctx: Context, fmt: str) -> bool:
    """Whether optimal-tiling images of ``fmt`` can be uploaded to and sampled linearly."""
    props = vk.vkGetPhysicalDeviceFormatProperties(ctx.physical_device, vk.vk_format(fmt))
    return (props.optimalTilingFeatures & _REQUIRED_FEATURES) == _REQUIRED_FEATURES


def supports_compression(ctx: Context) -> bool:
    """Whether every BC format the texture pipeline produces is usable: pass it as
    ``compress`` when preparing, so no device needs the decompression fallback."""
    return all(supports_format(ctx, f) for f in ("bc7", "bc7_srgb", "bc5"))


def _decompressed(prepared: PreparedTexture) -> PreparedTexture:
    fmt = "rgba8_srgb" if format_info(prepared.format).srgb else "rgba8"
    levels = [
        decompress_level(
            level, prepared.format, max(1, prepared.width >> m), max(1, prepared.height >> m)
        ).tobytes()
        for m, level in enumerate(prepared.levels)
    ]
    return PreparedTexture(fmt, prepared.width, prepared.height, levels, prepared.from_cache)


def upload_texture(
    ctx: Context, prepared: PreparedTexture, name: str, *, extra_usage: int = 0
) -> ImageHandle:
    """A new image holding every level of ``prepared``, left in SHADER_READ_ONLY_OPTIMAL.

    A block-compressed texture the device cannot sample is decompressed to rgba8 (with a
    warning). ``extra_usage`` adds image usage flags, e.g. TRANSFER_SRC for a readback.
    """
    if format_info(prepared.format).compressed and not supports_format(ctx, prepared.format):
        log.warning(
            "texture '%s': the device cannot sample %s; uploading it uncompressed (rgba8)",
            name,
            prepared.format,
        )
        prepared = _decompressed(prepared)
    if not supports_format(ctx, prepared.format):
        raise RuntimeError(f"texture '{name}': the device cannot sample {prepared.format}")
    desc = ImageDesc(
        prepared.format,
        prepared.width,
        prepared.height,
        mips=prepared.mips,
        usage=TEXTURE_IMAGE_USAGE | extra_usage,
    )
    handle = ctx.resources.create_image(name, desc)
    try:
        upload_mips(ctx, handle, prepared.levels, "SHADER_READ_ONLY_OPTIMAL")
    except BaseException:
        ctx.resources.destroy(handle)
        raise
    return handle
