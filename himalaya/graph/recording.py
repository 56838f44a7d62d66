"""What a pass sees in `setup` and `record`. The executor implements these.

Loader-free on purpose: pass modules import these names for their signatures, and the
compiler imports pass modules without a GPU.
"""

from __future__ import annotations

from typing import Any, Protocol


class PassSetup(Protocol):
    """Builds pipelines whose layouts match the pass's declared slots (set 2)."""

    @property
    def ctx(self) -> Any: ...

    def compute(
        self, shader: str, *, defines: dict[str, str] | None = None, push_constant_size: int = 0
    ) -> Any: ...

    def graphics(
        self,
        vert: str,
        frag: str,
        *,
        defines: dict[str, str] | None = None,
        push_constant_size: int = 0,
        **desc: Any,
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

    def extent(self, slot: str) -> tuple[int, int]: ...

    def bind(self, pipeline: Any) -> None: ...

    def push_constants(self, pipeline: Any, data: bytes) -> None: ...

    def dispatch(self, x: int, y: int = 1, z: int = 1) -> None: ...

    def dispatch_image(self, slot: str, local: tuple[int, int] = (8, 8)) -> None: ...

    def draw(self, vertex_count: int, instance_count: int = 1) -> None: ...
