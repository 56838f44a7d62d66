"""GPU milliseconds per pass: one timestamp pool per frame slot, each pass writing a
begin and an end query at its plan order; a slot's queries are read once its frame has
finished, every ``interval`` frames (reading them can stall the host on some drivers,
lavapipe among them)."""

from __future__ import annotations

from typing import Any

import numpy as np

from himalaya.graph.plan import Plan
from himalaya.rhi.commands import TimestampPool
from himalaya.rhi.context import Context


class FrameTimings:
    def __init__(self, interval: int) -> None:
        self.interval = max(1, interval)
        self.pools: list[TimestampPool] = []
        self.last_ms: dict[str, float] = {}  # the latest reading of each pass

    def create(self, ctx: Context, plan: Plan, slots: int) -> None:
        self.pools = [TimestampPool(ctx, 2 * max(1, len(plan.passes))) for _ in range(slots)]

    def pool(self, slot: int) -> Any:
        return self.pools[slot]

    def collect(self, plan: Plan, slot: int, frame: int, slots: int, *,
                now: bool = False) -> None:
        """Read ``slot``'s queries (its frame has finished) when due, or ``now``; ``frame``:
        frames rendered since the pools were created."""
        if frame < slots or not self.pools:
            return
        # the slots are read in consecutive frames, once every interval
        since = frame - slots
        if not now and self.interval > 1 and since % self.interval >= slots:
            return
        ms = self.pools[slot].results_ms()
        for p in plan.passes:
            value = float(ms[p.order])
            if not np.isnan(value):
                self.last_ms[p.name] = value

    def destroy(self) -> None:
        for pool in self.pools:
            pool.destroy()
        self.pools = []
