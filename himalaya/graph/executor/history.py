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
        # prev_view_proj already equals view_proj (a camera still for two frames): the
        # fields need no writing until the camera moves or history is lost
        self._settled = False
        self._jitter_written = True  # the jitter field may hold an offset

    def restart(self, jitter: bool) -> None:
        """A new build: frame 0, no valid history, a new accumulation."""
        self.valid_base = self.accumulation_base = 0
        self.jitter = jitter
        self._last_view_proj = None
        self._settled = False
        self._jitter_written = True
        self.epoch = next(_EPOCHS)

    def valid_frames(self, frame: int) -> int:
        return frame - self.valid_base

    def accumulated_frames(self, frame: int) -> int:
        return frame - max(self.accumulation_base, self.valid_base)

    def seed(self, frames: int) -> None:
        """Before frame 0: the histories hold what ``frames`` frames accumulated (put there
        by the caller), so the first frame counts on from them."""
        self.valid_base = self.accumulation_base = -frames

    def reset_accumulation(self, frame: int) -> None:
        self.accumulation_base = frame
        self.epoch = next(_EPOCHS)

    def invalidate(self, frame: int) -> None:
        self.valid_base = frame
        self._settled = False
        self.reset_accumulation(frame)

    def write(self, fd: np.ndarray, frame: int, total_frames: int,
              viewport: tuple[int, int], *, moved: bool = True) -> None:
        """The GlobalUBO's history fields for frame ``frame`` (its view_proj written);
        ``moved``: the camera changed since the last frame (False lets a still camera's
        frames skip what they would write the same)."""
        fd["accumulated_frames"] = self.accumulated_frames(frame)
        valid_frames = self.valid_frames(frame)
        fd["history_valid_frames"] = valid_frames
        if moved or not self._settled:  # restart and invalidate unsettle it
            # where last frame's camera saw each point: what temporal passes reproject by
            valid = self._last_view_proj is not None and valid_frames > 0
            fd["prev_view_proj"] = self._last_view_proj if valid else fd["view_proj"]
            self._last_view_proj = fd["view_proj"].copy()
            self._settled = not moved and valid
        if self.jitter:
            x, y = jitter_offset(total_frames)
            w, h = viewport
            fd["jitter"] = (x, y, 2.0 * x / w, 2.0 * y / h)
            self._jitter_written = True
        elif self._jitter_written:
            fd["jitter"] = (0.0, 0.0, 0.0, 0.0)
            self._jitter_written = False
