"""The GlobalUBO numpy dtype matches the shader's std140 layout, field by field."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.graph.frame_data import GLOBAL_UBO

pytestmark = pytest.mark.gpu


def test_global_ubo_layout_matches_shader(vk_ctx):
    from himalaya.rhi import vk
    from himalaya.rhi.commands import readback_buffer
    from himalaya.rhi.descriptors import PushDescriptorWriter

    ctx = vk_ctx
    data = np.zeros((), GLOBAL_UBO)
    counter = iter(range(1, 1000))
    expected = []
    for name in GLOBAL_UBO.names:
        field = data[name]
        values = np.array([next(counter) for _ in range(field.size)], dtype=field.dtype)
        # matrices are column-major: numpy [i][j] is GLSL column i, row j
        data[name] = values.reshape(field.shape)
        expected.extend(values.astype(np.float64))
    ubo = ctx.resources.create_buffer("test_ubo", GLOBAL_UBO.itemsize,
                                      vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "upload")
    out = ctx.resources.create_buffer("test_out", 4 * len(expected),
                                      vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
                                      | vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "device")
    try:
        ctx.resources.buffer(ubo).mapped[: GLOBAL_UBO.itemsize] = np.frombuffer(
            data.tobytes(), np.uint8)
        ctx.descriptors.write_global(0, 0, ubo)
        pipe = ctx.pipelines.compute("tests/frame_layout.comp", push_kinds=("storage_buffer",))
        writer = PushDescriptorWriter(ctx, ("storage_buffer",), [out])

        def record(cmd):
            pipe.bind(cmd)
            ctx.descriptors.bind_standard_sets(cmd, pipe.bind_point, pipe.layout, 0)
            writer.push(cmd, pipe.bind_point, pipe.layout)
            vk.lib.vkCmdDispatch(cmd, 1, 1, 1)

        ctx.commands.immediate(record)
        got = readback_buffer(ctx, out).view(np.float32)
        np.testing.assert_array_equal(got[: len(expected)], np.array(expected, np.float32))
    finally:
        ctx.resources.destroy(ubo)
        ctx.resources.destroy(out)
