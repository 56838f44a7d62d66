"""Run a one-invocation compute shader that writes floats into set 2, binding 0."""

from __future__ import annotations

import numpy as np


def dispatch_to_floats(ctx, shader: str, count: int, inputs: tuple = ()) -> np.ndarray:
    """Runs ``shader`` once; it writes ``count`` floats to set 2 binding 0 and may read
    the storage buffers ``inputs`` at bindings 1, 2, ..."""
    from himalaya.rhi import vk
    from himalaya.rhi.commands import readback_buffer
    from himalaya.rhi.descriptors import PushDescriptorWriter

    usage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT
    out = ctx.resources.create_buffer("harness_out", 4 * count, usage, "device")
    try:
        kinds = ("storage_buffer",) * (1 + len(inputs))
        pipe = ctx.pipelines.compute(shader, push_kinds=kinds)
        writer = PushDescriptorWriter(ctx, kinds, [out, *inputs])

        def record(cmd):
            pipe.bind(cmd)
            ctx.descriptors.bind_standard_sets(cmd, pipe.bind_point, pipe.layout, 0)
            writer.push(cmd, pipe.bind_point, pipe.layout)
            vk.lib.vkCmdDispatch(cmd, 1, 1, 1)

        ctx.commands.immediate(record)
        return readback_buffer(ctx, out).view(np.float32)[:count].copy()
    finally:
        ctx.resources.destroy(out)
