"""Generation handles, the resource pool, samplers and the bindless table."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.rhi import bindless, vk
from himalaya.rhi.commands import readback_image, upload_image
from himalaya.rhi.context import Context
from himalaya.rhi.desc import ImageDesc, SamplerDesc
from himalaya.rhi.handles import BufferHandle, ImageHandle, StaleHandleError

pytestmark = pytest.mark.gpu

SAMPLED = (
    vk.VK_IMAGE_USAGE_SAMPLED_BIT
    | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
    | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
)


def test_stale_handle_names_resource_and_generations(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    h = res.create_buffer("particles", 64, vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT)
    assert isinstance(h, BufferHandle)
    assert res.get(h).name == "particles"
    res.destroy(h)
    with pytest.raises(StaleHandleError) as err:
        res.get(h)
    text = str(err.value)
    assert "'particles'" in text and f"generation {h.generation}" in text
    assert f"generation {h.generation + 1}" in text

    # the slot is reused by a new buffer: the old handle stays stale and says so
    h2 = res.create_buffer("grass", 64, vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT)
    assert h2.index == h.index and h2.generation == h.generation + 1
    with pytest.raises(StaleHandleError, match=r"'particles'.*now holds 'grass'"):
        res.buffer(h)
    with pytest.raises(StaleHandleError):
        res.destroy(h)
    res.destroy(h2)


def test_handles_are_hashable_and_typed(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    img = res.create_image("tiny", ImageDesc("rgba8", 4, 4, usage=SAMPLED))
    assert isinstance(img, ImageHandle)
    assert {img: 1}[ImageHandle(img.index, img.generation)] == 1
    with pytest.raises(StaleHandleError):
        res.image(ImageHandle(img.index, img.generation + 5))
    res.destroy(img)


def test_live_count_returns_to_baseline(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    baseline = res.live_count()
    handles = [
        res.create_buffer(f"b{i}", 128, vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "upload")
        for i in range(5)
    ]
    handles += [
        res.create_image(f"i{i}", ImageDesc("rgba16f", 8, 8, mips=3, usage=SAMPLED))
        for i in range(3)
    ]
    assert res.live_count() == baseline + 8
    for h in handles:
        res.destroy(h)
    assert res.live_count() == baseline


def test_deferred_destroy_waits_for_timeline(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    baseline = res.live_count()
    h = res.create_buffer("deferred", 64, vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT)
    future = vk_ctx.timeline.completed() + 1
    res.destroy(h, after=future)
    assert res.live_count() == baseline
    with pytest.raises(StaleHandleError):
        res.get(h)
    assert res.collect() == 0  # the GPU has not reached `future` yet
    vk_ctx.commands.immediate(lambda cmd: None)  # signals the next timeline value
    assert res.collect() == 1


def test_image_views(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    cube = res.create_image(
        "env", ImageDesc("rgba16f", 8, 8, mips=4, layers=6, cube=True, usage=SAMPLED)
    )
    arr = res.create_image("layers", ImageDesc("r32f", 8, 8, layers=3, usage=SAMPLED))
    depth = res.create_image(
        "depth",
        ImageDesc("d32f", 8, 8, usage=vk.VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | SAMPLED),
    )
    c, a, d = res.image(cube), res.image(arr), res.image(depth)
    assert c.view is not None and a.view is not None
    assert d.aspect == vk.VK_IMAGE_ASPECT_DEPTH_BIT and c.aspect == vk.VK_IMAGE_ASPECT_COLOR_BIT
    mips = [c.mip_view(m) for m in range(4)]
    assert len({int(vk.ffi.cast("uintptr_t", v)) for v in mips}) == 4
    assert c.mip_view(2) is mips[2]  # cached
    assert a.layer_view(1) is not None
    for h in (cube, arr, depth):
        res.destroy(h)


def test_samplers_are_cached(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    names = ["linear_clamp", "linear_repeat", "nearest_clamp", "nearest_repeat", "linear_mirror"]
    samplers = [res.sampler(n) for n in names]
    assert len({int(vk.ffi.cast("uintptr_t", s)) for s in samplers}) == len(names)
    assert res.sampler("linear_clamp") is samplers[0]
    shadow = SamplerDesc(wrap_u="clamp", wrap_v="clamp", compare_op="GREATER_OR_EQUAL")
    assert res.sampler(shadow) is res.sampler(
        SamplerDesc(wrap_u="clamp", wrap_v="clamp", compare_op="GREATER_OR_EQUAL")
    )
    assert res.sampler(SamplerDesc(anisotropy=8.0)) is not None
    with pytest.raises(KeyError, match="linear_clamp"):
        res.sampler("bilinear")


def test_bindless_defaults_and_registration(vk_ctx: Context) -> None:
    table = vk_ctx.descriptors.bindless
    assert (bindless.WHITE, bindless.BLACK, bindless.FLAT_NORMAL, bindless.CUBE_BLACK) == (
        0,
        1,
        2,
        0,
    )
    white, black, normal, cube = (vk_ctx.resources.image(h) for h in table.defaults)
    expect = {
        "white": (white, [255, 255, 255, 255]),
        "black": (black, [0, 0, 0, 255]),
        "normal": (normal, [128, 128, 255, 255]),
    }
    for image, texel in expect.values():
        np.testing.assert_array_equal(
            readback_image(vk_ctx, image, "SHADER_READ_ONLY_OPTIMAL")[0, 0], texel
        )
    assert cube.desc.cube and cube.desc.layers == 6
    np.testing.assert_array_equal(
        readback_image(vk_ctx, cube, "SHADER_READ_ONLY_OPTIMAL", layer=5)[0, 0], [0, 0, 0, 255]
    )

    res = vk_ctx.resources
    tex = res.create_image("albedo", ImageDesc("rgba8", 4, 4, usage=SAMPLED))
    upload_image(vk_ctx, tex, np.full((4, 4, 4), 200, np.uint8), "SHADER_READ_ONLY_OPTIMAL")
    index = vk_ctx.descriptors.register_texture(tex, "linear_repeat")
    assert index >= 3
    second = vk_ctx.descriptors.register_texture(tex, "nearest_clamp")
    assert second != index
    vk_ctx.descriptors.release_texture(index)
    assert vk_ctx.descriptors.register_texture(tex) == index  # freed slots are reused
    with pytest.raises(ValueError, match="default"):
        vk_ctx.descriptors.release_texture(bindless.WHITE)
    with pytest.raises(ValueError, match="cubemap"):
        vk_ctx.descriptors.register_texture(table.defaults[3])

    env = res.create_image("sky", ImageDesc("rgba16f", 4, 4, layers=6, cube=True, usage=SAMPLED))
    upload_image(vk_ctx, env, np.ones((6, 4, 4, 4), np.float32), "SHADER_READ_ONLY_OPTIMAL")
    cube_index = vk_ctx.descriptors.register_cubemap(env)
    assert cube_index >= 1
    vk_ctx.descriptors.release_cubemap(cube_index)

    vk_ctx.descriptors.release_texture(index)
    vk_ctx.descriptors.release_texture(second)
    res.destroy(tex)
    res.destroy(env)
