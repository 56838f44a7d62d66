"""A persistently mapped upload ring, reclaimed as the timeline passes each upload."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.memory import Allocator
from himalaya.rhi.sync import Timeline

DEFAULT_STAGING_SIZE = 32 * 1024 * 1024


@dataclass(frozen=True)
class StagingSlice:
    buffer: Any  # VkBuffer
    offset: int
    size: int
    array: np.ndarray  # uint8 view of the mapped bytes; write the upload here


class StagingExhaustedError(RuntimeError):
    pass


class StagingRing:
    """Allocations are tagged by ``mark(value)`` with the timeline value of the submission
    that reads them; space comes back once the timeline reaches that value."""

    def __init__(
        self,
        device: Any,
        allocator: Allocator,
        timeline: Timeline,
        size: int = DEFAULT_STAGING_SIZE,
    ) -> None:
        self.device = device
        self.allocator = allocator
        self.timeline = timeline
        self.capacity = size
        info = vk.VkBufferCreateInfo(
            size=size,
            usage=vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
            sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE,
        )
        self.buffer = vk.vkCreateBuffer(device, info, None)
        self.allocation = allocator.allocate_buffer(self.buffer, "upload")
        assert self.allocation.mapped is not None, "upload memory must be host visible"
        self.view = self.allocation.mapped[:size]
        self.head = 0
        # live segments in ring order: [start, end, timeline value or None if not yet submitted]
        self._segments: deque[list[Any]] = deque()

    def _tail(self) -> int:
        return self._segments[0][0] if self._segments else self.head

    def _place(self, size: int, alignment: int) -> int | None:
        if not self._segments:
            self.head = 0
            return 0 if size <= self.capacity else None
        tail = self._tail()
        start = -(-self.head // alignment) * alignment
        if self.head >= tail:
            if start + size <= self.capacity:
                return start
            return 0 if size < tail else None  # wrap around to the front
        return start if start + size < tail else None

    def reclaim(self) -> None:
        if not self._segments:
            return
        done = self.timeline.completed()
        while self._segments and self._segments[0][2] is not None and self._segments[0][2] <= done:
            self._segments.popleft()

    def allocate(self, size: int, alignment: int = 16) -> StagingSlice:
        if size > self.capacity:
            raise StagingExhaustedError(
                f"upload of {size} bytes exceeds the {self.capacity}-byte staging ring"
            )
        # reclaimed at every allocation, not only when the ring is full: segments of
        # small uploads would otherwise pile up for as long as the ring takes to wrap
        self.reclaim()
        start = self._place(size, alignment)
        while start is None:
            oldest = self._segments[0][2]
            if oldest is None:
                raise StagingExhaustedError(
                    "staging ring is full of uploads that were never submitted"
                )
            self.timeline.wait(oldest)
            self.reclaim()
            start = self._place(size, alignment)
        end = start + size
        self._segments.append([start, end, None])
        self.head = end
        return StagingSlice(self.buffer, start, size, self.view[start:end])

    def mark(self, value: int) -> None:
        """Every allocation since the last mark is read by the submission signalling ``value``."""
        for segment in reversed(self._segments):
            if segment[2] is not None:
                break
            segment[2] = value

    def destroy(self) -> None:
        vk.vkDestroyBuffer(self.device, self.buffer, None)
        self.allocator.free(self.allocation)
