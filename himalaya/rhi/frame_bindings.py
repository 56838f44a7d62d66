"""Set 0's one owner: its binding numbers, the GlobalUBO buffers and who uses them.

Every set-0 binding is named here (``SET0``) and only here; ``shaders/common/set0.glsl``
spells the same numbers as ``SET0_*`` macros for the shaders (a test checks both agree).
The GlobalUBO buffers, one per frame in flight, belong to the context and are bound once:
executors write their frame data into them, so none has to re-bind what another
overwrote. Two executors never write a slot's UBO while the other's frame in that slot
may still read it: a different writer waits for the device first.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from himalaya.rhi import vk

if TYPE_CHECKING:
    from himalaya.rhi.context import Context
    from himalaya.rhi.handles import BufferHandle

# name -> (binding, descriptor kind); the numbers of shaders/common/set0.glsl
SET0: dict[str, tuple[int, str]] = {
    "frame": (0, "uniform_buffer"),  # GlobalUBO (shaders/common/frame.glsl)
    "lights": (1, "storage_buffer"),
    "materials": (2, "storage_buffer"),
    "instances": (3, "storage_buffer"),
    "draws": (4, "storage_buffer"),
    "geometry_info": (5, "storage_buffer"),  # ray tracing: per BLAS geometry
    "tlas": (6, "acceleration_structure"),  # the scene's TLAS, where the device ray traces
    "env_table": (7, "storage_buffer"),  # the path tracer's environment sampling table
    "emitters": (8, "storage_buffer"),  # the path tracer's emissive triangles
}
HEADER = "common/set0.glsl"  # relative to shaders/


def header_text() -> str:
    """What shaders/common/set0.glsl holds: one macro per binding."""
    lines = ["// Set 0's binding numbers. Generated from himalaya/rhi/frame_bindings.py (SET0);",
             "// tests/gpu/test_frame_bindings.py checks that the two agree.",
             "#ifndef HIMALAYA_SET0_GLSL", "#define HIMALAYA_SET0_GLSL", ""]
    lines += [f"#define SET0_{name.upper()} {binding}" for name, (binding, _) in SET0.items()]
    lines += ["", "#endif", ""]
    return "\n".join(lines)


class FrameBindings:
    def __init__(self, ctx: Context) -> None:
        self.ctx = ctx
        self._ubo: list[BufferHandle] = []
        self._ubo_size = 0
        self._holders: list[object | None] = [None] * ctx.frames_in_flight

    @classmethod
    def of(cls, ctx: Context) -> FrameBindings:
        """The context's own (created on first use)."""
        found = getattr(ctx, "_himalaya_frame_bindings", None)
        if found is None:
            found = cls(ctx)
            ctx._himalaya_frame_bindings = found  # type: ignore[attr-defined]
        return found

    def frame_data(self, dtype: np.dtype) -> list[np.ndarray]:
        """The mapped GlobalUBO of each frame slot as one record of ``dtype`` (created
        and bound on first use; every caller must use the same layout)."""
        size = dtype.itemsize
        if not self._ubo:
            for i in range(self.ctx.frames_in_flight):
                self._ubo.append(self.ctx.resources.create_buffer(
                    f"GlobalUBO[{i}]", size, vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "upload"))
            self._ubo_size = size
        elif size != self._ubo_size:
            raise ValueError(f"GlobalUBO is {self._ubo_size} bytes, not {size}")
        # bound where it is not yet: code below the graph (RHI tests, tools) may have
        # pointed binding 0 at a buffer of its own. (Writing it when it is bound already
        # would invalidate every recorded frame that binds set 0.)
        binding = SET0["frame"][0]
        for i, h in enumerate(self._ubo):
            if self.ctx.descriptors.global_bound.get((i, binding)) != \
                    self.ctx.resources.buffer(h).vk:
                self.ctx.descriptors.write_global(i, binding, h)
        views = []
        for h in self._ubo:
            mapped = self.ctx.resources.buffer(h).mapped
            assert mapped is not None
            views.append(mapped[:size].view(dtype))
        return views

    def claim(self, slot: int, writer: object) -> None:
        """``writer`` is about to write slot ``slot``'s GlobalUBO: if another wrote it
        last, its frame there may still be reading, so wait for the device."""
        if self._holders[slot] is not writer:
            if self._holders[slot] is not None:
                self.ctx.wait_idle()
            self._holders[slot] = writer

    def release(self, writer: object) -> None:
        """``writer`` is done (destroyed): its slots need no waiting any more."""
        self._holders = [None if h is writer else h for h in self._holders]

    def bind(self, name: str, buffer: BufferHandle | Any) -> None:
        """Point binding ``name`` at ``buffer`` in every frame slot; only while no frame
        is in flight (a scene is built or rebuilt)."""
        binding, kind = SET0[name]
        if kind != "storage_buffer":
            raise ValueError(f"set 0 binding '{name}' is a {kind}")
        for frame in range(self.ctx.frames_in_flight):
            self.ctx.descriptors.write_global(frame, binding, buffer)

    def bind_tlas(self, accel: Any) -> None:
        for frame in range(self.ctx.frames_in_flight):
            self.ctx.descriptors.write_global_tlas(frame, accel)
