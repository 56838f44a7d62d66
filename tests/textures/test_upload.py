"""Prepared textures on the GPU: every mip uploaded in one submission under the
validation layer (synchronization validation included)."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from himalaya.rhi import vk
from himalaya.rhi.commands import readback_image
from himalaya.rhi.context import Context
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.formats import format_info
from himalaya.rhi.transfer import upload_mips
from himalaya.scene.scene_data import ImageData
from himalaya.scene.textures import upload
from himalaya.scene.textures.cache import PreparedTexture, prepare_texture
from himalaya.scene.textures.compress import decompress_level
from himalaya.scene.textures.upload import (
    TEXTURE_IMAGE_USAGE,
    supports_compression,
    supports_format,
    upload_texture,
)

pytestmark = pytest.mark.gpu

READ_BACK = vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT


def _image(h: int, w: int, seed: int = 0) -> ImageData:
    y, x = np.mgrid[0:h, 0:w]
    pixels = np.empty((h, w, 4), np.uint8)
    pixels[..., 0] = x * 255 // max(w - 1, 1)
    pixels[..., 1] = y * 255 // max(h - 1, 1)
    pixels[..., 2] = np.random.default_rng(seed).integers(0, 256, (h, w))
    pixels[..., 3] = 255
    return ImageData(f"img{seed}", pixels, f"upload-test-{h}x{w}-{seed}")


def test_uncompressed_mips_read_back_exactly(vk_ctx: Context, tmp_path) -> None:
    image = _image(13, 7)
    prepared = prepare_texture(image, usage="data", srgb=False, compress=False, cache_dir=tmp_path)
    handle = upload_texture(vk_ctx, prepared, "orm", extra_usage=READ_BACK)
    img = vk_ctx.resources.image(handle)
    assert img.desc == ImageDesc("rgba8", 7, 13, mips=4, usage=TEXTURE_IMAGE_USAGE | READ_BACK)
    layout = "SHADER_READ_ONLY_OPTIMAL"
    np.testing.assert_array_equal(readback_image(vk_ctx, handle, layout), image.pixels)
    for mip in (1, 3):
        w, h, _ = img.desc.mip_size(mip)
        expected = np.frombuffer(prepared.levels[mip], np.uint8).reshape(h, w, 4)
        np.testing.assert_array_equal(readback_image(vk_ctx, handle, layout, mip=mip), expected)
    vk_ctx.resources.destroy(handle)


@pytest.mark.parametrize(
    ("usage", "srgb", "fmt"),
    [("color", True, "bc7_srgb"), ("data", False, "bc7"), ("normal", False, "bc5")],
)
def test_compressed_textures_upload_every_mip(vk_ctx: Context, tmp_path, usage, srgb, fmt):
    assert supports_format(vk_ctx, fmt), f"lavapipe should sample {fmt}"
    prepared = prepare_texture(_image(30, 18), usage=usage, srgb=srgb, cache_dir=tmp_path)
    handle = upload_texture(vk_ctx, prepared, f"tex_{fmt}")
    desc = vk_ctx.resources.image(handle).desc
    assert desc == ImageDesc(fmt, 18, 30, mips=5, usage=TEXTURE_IMAGE_USAGE)
    assert vk_ctx.resources.image(handle).format == vk.vk_format(fmt)
    vk_ctx.resources.destroy(handle)


def test_lavapipe_supports_bc(vk_ctx: Context) -> None:
    assert supports_compression(vk_ctx)


def test_unsupported_bc_falls_back_to_rgba8(vk_ctx, tmp_path, monkeypatch, caplog) -> None:
    monkeypatch.setattr(upload, "supports_format", lambda ctx, fmt: not fmt.startswith("bc"))
    prepared = prepare_texture(_image(8, 12), usage="color", srgb=True, cache_dir=tmp_path)
    with caplog.at_level(logging.WARNING, logger="himalaya.textures"):
        handle = upload_texture(vk_ctx, prepared, "fallback", extra_usage=READ_BACK)
    assert "cannot sample bc7_srgb" in caplog.text
    img = vk_ctx.resources.image(handle)
    assert (img.desc.format, img.desc.mips) == ("rgba8_srgb", 4)
    out = readback_image(vk_ctx, handle, "SHADER_READ_ONLY_OPTIMAL")
    np.testing.assert_array_equal(out, decompress_level(prepared.levels[0], "bc7_srgb", 12, 8))
    vk_ctx.resources.destroy(handle)


def test_large_chain_goes_through_a_temporary_buffer(vk_ctx: Context) -> None:
    # 2048^2 rgba8 with mips is bigger than half the staging ring
    info = format_info("rgba8")
    rng = np.random.default_rng(7)
    levels = [
        rng.integers(0, 256, info.level_size(2048 >> m, 2048 >> m), np.uint8).tobytes()
        for m in range(12)
    ]
    assert sum(map(len, levels)) > vk_ctx.staging.capacity // 2
    handle = upload_texture(
        vk_ctx, PreparedTexture("rgba8", 2048, 2048, levels, False), "big", extra_usage=READ_BACK
    )
    for mip in (0, 11):
        out = readback_image(vk_ctx, handle, "SHADER_READ_ONLY_OPTIMAL", mip=mip)
        assert out.tobytes() == levels[mip]
    vk_ctx.resources.destroy(handle)


def test_upload_mips_checks_level_sizes(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    handle = res.create_image("sizes", ImageDesc("bc7", 9, 5, mips=2, usage=TEXTURE_IMAGE_USAGE))
    with pytest.raises(ValueError, match=r"mip 0 \(9x5 bc7\): expected 96 bytes, got 64"):
        upload_mips(vk_ctx, handle, [bytes(64), bytes(16)], "SHADER_READ_ONLY_OPTIMAL")
    with pytest.raises(ValueError, match="3 levels given, it has 2"):
        upload_mips(vk_ctx, handle, [bytes(96)] * 3, "SHADER_READ_ONLY_OPTIMAL")
    upload_mips(vk_ctx, handle, [bytes(96), bytes(16)], "SHADER_READ_ONLY_OPTIMAL")
    res.destroy(handle)
    handle = res.create_image("shaped", ImageDesc("rgba8", 4, 2, mips=2))
    with pytest.raises(ValueError, match=r"expected shape \(2, 4, 4\)"):
        upload_mips(vk_ctx, handle, [np.zeros((4, 2, 4), np.uint8)], "GENERAL")
    upload_mips(vk_ctx, handle, [np.zeros((2, 4, 4), np.uint8), bytes(8)], "GENERAL")
    res.destroy(handle)
