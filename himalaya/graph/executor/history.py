"""An executor's two meanings of history, counted in frames since its last build:
*valid* history (lost on a build, a resize or an explicit invalidation) and
*accumulation* (restarted also by a camera move or a parameter change), with what
temporal passes reproject by: last frame's view-projection, and the sub-pixel jitter."""

from __future__ import annotations

import itertools

import numpy as np

from himalaya.graph.frame_data import jitter_offset

# names one accumulation: a new value at every restart, unique in the process, so no two
# executors ever share one
_EPOCHS = itertools.count(1)


class History:
    def __init__(self) -> None:
        self.valid_base = 0  # the frame since which histories hold valid contents
        self.accumulation_base = 0  # the frame since which accumulating passes accumulate
        self.epoch = 0
        self.jitter = False  # the plan's settings ask for sub-pixel jitter
        self._last_view_proj: np.ndarray | None = None

    def restart(self, jitter: bool) -> None:
        """A new build: frame 0, no valid history, a new accumulation."""
        self.valid_base = self.accumulation_base = 0
        self.jitter = jitter
        self._last_view_proj = None
        self.epoch = next(_EPOCHS)

    def valid_frames(self, frame: int) -> int:
        return frame - self.valid_base

    def accumulated_frames(self, frame: int) -> int:
        return frame - max(self.accumulation_base, self.valid_base)

    def reset_accumulation(self, frame: int) -> None:
        self.accumulation_base = frame
        self.epoch = next(_EPOCHS)

    def invalidate(self, frame: int) -> None:
        self.valid_base = frame
        self.reset_accumulation(frame)

    def write(self, fd: np.ndarray, frame: int, total_frames: int,
              viewport: tuple[int, int]) -> None:
        """The GlobalUBO's history fields for frame ``frame`` (its view_proj written)."""
        fd["accumulated_frames"] = self.accumulated_frames(frame)
        fd["history_valid_frames"] = self.valid_frames(frame)
        # where last frame's camera saw each point: what temporal passes reproject with
        valid = self._last_view_proj is not None and self.valid_frames(frame) > 0
        fd["prev_view_proj"] = self._last_view_proj if valid else fd["view_proj"]
        self._last_view_proj = fd["view_proj"].copy()
        if self.jitter:
            x, y = jitter_offset(total_frames)
            w, h = viewport
            fd["jitter"] = (x, y, 2.0 * x / w, 2.0 * y / h)
        else:
            fd["jitter"] = (0.0, 0.0, 0.0, 0.0)
