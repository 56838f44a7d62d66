"""Uploads and readbacks through the staging ring: images of every common format,
layers and mips, buffers, and the ring's reclaim and wrap-around."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.rhi import vk
from himalaya.rhi.commands import readback_buffer, readback_image, upload_buffer, upload_image
from himalaya.rhi.context import Context
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.formats import format_info
from himalaya.rhi.staging import StagingExhaustedError, StagingRing

pytestmark = pytest.mark.gpu

USAGE = (
    vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
    | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
    | vk.VK_IMAGE_USAGE_SAMPLED_BIT
)
BUFFER_USAGE = vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT


def _pattern(fmt: str, h: int, w: int, seed: int = 0) -> np.ndarray:
    info = format_info(fmt)
    rng = np.random.default_rng(seed)
    if info.dtype == np.uint8:
        return rng.integers(0, 256, (h, w, info.channels), dtype=np.uint8)
    if info.dtype == np.uint32:
        return rng.integers(0, 2**32, (h, w, info.channels), dtype=np.uint32)
    # values exactly representable in the format, so the round trip is exact
    return (rng.integers(-512, 512, (h, w, info.channels)) / 64).astype(info.dtype)


@pytest.mark.parametrize(
    "fmt", ["rgba8", "r8", "rg16f", "rgba16f", "r32f", "rgba32f", "r32ui", "rgba8_srgb"]
)
def test_upload_readback_round_trip(vk_ctx: Context, fmt: str) -> None:
    res = vk_ctx.resources
    h = res.create_image(f"rt_{fmt}", ImageDesc(fmt, 24, 16, usage=USAGE))
    data = _pattern(fmt, 16, 24)
    upload_image(vk_ctx, h, data, "SHADER_READ_ONLY_OPTIMAL")
    out = readback_image(vk_ctx, h, "SHADER_READ_ONLY_OPTIMAL")
    expected_dtype = np.float32 if format_info(fmt).dtype == np.float16 else format_info(fmt).dtype
    assert out.shape == (16, 24, format_info(fmt).channels) and out.dtype == expected_dtype
    np.testing.assert_array_equal(out, data.astype(expected_dtype))
    res.destroy(h)


def test_layers_and_mips(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    h = res.create_image("cube", ImageDesc("rgba8", 8, 8, mips=4, layers=6, cube=True, usage=USAGE))
    faces = np.stack([_pattern("rgba8", 8, 8, seed=i) for i in range(6)])
    upload_image(vk_ctx, h, faces, "GENERAL")
    mip2 = _pattern("rgba8", 2, 2, seed=99)
    upload_image(vk_ctx, h, mip2, "GENERAL", mip=2, layer=3)
    for face in range(6):
        np.testing.assert_array_equal(readback_image(vk_ctx, h, "GENERAL", layer=face), faces[face])
    np.testing.assert_array_equal(readback_image(vk_ctx, h, "GENERAL", mip=2, layer=3), mip2)
    with pytest.raises(ValueError, match="expected shape"):
        upload_image(vk_ctx, h, np.zeros((8, 8, 3), np.uint8), "GENERAL")
    with pytest.raises(ValueError, match="UNDEFINED"):
        readback_image(vk_ctx, h, "UNDEFINED")
    res.destroy(h)


def test_buffer_upload_and_readback(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    data = np.arange(1000, dtype=np.float32)
    dev = res.create_buffer(
        "dev", 8192, BUFFER_USAGE | vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "device"
    )
    upload_buffer(vk_ctx, dev, data)
    upload_buffer(vk_ctx, dev, b"\x01\x02\x03\x04", offset=4096)
    raw = readback_buffer(vk_ctx, dev)
    np.testing.assert_array_equal(raw[:4000].view(np.float32), data)
    assert bytes(raw[4096:4100]) == b"\x01\x02\x03\x04"
    np.testing.assert_array_equal(readback_buffer(vk_ctx, dev, 8, 8).view(np.float32), [2.0, 3.0])

    host = res.create_buffer("host", 64, BUFFER_USAGE, "upload")
    upload_buffer(vk_ctx, host, np.full(16, 7, np.uint32))  # host-visible: written in place
    assert np.all(res.buffer(host).mapped.view(np.uint32) == 7)
    with pytest.raises(ValueError, match="overflows"):
        upload_buffer(vk_ctx, host, np.zeros(17, np.uint32))
    res.destroy(dev)
    res.destroy(host)


def test_staging_ring_reclaims_and_wraps(vk_ctx: Context) -> None:
    ring = StagingRing(vk_ctx.device, vk_ctx.memory, vk_ctx.timeline, size=4096)
    try:
        a = ring.allocate(1500)
        b = ring.allocate(1500)
        assert (a.offset, b.offset) == (0, 1504)
        with pytest.raises(StagingExhaustedError, match="never submitted"):
            ring.allocate(1500)  # full of uploads nobody submitted yet
        vk_ctx.commands.on_submit.append(ring.mark)
        try:
            vk_ctx.commands.immediate(lambda cmd: None)
        finally:
            vk_ctx.commands.on_submit.remove(ring.mark)
        c = ring.allocate(1500)  # the submission completed: space comes back, at the front
        assert c.offset == 0
        c.array[:] = 5
        assert np.all(ring.view[:1500] == 5)
        with pytest.raises(StagingExhaustedError, match="exceeds"):
            ring.allocate(5000)
    finally:
        ring.destroy()


def test_uploads_larger_than_the_ring(vk_ctx: Context, monkeypatch: pytest.MonkeyPatch) -> None:
    small = StagingRing(vk_ctx.device, vk_ctx.memory, vk_ctx.timeline, size=4096)
    monkeypatch.setattr(vk_ctx, "staging", small)
    vk_ctx.commands.on_submit.append(small.mark)
    res = vk_ctx.resources
    try:
        data = np.arange(5000, dtype=np.uint32)  # 20 KB: ten ring-sized chunks
        buf = res.create_buffer("chunked", data.nbytes, BUFFER_USAGE)
        upload_buffer(vk_ctx, buf, data)
        np.testing.assert_array_equal(readback_buffer(vk_ctx, buf).view(np.uint32), data)
        img = res.create_image(
            "big_upload", ImageDesc("rgba8", 64, 64, usage=USAGE)
        )  # 16 KB: temp buffer
        pixels = _pattern("rgba8", 64, 64, seed=3)
        baseline = res.live_count()
        upload_image(vk_ctx, img, pixels, "GENERAL")
        assert res.live_count() == baseline
        np.testing.assert_array_equal(readback_image(vk_ctx, img, "GENERAL"), pixels)
        res.destroy(buf)
        res.destroy(img)
    finally:
        vk_ctx.commands.on_submit.remove(small.mark)
        small.destroy()
