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
    from himalaya.rhi.commands import readback_buffer, upload_buffer
    from himalaya.rhi.descriptors import PushDescriptorWriter

    ctx = vk_ctx
    counter = iter(range(1, 10000))
    usage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
    handles, expected = [], []
    for binding, dtype in ((2, MATERIAL), (3, INSTANCE), (4, DRAW), (1, LIGHT)):
        rec, values = _fill(dtype, counter)
        h = ctx.resources.create_buffer(f"layout{binding}", dtype.itemsize, usage, "device")
        upload_buffer(ctx, h, rec.view(np.uint8))
        handles.append((binding, h))
        expected.append(values)
    order = [expected[0], expected[1], expected[2], expected[3]]
    flat = [v for part in order for v in part]
    out = ctx.resources.create_buffer("layout_out", 4 * len(flat), usage
                                      | vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "device")
    try:
        for binding, h in handles:
            ctx.descriptors.write_global(0, binding, h)
        pipe = ctx.pipelines.compute("tests/scene_layout.comp", push_kinds=("storage_buffer",))
        writer = PushDescriptorWriter(ctx, ("storage_buffer",), [out])

        def record(cmd):
            pipe.bind(cmd)
            ctx.descriptors.bind_standard_sets(cmd, pipe.bind_point, pipe.layout, 0)
            writer.push(cmd, pipe.bind_point, pipe.layout)
            vk.lib.vkCmdDispatch(cmd, 1, 1, 1)

        ctx.commands.immediate(record)
        got = readback_buffer(ctx, out).view(np.float32)
        np.testing.assert_array_equal(got[: len(flat)], np.array(flat, np.float32))
    finally:
        for _, h in handles:
            ctx.resources.destroy(h)
        ctx.resources.destroy(out)
