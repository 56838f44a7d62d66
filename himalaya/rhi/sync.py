"""Timeline semaphore: one monotonically increasing GPU progress counter."""

from __future__ import annotations

from typing import Any

from himalaya.rhi import vk

_NO_TIMEOUT = 0xFFFFFFFFFFFFFFFF


class Timeline:
    """``next()`` reserves a value for a submission to signal; ``completed()`` reads
    how far the GPU has got, without building any struct (all are prepared here)."""

    def __init__(self, device: Any, name: str = "timeline", debug: Any = None) -> None:
        self.device = device
        type_info = vk.ffi.new("VkSemaphoreTypeCreateInfo*")
        type_info.sType = vk.VK_STRUCTURE_TYPE_SEMAPHORE_TYPE_CREATE_INFO
        type_info.semaphoreType = vk.VK_SEMAPHORE_TYPE_TIMELINE
        info = vk.ffi.new("VkSemaphoreCreateInfo*")
        info.sType = vk.VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO
        info.pNext = type_info
        out = vk.ffi.new("VkSemaphore*")
        vk.check(vk.lib.vkCreateSemaphore(device, info, vk.ffi.NULL, out), "vkCreateSemaphore")
        self.semaphore = out[0]
        if debug is not None:
            debug.set_name(self.semaphore, vk.VK_OBJECT_TYPE_SEMAPHORE, name)
        # last value handed out by next(); the GPU reaches it some time after submission
        self.value = 0
        self._counter = vk.ffi.new("uint64_t*")
        self._wait_semaphores = vk.ffi.new("VkSemaphore[1]", [self.semaphore])
        self._wait_values = vk.ffi.new("uint64_t[1]")
        self._wait_info = vk.ffi.new("VkSemaphoreWaitInfo*")
        self._wait_info.sType = vk.VK_STRUCTURE_TYPE_SEMAPHORE_WAIT_INFO
        self._wait_info.semaphoreCount = 1
        self._wait_info.pSemaphores = self._wait_semaphores
        self._wait_info.pValues = self._wait_values

    def next(self) -> int:
        self.value += 1
        return self.value

    def completed(self) -> int:
        vk.check(
            vk.lib.vkGetSemaphoreCounterValue(self.device, self.semaphore, self._counter),
            "vkGetSemaphoreCounterValue",
        )
        return int(self._counter[0])

    def wait(self, value: int, timeout_ns: int = _NO_TIMEOUT) -> bool:
        """Block until the GPU reaches ``value``; False on timeout."""
        self._wait_values[0] = value
        result = vk.lib.vkWaitSemaphores(self.device, self._wait_info, timeout_ns)
        if result == vk.VK_TIMEOUT:
            return False
        vk.check(result, "vkWaitSemaphores")
        return True

    def destroy(self) -> None:
        if self.semaphore is not None:
            vk.lib.vkDestroySemaphore(self.device, self.semaphore, vk.ffi.NULL)
            self.semaphore = None
