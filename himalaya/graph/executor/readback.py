"""Graph resources as the last frame left them, read back to the host: at once, with the
device idle (``Executor.readback``), or as images copied on the GPU right after that
frame and read later without waiting, as a viewer reads the path tracer's AOVs while it
keeps rendering (``Executor.read_later``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from himalaya.graph.plan import Plan
from himalaya.rhi.context import Context
from himalaya.rhi.transfer import ImageCopy, readback_buffer, readback_image

if TYPE_CHECKING:
    from himalaya.graph.executor.physical import PhysicalResources
    from himalaya.graph.executor.submit import FrameSubmitter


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


def read_after_frame(ctx: Context, plan: Plan, phys: PhysicalResources,
                     submitter: FrameSubmitter, parity: int, frame: int,
                     resources: Sequence[str]) -> FrameReadback:
    """Record and submit copies of ``resources`` as the frame just submitted in slot
    ``parity`` left them (``frame``: frames rendered since the build)."""
    planned = [plan.resource(name) for name in resources]
    for r in planned:
        swapchain = r.lifetime == "imported" and not r.store
        if r.type == "buffer" or swapchain or r.final_layout is None:
            raise ValueError(f"read_later reads graph images; '{r.name}' is a {r.type} "
                             f"({r.lifetime})")
        if r.sharing == "exclusive" and r.final_queue not in (None, "graphics"):
            # the copy runs on the graphics queue; the image's queue family owns it
            raise ValueError(f"read_later: '{r.name}' ends the frame on the "
                             f"{r.final_queue} queue, whose family owns it; read an image "
                             "a graphics pass uses last, or compile without async compute")
    for r in planned:
        _check_not_overwritten(plan, r.name)
    cmd = submitter.begin_after_frame(parity)
    copies: dict[str, ImageCopy] = {}
    try:
        for r in planned:
            assert r.final_layout is not None
            copy = copies[r.name] = ImageCopy(ctx, phys[r.name].handle(parity, False),
                                              r.final_layout)
            copy.record(cmd)
        value = submitter.submit_after_frame(parity)
    except BaseException:
        for copy in copies.values():
            copy.destroy()
        raise
    return FrameReadback(ctx, copies, value, frame)


def read_now(ctx: Context, plan: Plan, phys: PhysicalResources, parity: int,
             name: str, mip: int = 0, layer: int = 0) -> np.ndarray:
    """Resource ``name`` (one mip of one layer of an image) as the frame last submitted in
    slot ``parity`` left it; the device must be idle."""
    r = plan.resource(name)
    handle = phys[name].handle(parity, False)
    if r.type == "buffer":
        return readback_buffer(ctx, handle)
    _check_not_overwritten(plan, name)
    if not (0 <= mip < r.mips and 0 <= layer < r.layers):
        raise ValueError(f"'{name}' has mips 0-{r.mips - 1} and layers 0-{r.layers - 1}; "
                         f"there is no mip {mip}, layer {layer}")
    layout = r.final_layout
    for piece in r.pieces:
        if piece.mips[0] <= mip < sum(piece.mips) and piece.layers[0] <= layer < sum(piece.layers):
            layout = piece.final_layout
    if layout is None:
        raise ValueError(f"'{name}' mip {mip} layer {layer} is not used this frame")
    return readback_image(ctx, handle, layout, mip, layer)


def _check_not_overwritten(plan: Plan, name: str) -> None:
    later = plan.overwritten_later(name)
    if later is not None:
        raise ValueError(
            f"'{name}' shares memory with '{later}', which the frame writes after it is done "
            f"with '{name}' (transient aliasing): reading it back after the frame would read "
            f"'{later}'. Set the pipeline setting aliasing: false (--set settings.aliasing=false) "
            "to keep it")
