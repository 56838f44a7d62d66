"""GPU timestamp queries, read back as durations of (begin, end) pairs."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from himalaya.rhi import vk

if TYPE_CHECKING:
    from himalaya.rhi.context import Context


class TimestampPool:
    """``count`` timestamps; query 2*i and 2*i+1 bracket interval i."""

    def __init__(self, ctx: Context, count: int) -> None:
        if count < 2 or count % 2:
            raise ValueError(f"timestamp count must be an even number >= 2, got {count}")
        self.device = ctx.device
        self.count = count
        self.period_ns = ctx.caps.timestamp_period_ns
        self.valid = ctx.caps.timestamp_valid
        bits = ctx.caps.timestamp_valid_bits
        self._mask = np.uint64((1 << bits) - 1 if 0 < bits < 64 else 0xFFFFFFFFFFFFFFFF)
        info = vk.VkQueryPoolCreateInfo(queryType=vk.VK_QUERY_TYPE_TIMESTAMP, queryCount=count)
        self.pool = vk.vkCreateQueryPool(self.device, info, None)
        # Fresh queries are in an undefined state; reset from the host before first use.
        vk.lib.vkResetQueryPool(self.device, self.pool, 0, count)
        # (value, availability) pairs of uint64, read in place without allocation
        self._raw = np.zeros((count, 2), dtype=np.uint64)
        self._raw_ptr = vk.ffi.cast("void*", vk.ffi.from_buffer(self._raw))

    def reset(self, cmd: Any, first: int = 0, count: int | None = None) -> None:
        vk.lib.vkCmdResetQueryPool(
            cmd, self.pool, first, self.count - first if count is None else count
        )

    def write(self, cmd: Any, index: int, stage: int | str = "ALL_COMMANDS") -> None:
        flags = stage if isinstance(stage, int) else vk.stage2(stage)
        vk.lib.vkCmdWriteTimestamp2(cmd, flags, self.pool, index)

    def raw(self) -> tuple[np.ndarray, np.ndarray]:
        """(tick values, availability) per query, without waiting."""
        flags = vk.VK_QUERY_RESULT_64_BIT | vk.VK_QUERY_RESULT_WITH_AVAILABILITY_BIT
        result = vk.lib.vkGetQueryPoolResults(
            self.device, self.pool, 0, self.count, self._raw.nbytes, self._raw_ptr, 16, flags
        )
        if result not in (vk.VK_SUCCESS, vk.VK_NOT_READY):
            vk.check(result, "vkGetQueryPoolResults")
        return self._raw[:, 0].copy(), self._raw[:, 1] != 0

    def results_ms(self) -> np.ndarray:
        """Milliseconds per interval; NaN where either end is not available yet."""
        ticks, available = self.raw()
        # modular difference: counters narrower than 64 bits wrap around
        delta = (ticks[1::2] - ticks[0::2]) & self._mask
        ms = delta.astype(np.float64) * self.period_ns * 1e-6
        ms[~(available[0::2] & available[1::2])] = np.nan
        return ms

    def destroy(self) -> None:
        vk.vkDestroyQueryPool(self.device, self.pool, None)
