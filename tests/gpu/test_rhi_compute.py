"""A compute pipeline on the standard layout: push descriptors, push constants, the
global UBO (set 0) and bindless defaults (set 1), read back and compared exactly."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.rhi import bindless, vk
from himalaya.rhi.barriers import BarrierBatch, ImageBarrier
from himalaya.rhi.commands import TimestampPool, readback_image, upload_image
from himalaya.rhi.context import Context
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.push_constants import PushConstants
from himalaya.rhi.push_descriptors import PushDescriptorWriter

pytestmark = pytest.mark.gpu

W, H = 37, 29  # not multiples of the 8x8 workgroup: the shader's bounds check matters
PUSH = np.dtype([("size", "<u4", 2), ("scale", "<f4"), ("texture_index", "<u4")])
STORAGE = vk.VK_IMAGE_USAGE_STORAGE_BIT | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
SAMPLED = vk.VK_IMAGE_USAGE_SAMPLED_BIT | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT


def _expected(scale: float, tint: float, blue: float) -> np.ndarray:
    y, x = np.mgrid[0:H, 0:W].astype(np.float32)
    out = np.empty((H, W, 4), np.float32)
    out[..., 0] = x * np.float32(scale)
    out[..., 1] = y
    out[..., 2] = tint
    out[..., 3] = blue
    return out


class FillPass:
    """What the executor does for one pass, by hand: built once, recorded per frame."""

    def __init__(self, ctx: Context, target) -> None:
        self.ctx = ctx
        self.pipeline = ctx.pipelines.compute(
            "tests/fill.comp", push_kinds=("storage_image",), push_constant_size=16
        )
        self.writer = PushDescriptorWriter(ctx, ("storage_image",), [target])
        self.push = PushConstants(self.pipeline.layout, PUSH)
        self.push.values["size"] = (W, H)

    def barrier(self, image) -> BarrierBatch:
        return BarrierBatch(
            images=[
                ImageBarrier(
                    image.vk,
                    image.aspect,
                    "NONE",
                    "NONE",
                    "COMPUTE_SHADER",
                    "SHADER_STORAGE_WRITE",
                    "UNDEFINED",
                    "GENERAL",
                )
            ]
        )

    def record(self, cmd, frame: int) -> None:
        p = self.pipeline
        p.bind(cmd)
        self.ctx.descriptors.bind_standard_sets(cmd, p.bind_point, p.layout, frame)
        self.writer.push(cmd, p.bind_point, p.layout)
        self.push.push(cmd)
        vk.lib.vkCmdDispatch(cmd, (W + 7) // 8, (H + 7) // 8, 1)


def test_compute_fill_via_push_descriptor(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    targets = [
        res.create_image(f"fill{i}", ImageDesc("rgba32f", W, H, usage=STORAGE)) for i in range(2)
    ]
    images = [res.image(t) for t in targets]
    ubos = [
        res.create_buffer(f"globals{f}", 16, vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "upload")
        for f in range(vk_ctx.frames_in_flight)
    ]
    for frame, ubo in enumerate(ubos):
        res.buffer(ubo).mapped.view(np.float32)[:] = (0.25 + frame, 0, 0, 0)
        vk_ctx.descriptors.write_global(frame, 0, ubo)
    fill = FillPass(vk_ctx, images[0])
    assert fill.pipeline is vk_ctx.pipelines.compute(
        "tests/fill.comp", push_kinds=("storage_image",), push_constant_size=16
    )

    # frame 0: flat-normal default (blue 1.0), into target 0
    fill.push.values["scale"] = 0.5
    fill.push.values["texture_index"] = bindless.FLAT_NORMAL
    first = fill.barrier(images[0])
    vk_ctx.commands.immediate(lambda cmd: (first.record(cmd), fill.record(cmd, 0)))
    np.testing.assert_array_equal(
        readback_image(vk_ctx, targets[0], "GENERAL"), _expected(0.5, 0.25, 1.0)
    )

    # frame 1: the same writer re-pointed at target 1 (a temporal swap), black default
    fill.writer.update(0, images[1])
    fill.push.values["scale"] = 2.0
    fill.push.values["texture_index"] = bindless.BLACK
    second = fill.barrier(images[1])
    vk_ctx.commands.immediate(lambda cmd: (second.record(cmd), fill.record(cmd, 1)))
    np.testing.assert_array_equal(
        readback_image(vk_ctx, targets[1], "GENERAL"), _expected(2.0, 1.25, 0.0)
    )
    # target 0 untouched by frame 1
    np.testing.assert_array_equal(
        readback_image(vk_ctx, targets[0], "GENERAL"), _expected(0.5, 0.25, 1.0)
    )

    # a registered texture is visible to the shader through its bindless index
    tex = res.create_image("blue64", ImageDesc("rgba8", 2, 2, usage=SAMPLED))
    upload_image(vk_ctx, tex, np.full((2, 2, 4), 64, np.uint8), "SHADER_READ_ONLY_OPTIMAL")
    index = vk_ctx.descriptors.register_texture(tex, "nearest_clamp")
    fill.push.values["texture_index"] = index
    third = BarrierBatch(
        images=[
            ImageBarrier(
                images[1].vk,
                images[1].aspect,
                "ALL_COMMANDS",
                "MEMORY_READ",
                "COMPUTE_SHADER",
                "SHADER_STORAGE_WRITE",
                "GENERAL",
                "GENERAL",
            )
        ]
    )
    vk_ctx.commands.immediate(lambda cmd: (third.record(cmd), fill.record(cmd, 1)))
    out = readback_image(vk_ctx, targets[1], "GENERAL")
    np.testing.assert_allclose(out[..., 3], 64 / 255, rtol=0, atol=1e-6)

    vk_ctx.descriptors.release_texture(index)
    for h in (*targets, *ubos, tex):
        res.destroy(h)


def test_push_writer_rejects_unwritten_bindings(vk_ctx: Context) -> None:
    pipeline = vk_ctx.pipelines.compute(
        "tests/fill.comp", push_kinds=("storage_image",), push_constant_size=16
    )
    writer = PushDescriptorWriter(vk_ctx, ("storage_image",))
    with pytest.raises(RuntimeError, match="never written"):
        writer.push(None, pipeline.bind_point, pipeline.layout)
    with pytest.raises(ValueError, match="unknown descriptor kind"):
        vk_ctx.descriptors.push_layout(("texture",))


def test_layouts_are_cached(vk_ctx: Context) -> None:
    d = vk_ctx.descriptors
    kinds = ("sampled", "storage_image", "uniform_buffer", "storage_buffer")
    assert d.push_layout(kinds) is d.push_layout(kinds)
    assert d.pipeline_layout(kinds, 64) is d.pipeline_layout(kinds, 64)
    assert d.pipeline_layout(kinds, 64) is not d.pipeline_layout(kinds, 0)
    assert len(d.global_sets) == vk_ctx.frames_in_flight
    if vk_ctx.caps.ray_tracing:
        assert d.push_layout(("acceleration_structure", "storage_image")) is not None


def test_timestamps_are_non_negative(vk_ctx: Context) -> None:
    pool = TimestampPool(vk_ctx, 4)
    res = vk_ctx.resources
    target = res.create_image("timed", ImageDesc("rgba32f", W, H, usage=STORAGE))
    fill = FillPass(vk_ctx, res.image(target))
    fill.push.values["texture_index"] = bindless.WHITE
    first = fill.barrier(res.image(target))

    def record(cmd) -> None:
        pool.reset(cmd)
        pool.write(cmd, 0, "TOP_OF_PIPE")
        vk_ctx.commands.begin_label(cmd, "fill", (0.2, 0.8, 0.2, 1.0))
        first.record(cmd)
        fill.record(cmd, 0)
        vk_ctx.commands.end_label(cmd)
        pool.write(cmd, 1, "BOTTOM_OF_PIPE")
        pool.write(cmd, 2, vk.VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT)
        pool.write(cmd, 3, "ALL_COMMANDS")

    vk_ctx.commands.immediate(record)
    ms = pool.results_ms()
    assert ms.shape == (2,)
    assert np.all(np.isfinite(ms)) and np.all(ms >= 0)

    # queries reset but never written report "unavailable" as NaN
    vk_ctx.commands.immediate(lambda cmd: pool.reset(cmd))
    assert np.all(np.isnan(pool.results_ms()))
    pool.destroy()
    res.destroy(target)
