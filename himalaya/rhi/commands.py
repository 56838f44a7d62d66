"""Command pools, one-shot submissions and debug labels.

``TimestampPool`` and the image/buffer transfer helpers live in their own modules and
are re-exported here, so ``from himalaya.rhi.commands import readback_image`` works.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from himalaya.rhi import vk
from himalaya.rhi.debug import DebugUtils
from himalaya.rhi.device import Queue
from himalaya.rhi.sync import Timeline
from himalaya.rhi.timestamps import TimestampPool
from himalaya.rhi.transfer import readback_buffer, readback_image, upload_buffer, upload_image

__all__ = [
    "Commands",
    "TimestampPool",
    "readback_buffer",
    "readback_image",
    "upload_buffer",
    "upload_image",
]

R = TypeVar("R")

_NO_TIMEOUT = 0xFFFFFFFFFFFFFFFF


class Commands:
    def __init__(
        self, device: Any, queues: dict[str, Queue], timeline: Timeline, debug: DebugUtils
    ) -> None:
        self.device = device
        self.queues = queues
        self.timeline = timeline
        self.debug = debug
        # one pool per queue family, command buffers individually resettable
        self.pools: dict[int, Any] = {}
        for queue in queues.values():
            if queue.family not in self.pools:
                info = vk.VkCommandPoolCreateInfo(
                    flags=vk.VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT,
                    queueFamilyIndex=queue.family,
                )
                self.pools[queue.family] = vk.vkCreateCommandPool(device, info, None)
        # called with the timeline value of each immediate submission (staging reclaim)
        self.on_submit: list[Callable[[int], None]] = []
        self._busy = False
        self._immediate_cmd = self.allocate("graphics")[0]
        self._fence = vk.vkCreateFence(device, vk.VkFenceCreateInfo(), None)
        self._fences = vk.ffi.new("VkFence[1]", [self._fence])
        self._begin_info = vk.ffi.new("VkCommandBufferBeginInfo*")
        self._begin_info.sType = vk.VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO
        self._begin_info.flags = vk.VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT
        self._cmd_info = vk.ffi.new("VkCommandBufferSubmitInfo*")
        self._cmd_info.sType = vk.VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO
        self._cmd_info.commandBuffer = self._immediate_cmd
        self._signal_info = vk.ffi.new("VkSemaphoreSubmitInfo*")
        self._signal_info.sType = vk.VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO
        self._signal_info.semaphore = timeline.semaphore
        self._signal_info.stageMask = vk.VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT
        self._submit_info = vk.ffi.new("VkSubmitInfo2*")
        self._submit_info.sType = vk.VK_STRUCTURE_TYPE_SUBMIT_INFO_2
        self._submit_info.commandBufferInfoCount = 1
        self._submit_info.pCommandBufferInfos = self._cmd_info
        self._submit_info.signalSemaphoreInfoCount = 1
        self._submit_info.pSignalSemaphoreInfos = self._signal_info

    def allocate(
        self, queue: str = "graphics", count: int = 1, *, secondary: bool = False
    ) -> list[Any]:
        """Command buffers from the pool of ``queue``'s family ("graphics", "compute", ...)."""
        info = vk.VkCommandBufferAllocateInfo(
            commandPool=self.pools[self.queues[queue].family],
            level=vk.VK_COMMAND_BUFFER_LEVEL_SECONDARY
            if secondary
            else vk.VK_COMMAND_BUFFER_LEVEL_PRIMARY,
            commandBufferCount=count,
        )
        return list(vk.vkAllocateCommandBuffers(self.device, info))

    def free(self, queue: str, command_buffers: list[Any]) -> None:
        if not command_buffers:
            return  # a plan whose passes were all culled records nothing
        vk.vkFreeCommandBuffers(
            self.device,
            self.pools[self.queues[queue].family],
            len(command_buffers),
            command_buffers,
        )

    def immediate(self, fn: Callable[[Any], R]) -> R:
        """Record ``fn(cmd)`` into a one-time command buffer, submit on graphics, wait."""
        if self._busy:
            raise RuntimeError(
                "Commands.immediate is not reentrant: record into the cmd you were given"
            )
        self._busy = True
        cmd = self._immediate_cmd
        try:
            vk.check(vk.lib.vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer")
            vk.check(vk.lib.vkBeginCommandBuffer(cmd, self._begin_info), "vkBeginCommandBuffer")
            try:
                result = fn(cmd)
            finally:
                vk.check(vk.lib.vkEndCommandBuffer(cmd), "vkEndCommandBuffer")
            value = self.timeline.next()
            self._signal_info.value = value
            for hook in self.on_submit:
                hook(value)
            queue = self.queues["graphics"].handle
            vk.check(vk.lib.vkResetFences(self.device, 1, self._fences), "vkResetFences")
            vk.check(
                vk.lib.vkQueueSubmit2(queue, 1, self._submit_info, self._fence), "vkQueueSubmit2"
            )
            vk.check(
                vk.lib.vkWaitForFences(self.device, 1, self._fences, vk.VK_TRUE, _NO_TIMEOUT),
                "vkWaitForFences",
            )
        finally:
            self._busy = False
        return result

    def begin_label(
        self, cmd: Any, name: str, color: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    ) -> None:
        self.debug.begin_label(cmd, name, color)

    def end_label(self, cmd: Any) -> None:
        self.debug.end_label(cmd)

    def destroy(self) -> None:
        vk.vkDestroyFence(self.device, self._fence, None)
        for pool in self.pools.values():
            vk.vkDestroyCommandPool(self.device, pool, None)
        self.pools.clear()
