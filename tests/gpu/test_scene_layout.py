"""The scene's numpy dtypes match the std430 structs of shaders/common/scene.glsl."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.scene.gpu.layout import DRAW, INSTANCE, LIGHT, MATERIAL

pytestmark = pytest.mark.gpu


def _fill(dtype: np.dtype, counter) -> tuple[np.ndarray, list[float]]:
    rec = np.zeros(1, dtype)
    expected = []
    for name in dtype.names:
        field = rec[0][name]
        values = np.array([next(counter) for _ in range(np.size(field))], dtype=field.dtype)
        rec[0][name] = values.reshape(np.shape(field))
        expected.extend(values.astype(np.float64))
    return rec, expected


def test_scene_structs_match_shader(vk_ctx):
    from himalaya.rhi import vk
    from himalaya.rhi.commands import upload_buffer

    from .harness import dispatch_to_floats

    ctx = vk_ctx
    counter = iter(range(1, 10000))
    usage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
    handles, expected = [], []
    # the shader reads Material, Instance, Draw, Light in this order
    for binding, dtype in ((2, MATERIAL), (3, INSTANCE), (4, DRAW), (1, LIGHT)):
        rec, values = _fill(dtype, counter)
        h = ctx.resources.create_buffer(f"layout{binding}", dtype.itemsize, usage, "device")
        upload_buffer(ctx, h, rec.view(np.uint8))
        ctx.descriptors.write_global(0, binding, h)
        handles.append(h)
        expected.extend(values)
    try:
        got = dispatch_to_floats(ctx, "tests/scene_layout.comp", len(expected))
        np.testing.assert_array_equal(got, np.array(expected, np.float32))
    finally:
        for h in handles:
            ctx.resources.destroy(h)


def _check_table(ctx, dtype: np.dtype, shader: str) -> None:
    """A record of ``dtype`` read by ``shader`` (bound at set 2 binding 1) gives back
    every field in declaration order."""
    from himalaya.rhi import vk
    from himalaya.rhi.commands import upload_buffer

    from .harness import dispatch_to_floats

    rec, expected = _fill(dtype, iter(range(1, 100)))
    usage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
    h = ctx.resources.create_buffer(shader, dtype.itemsize, usage, "device")
    try:
        upload_buffer(ctx, h, rec.view(np.uint8))
        got = dispatch_to_floats(ctx, shader, len(expected), (h,))
        np.testing.assert_array_equal(got, np.array(expected, np.float32))
    finally:
        ctx.resources.destroy(h)


def test_lightmap_draw_matches_shader(vk_ctx):
    from himalaya.scene.gpu.layout import LIGHTMAP_DRAW

    _check_table(vk_ctx, LIGHTMAP_DRAW, "tests/lightmap_layout.comp")


def test_reflection_probe_matches_shader(vk_ctx):
    from himalaya.scene.gpu.layout import REFLECTION_PROBE

    _check_table(vk_ctx, REFLECTION_PROBE, "tests/probe_layout.comp")


def test_draw_lightmap_matches_shader(vk_ctx):
    from himalaya.scene.gpu.layout import DRAW_LIGHTMAP

    _check_table(vk_ctx, DRAW_LIGHTMAP, "tests/draw_lightmap_layout.comp")
