"""What a pass sees in `setup` and `record`. The executor implements these.

Loader-free on purpose: pass modules import these names for their signatures, and the
compiler imports pass modules without a GPU.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


@dataclass
class FrameUpdate:
    """What `Pass.frame_update` sees: the GlobalUBO record being filled for this frame
    (read it; the frame's owners write it), the camera (a himalaya.scene.camera.View, or
    None), the GPU scene (or None), and this frame's copies of the pass's ``host_uniform``
    slots (mapped bytes, by slot name)."""

    data: Any
    camera: Any
    scene: Any
    viewport: tuple[int, int]
    buffers: Mapping[str, Any] = field(default_factory=dict)

    def write(self, slot: str, data: bytes | Any) -> None:
        """Fill host_uniform slot ``slot`` for this frame (bytes or a numpy record); every
        frame, since each frame in flight has a copy of its own. An unwired slot (its
        readers culled) takes nothing."""
        target = self.buffers.get(slot)
        if target is None:
            return
        if isinstance(data, np.ndarray) and data.dtype == np.uint8 and data.ndim == 1:
            raw = data  # the fast path: bytes made once, written every frame
        else:
            raw = np.frombuffer(data if isinstance(data, bytes) else data.tobytes(), np.uint8)
        if len(raw) > len(target):
            raise ValueError(f"host_uniform '{slot}' holds {len(target)} bytes, not {len(raw)}")
        target[: len(raw)] = raw


class PassSetup(Protocol):
    """Builds pipelines whose layouts match the pass's declared slots (set 2)."""

    @property
    def ctx(self) -> Any: ...

    scene: Any
    settings: Any

    def wired(self, slot: str) -> bool: ...

    def binding(self, slot: str) -> int: ...

    def compute(
        self, shader: str, *, defines: dict[str, str] | None = None, push_constant_size: int = 0
    ) -> Any: ...

    def graphics(
        self,
        vert: str,
        frag: str | None,
        *,
        defines: dict[str, str] | None = None,
        push_constant_size: int = 0,
        **desc: Any,
    ) -> Any: ...


    def ray_tracing(
        self,
        raygen: str,
        miss: tuple[str, ...],
        hit_groups: tuple[tuple[str | None, str | None], ...],
        *,
        defines: dict[str, str] | None = None,
        push_constant_size: int = 0,
    ) -> Any: ...


class PassRecording(Protocol):
    """One pass's view of the command buffer being recorded.

    Descriptors of the declared slots are already written; ``bind`` binds them with the
    pipeline. Graphics passes are already inside their dynamic-rendering scope. A recorded
    frame is replayed while nothing changes, so per-frame values (frame index, history
    validity, camera) come from the GlobalUBO, not from Python at record time.
    """

    @property
    def cmd(self) -> Any: ...

    def extent(self, slot: str, mip: int = 0) -> tuple[int, int]: ...

    def subresource(self, slot: str) -> Any: ...

    def view(self, slot: str, mip: int = 0, layer: int | None = None) -> Any: ...

    def bind(self, pipeline: Any) -> None: ...

    def push_constants(self, pipeline: Any, data: bytes) -> None: ...

    def dispatch(self, x: int, y: int = 1, z: int = 1) -> None: ...

    def dispatch_image(self, slot: str, local: tuple[int, int] = (8, 8)) -> None: ...

    def draw(self, vertex_count: int, instance_count: int = 1) -> None: ...

    def trace(self, pipeline: Any, width: int, height: int, depth: int = 1) -> None: ...

    scene: Any

    def image(self, slot: str) -> Any: ...

    def buffer(self, slot: str) -> Any: ...

    def draw_indexed_indirect_count(
        self, slot: str, offset: int, count_offset: int, max_draws: int
    ) -> None: ...

    def set_depth_bias(self, constant: float, slope: float) -> None: ...

    def compute_barrier(self) -> None: ...

    def depth_layer(self, slot: str, layer: int) -> Any: ...
