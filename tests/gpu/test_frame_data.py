"""The GlobalUBO numpy dtype matches the shader's std140 layout, field by field."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.graph.frame_data import GLOBAL_UBO

pytestmark = pytest.mark.gpu


def test_global_ubo_layout_matches_shader(vk_ctx):
    from himalaya.rhi import vk

    from .harness import dispatch_to_floats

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
    try:
        ctx.resources.buffer(ubo).mapped[: GLOBAL_UBO.itemsize] = np.frombuffer(
            data.tobytes(), np.uint8)
        ctx.descriptors.write_global(0, 0, ubo)
        got = dispatch_to_floats(ctx, "tests/frame_layout.comp", len(expected))
        np.testing.assert_array_equal(got, np.array(expected, np.float32))
    finally:
        ctx.resources.destroy(ubo)
