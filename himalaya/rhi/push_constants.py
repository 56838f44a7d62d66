"""Push constants with a persistent host buffer: fill ``values``, then ``push``."""

from __future__ import annotations

from typing import Any

import numpy as np

from himalaya.rhi import vk


class PushConstants:
    """``values`` is a one-element numpy record (structured dtype) or a byte array;
    ``push`` hands its bytes to ``vkCmdPushConstants`` without any conversion."""

    def __init__(self, layout: Any, dtype: np.dtype | int) -> None:
        self.layout = layout
        if isinstance(dtype, int):
            self.values = np.zeros(dtype, dtype=np.uint8)
        else:
            self.values = np.zeros(1, dtype=np.dtype(dtype))
        self.size = self.values.nbytes
        if self.size % 4:
            raise ValueError(f"push constant size must be a multiple of 4, got {self.size}")
        self._ptr = vk.ffi.from_buffer(self.values)

    def push(self, cmd: Any) -> None:
        vk.lib.vkCmdPushConstants(cmd, self.layout, vk.VK_SHADER_STAGE_ALL, 0, self.size, self._ptr)
