"""Graphics pipelines with dynamic rendering: multiple render targets, reverse-Z depth,
vertex input and face culling, read back and compared exactly."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.rhi import vk
from himalaya.rhi.barriers import BarrierBatch, ImageBarrier
from himalaya.rhi.cache_files import read_verified, write_atomic
from himalaya.rhi.commands import readback_image, upload_buffer
from himalaya.rhi.context import Context
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.pipeline_cache import PersistentPipelineCache, header_matches
from himalaya.rhi.pipelines import GraphicsDesc, VertexAttribute, VertexBinding
from himalaya.rhi.push_constants import PushConstants
from himalaya.rhi.rendering import ColorAttachment, DepthAttachment, RenderingScope

pytestmark = pytest.mark.gpu

W = H = 32
COLOR = vk.VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
DEPTH = vk.VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
PUSH = np.dtype([("color", "<f4", 4), ("depth", "<f4"), ("_pad", "<f4", 3)])


def _to_attachment(image, depth: bool = False) -> ImageBarrier:
    if depth:
        return ImageBarrier(
            image.vk,
            image.aspect,
            "NONE",
            "NONE",
            ["EARLY_FRAGMENT_TESTS", "LATE_FRAGMENT_TESTS"],
            ["DEPTH_STENCIL_ATTACHMENT_READ", "DEPTH_STENCIL_ATTACHMENT_WRITE"],
            "UNDEFINED",
            "DEPTH_ATTACHMENT_OPTIMAL",
        )
    return ImageBarrier(
        image.vk,
        image.aspect,
        "NONE",
        "NONE",
        "COLOR_ATTACHMENT_OUTPUT",
        "COLOR_ATTACHMENT_WRITE",
        "UNDEFINED",
        "COLOR_ATTACHMENT_OPTIMAL",
    )


def test_fullscreen_triangle_mrt_with_reverse_z(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    handles = [
        res.create_image("ldr", ImageDesc("rgba8", W, H, usage=COLOR)),
        res.create_image("hdr", ImageDesc("rgba16f", W, H, usage=COLOR)),
        res.create_image("depth", ImageDesc("d32f", W, H, usage=DEPTH)),
    ]
    ldr, hdr, depth = (res.image(h) for h in handles)
    pipeline = vk_ctx.pipelines.graphics(
        GraphicsDesc(
            vert="tests/fullscreen.vert",
            frag="tests/solid.frag",
            color_formats=("rgba8", "rgba16f"),
            depth_format="d32f",
            cull="none",
            push_constant_size=PUSH.itemsize,
        )
    )
    assert pipeline.bind_point == vk.VK_PIPELINE_BIND_POINT_GRAPHICS
    barriers = BarrierBatch(
        images=[_to_attachment(ldr), _to_attachment(hdr), _to_attachment(depth, True)]
    )
    scope = RenderingScope(
        W,
        H,
        [ColorAttachment(ldr.view, clear=(0, 0, 0, 1)), ColorAttachment(hdr.view)],
        DepthAttachment(depth.view),
    )
    push = PushConstants(pipeline.layout, PUSH)
    draws = [
        ((0.2, 0.4, 0.6, 1.0), 0.5),
        ((0.9, 0.9, 0.9, 1.0), 0.25),
        ((0.2, 0.6, 1.0, 0.4), 0.75),
    ]

    def record(cmd) -> None:
        barriers.record(cmd)
        scope.begin(cmd)
        pipeline.bind(cmd)
        vk_ctx.descriptors.bind_standard_sets(cmd, pipeline.bind_point, pipeline.layout, 0)
        for color, z in draws:
            push.values["color"] = color
            push.values["depth"] = z
            push.push(cmd)
            vk.lib.vkCmdDraw(cmd, 3, 1, 0, 0)
        scope.end(cmd)

    vk_ctx.commands.immediate(record)
    # reverse-Z with GREATER_OR_EQUAL: depth 0.25 loses to 0.5, 0.75 wins
    final = np.array(draws[2][0], np.float32)
    out_ldr = readback_image(vk_ctx, ldr, "COLOR_ATTACHMENT_OPTIMAL")
    out_hdr = readback_image(vk_ctx, hdr, "COLOR_ATTACHMENT_OPTIMAL")
    out_depth = readback_image(vk_ctx, depth, "DEPTH_ATTACHMENT_OPTIMAL")
    assert out_ldr.shape == (H, W, 4) and out_ldr.dtype == np.uint8
    np.testing.assert_array_equal(
        out_ldr, np.broadcast_to(np.round(final * 255).astype(np.uint8), (H, W, 4))
    )
    assert out_hdr.dtype == np.float32
    # float -> half may round to nearest or toward zero (both allowed): one half ulp
    np.testing.assert_allclose(out_hdr, np.broadcast_to(final, (H, W, 4)), rtol=2.0**-10, atol=0)
    np.testing.assert_array_equal(out_depth, np.full((H, W, 1), 0.75, np.float32))
    for h in handles:
        res.destroy(h)


def test_vertex_input_and_back_face_culling(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    target_h = res.create_image("culled", ImageDesc("rgba8", W, H, usage=COLOR))
    target = res.image(target_h)
    # upper-left triangle counter-clockwise on screen (front), lower-right clockwise (culled)
    vertices = np.array([[-1, -1], [-1, 1], [1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float32)
    vb_h = res.create_buffer(
        "triangles",
        vertices.nbytes,
        vk.VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT,
    )
    upload_buffer(vk_ctx, vb_h, vertices)
    pipeline = vk_ctx.pipelines.graphics(
        GraphicsDesc(
            vert="tests/positions.vert",
            frag="tests/white.frag",
            color_formats=("rgba8",),
            vertex_bindings=(VertexBinding(0, 8),),
            vertex_attributes=(VertexAttribute(0, 0, "rg32f", 0),),
            cull="back",
            front_face="ccw",
        )
    )
    barriers = BarrierBatch(images=[_to_attachment(target)])
    scope = RenderingScope(W, H, [ColorAttachment(target.view)])
    buffers = vk.ffi.new("VkBuffer[1]", [res.buffer(vb_h).vk])
    offsets = vk.ffi.new("VkDeviceSize[1]", [0])

    def record(cmd) -> None:
        barriers.record(cmd)
        scope.begin(cmd)
        pipeline.bind(cmd)
        vk.lib.vkCmdBindVertexBuffers(cmd, 0, 1, buffers, offsets)
        vk.lib.vkCmdDraw(cmd, 6, 1, 0, 0)
        scope.end(cmd)

    vk_ctx.commands.immediate(record)
    out = readback_image(vk_ctx, target, "COLOR_ATTACHMENT_OPTIMAL")
    y, x = np.mgrid[0:H, 0:W]
    inside = x + y < W - 1  # strictly above the diagonal, away from edge rules
    outside = x + y > W - 1
    assert np.all(out[inside] == 255)
    assert np.all(out[outside] == 0)
    res.destroy(target_h)
    res.destroy(vb_h)


def test_graphics_pipelines_are_cached(vk_ctx: Context) -> None:
    desc = GraphicsDesc(
        vert="tests/positions.vert",
        frag="tests/white.frag",
        color_formats=("rgba8",),
        vertex_bindings=(VertexBinding(0, 8),),
        vertex_attributes=(VertexAttribute(0, 0, "R32G32_SFLOAT", 0),),
        blend="alpha",
    )
    a = vk_ctx.pipelines.graphics(desc)
    assert vk_ctx.pipelines.graphics(desc) is a
    b = vk_ctx.pipelines.graphics(GraphicsDesc(**{**desc.__dict__, "blend": "additive"}))
    lists = GraphicsDesc(
        **{**desc.__dict__, "color_formats": ["rgba8"], "defines": {"UNUSED": "1"}}
    )
    assert vk_ctx.pipelines.graphics(lists) is not a
    assert b is not a and b.vk != a.vk
    with pytest.raises(ValueError, match="blend modes"):
        vk_ctx.pipelines.graphics(GraphicsDesc(**{**desc.__dict__, "blend": ("alpha", "alpha")}))


def test_pipeline_cache_is_persisted(vk_ctx: Context, tmp_path) -> None:
    disk = vk_ctx.pipelines.disk
    assert disk.path.parent.name == "himalaya" and disk.path.name == "pipeline_cache.bin"
    disk.save()
    data = read_verified(disk.path)
    assert data is not None and header_matches(data, vk_ctx.caps)
    copy = tmp_path / "pipeline_cache.bin"
    write_atomic(copy, data)
    reloaded = PersistentPipelineCache(vk_ctx.device, vk_ctx.caps, copy)
    assert reloaded.loaded_bytes == len(data)
    reloaded.destroy()
    # a header written by another device is ignored, not handed to the driver
    write_atomic(copy, b"\x20\0\0\0\x01\0\0\0" + bytes(24) + data[32:])
    assert not header_matches(read_verified(copy) or b"", vk_ctx.caps)
    other = PersistentPipelineCache(vk_ctx.device, vk_ctx.caps, copy)
    assert other.loaded_bytes == 0
    other.destroy()
