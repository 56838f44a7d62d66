"""Frames with passes recorded every frame, and frames that end on a swapchain image:
which segment records which barriers, where the semaphores go, and the screenshot copy
recorded just before the image is presented."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from himalaya.graph.errors import GraphError
from himalaya.graph.plan import Plan
from himalaya.rhi import vk
from himalaya.rhi.barriers import BarrierBatch, BufferBarrier, ImageBarrier
from himalaya.rhi.context import Context
from himalaya.rhi.formats import format_info
from himalaya.rhi.handles import BufferHandle
from himalaya.rhi.resources import Image
from himalaya.rhi.swapchain import PresentTarget

__all__ = ["Capture", "Captures", "PresentSync", "PresentTarget", "barrier_groups",
           "present_segments", "presented_layout"]


@dataclass(frozen=True)
class PresentSync:
    """The submitter's view of a PresentTarget: which segments wait and signal."""

    acquired: Any
    rendered: Any
    wait_segment: int
    signal_segment: int


class Capture:
    """A host-visible copy of an image taken at the end of a frame's rendering."""

    def __init__(self, ctx: Context, image: Image, frame: int = 0) -> None:
        self.ctx = ctx
        self.image = image
        self.frame = frame
        info = format_info(image.desc.format)
        self.shape = (image.desc.height, image.desc.width, info.channels)
        self.format = image.desc.format
        nbytes = image.desc.width * image.desc.height * info.bytes_per_texel
        self.buffer: BufferHandle | None = ctx.resources.create_buffer(
            f"capture:{image.name}", nbytes, vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT, "readback")

    def record(self, cmd: Any, layout: str) -> None:
        """Copy the image, which is in ``layout`` and stays in it."""
        img = self.image
        assert self.buffer is not None
        to_src = ImageBarrier(img.vk, img.aspect, "COLOR_ATTACHMENT_OUTPUT",
                              "COLOR_ATTACHMENT_WRITE", "COPY", "TRANSFER_READ", layout,
                              "TRANSFER_SRC_OPTIMAL")
        back = ImageBarrier(img.vk, img.aspect, "COPY", "TRANSFER_READ",
                            "COLOR_ATTACHMENT_OUTPUT", "COLOR_ATTACHMENT_WRITE",
                            "TRANSFER_SRC_OPTIMAL", layout)
        BarrierBatch([to_src]).record(cmd)
        region = vk.VkBufferImageCopy(
            bufferOffset=0, bufferRowLength=0, bufferImageHeight=0,
            imageSubresource=vk.VkImageSubresourceLayers(
                aspectMask=img.aspect, mipLevel=0, baseArrayLayer=0, layerCount=1),
            imageOffset=vk.VkOffset3D(x=0, y=0, z=0),
            imageExtent=vk.VkExtent3D(width=img.desc.width, height=img.desc.height, depth=1))
        buf = self.ctx.resources.buffer(self.buffer)
        vk.vkCmdCopyImageToBuffer(cmd, img.vk, vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                                  buf.vk, 1, [region])
        BarrierBatch([back], [BufferBarrier(buf.vk, "COPY", "TRANSFER_WRITE", "HOST",
                                            "HOST_READ")]).record(cmd)

    def result(self) -> np.ndarray:
        """The pixels as RGBA (h, w, 4) uint8 (BGRA swapchain formats are swizzled); call
        after the frame has completed. Frees the copy."""
        assert self.buffer is not None
        buf = self.ctx.resources.buffer(self.buffer)
        pixels = np.array(buf.mapped[: int(np.prod(self.shape))]).reshape(self.shape)
        self.ctx.resources.destroy(self.buffer)
        self.buffer = None
        if self.format.startswith("bgra"):
            pixels = pixels[..., [2, 1, 0, 3]]
        return pixels


class Captures:
    """Screenshots in flight, one per frame slot, each read once its slot's frame is done;
    the newest read one waits in ``take``."""

    def __init__(self, ctx: Context) -> None:
        self.ctx = ctx
        self._by_slot: dict[int, Capture] = {}
        self._image: np.ndarray | None = None

    @property
    def pending(self) -> bool:
        return bool(self._by_slot)

    def start(self, image: Image, slot: int, frame: int) -> Capture:
        """A screenshot of ``image`` at the end of ``frame``, rendered in ``slot``."""
        capture = self._by_slot[slot] = Capture(self.ctx, image, frame)
        return capture

    def collect(self, slot: int) -> None:
        """Read the slot's screenshot; its frame has finished."""
        capture = self._by_slot.pop(slot, None)
        if capture is not None:
            self._image = capture.result()

    def collect_all(self) -> None:
        """Read every pending screenshot, oldest first (the device is idle)."""
        for slot in sorted(self._by_slot, key=lambda s: self._by_slot[s].frame):
            self.collect(slot)

    def take(self) -> np.ndarray | None:
        image, self._image = self._image, None
        return image


def barrier_groups(plan: Plan, *, dynamic: bool) -> dict[tuple[int, str, str], list]:
    """The plan's barriers by (level, queue, before/after), for the segments recorded once
    (``dynamic`` False) or every frame (True). A barrier goes with the segment that
    records its (level, queue): another queue's work at a dynamic segment's level stays
    replayed. The final level -1 (to PRESENT_SRC) goes with the presenting segment,
    which records every frame."""
    per_frame = {(lv, seg.queue) for seg in plan.segments if seg.dynamic for lv in seg.levels}
    presented = plan.outputs[0] if plan.present else None
    last = last_graphics_segment(plan)
    groups: dict[tuple[int, str, str], list] = {}
    for b in plan.barriers:
        where = "after" if b.ownership == "release" else "before"
        if b.level >= 0:
            level_dynamic = (b.level, b.queue) in per_frame
        elif b.resource == presented:
            level_dynamic = True
        else:
            # a persistent image handed back to the store: after the last graphics work
            level_dynamic, where = last is not None and last.dynamic, "end"
        if level_dynamic != dynamic:
            continue
        groups.setdefault((b.level, b.queue, where), []).append(b)
    return groups


def last_graphics_segment(plan: Plan) -> Any:
    graphics = [seg for seg in plan.segments if seg.queue == "graphics"]
    return graphics[-1] if graphics else None


def present_segments(plan: Plan, dynamic: set[str], file: str) -> tuple[int, int]:
    """The segments of the imported image's first and last use: the first waits for the
    acquire semaphore, the last records the transition to PRESENT_SRC and signals the
    "rendered" semaphore. (-1, -1) when nothing is imported. An imported image changes
    every frame, so only passes that record every frame may touch it."""
    imported = {plan.outputs[0]} if plan.present else set()
    if not imported:
        return -1, -1
    users = set()
    for p in plan.passes:
        for s in p.slots:
            if s.resource in imported:
                if p.name not in dynamic:
                    raise GraphError(
                        f"pass '{p.name}' uses the imported image '{s.resource}', but its "
                        "type does not record every frame (records_every_frame); end the "
                        "presented pipeline with such a pass (e.g. imgui_overlay)",
                        file=file)
                users.add(p.name)
    using = [seg.index for seg in plan.segments if users & set(seg.passes)]
    return min(using), max(using)


def presented_layout(plan: Plan) -> str:
    """The layout the presented image is in before its transition to PRESENT_SRC."""
    b = next(b for b in plan.barriers if b.level == -1 and b.resource == plan.outputs[0])
    assert b.old_layout is not None
    return b.old_layout
