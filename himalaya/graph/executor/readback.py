"""Images as one frame left them, copied on the GPU right after that frame and read later
without waiting: what a viewer reads back (the path tracer's AOVs) while it keeps
rendering. ``Executor.read_later`` makes one."""

from __future__ import annotations

import numpy as np

from himalaya.rhi.context import Context
from himalaya.rhi.transfer import ImageCopy


class FrameReadback:
    """Host-visible copies of some of a frame's images; ``ready`` polls the GPU."""

    def __init__(self, ctx: Context, copies: dict[str, ImageCopy], value: int,
                 frame: int) -> None:
        self.ctx = ctx
        self.copies = copies
        self.value = value  # the graphics timeline value the copies signal
        self.frame = frame  # frames the executor had rendered when they were taken

    def ready(self) -> bool:
        return self.ctx.timeline.completed() >= self.value

    def wait(self) -> None:
        self.ctx.timeline.wait(self.value)

    def result(self, *, widen: bool = True) -> dict[str, np.ndarray]:
        """The images by resource name (as ``Executor.readback`` returns them, or with
        float16 kept as float16 unless ``widen``); only once ``ready``. Frees the copies."""
        if not self.copies:
            raise RuntimeError("this readback was already read or discarded")
        if not self.ready():
            raise RuntimeError("the readback has not finished on the GPU (poll ready())")
        out = {name: copy.texels(widen=widen) for name, copy in self.copies.items()}
        self.copies = {}
        return out

    def views(self) -> dict[str, np.ndarray]:
        """The images in place, in the mapped readback memory (read-only, float16 kept):
        no copy on the caller's thread; valid until ``release``. Only once ``ready``."""
        if not self.copies:
            raise RuntimeError("this readback was already read or discarded")
        if not self.ready():
            raise RuntimeError("the readback has not finished on the GPU (poll ready())")
        return {name: copy.view() for name, copy in self.copies.items()}

    def release(self) -> None:
        """Free the copies (after ``views``: nothing may read those views any more)."""
        self.discard()

    def discard(self) -> None:
        """Drop it unread; its memory goes once the GPU has made the copies."""
        for copy in self.copies.values():
            copy.destroy(after=self.value)
        self.copies = {}
