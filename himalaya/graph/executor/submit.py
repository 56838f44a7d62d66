"""Command buffers per (segment, frame slot) and the frame's queue submissions.

The graphics queue signals the context's timeline (so deferred destroys and staging are
reclaimed); an async compute queue has a timeline of its own. A segment waits for the
segments of other queues it depends on; the first segment of each queue in a frame also
waits for the other queues' last work of the previous frame, so frames never overlap
across queues (the plan's cross-frame barriers assume one frame after another).
"""

from __future__ import annotations

from typing import Any

from himalaya.graph.executor.prepared import QUEUE_ROLE
from himalaya.graph.plan import Plan
from himalaya.rhi import vk
from himalaya.rhi.context import Context
from himalaya.rhi.sync import Timeline


class FrameSubmitter:
    def __init__(self, ctx: Context, plan: Plan, slots: int) -> None:
        self.ctx = ctx
        self.plan = plan
        self.slots = slots
        self._queue_of = {p.name: p.queue for p in plan.passes}
        queues = sorted({s.queue for s in plan.segments})
        self.timelines: dict[str, Timeline] = {"graphics": ctx.timeline}
        self._own: list[Timeline] = []
        for q in queues:
            if q not in self.timelines:
                t = Timeline(ctx.device, f"himalaya.{q}", ctx.debug)
                self.timelines[q] = t
                self._own.append(t)
        self.cmds: dict[tuple[int, int], Any] = {}
        for seg in plan.segments:
            buffers = ctx.commands.allocate(QUEUE_ROLE[seg.queue], slots)
            for slot in range(slots):
                self.cmds[(seg.index, slot)] = buffers[slot]
        self._begin = vk.ffi.new("VkCommandBufferBeginInfo*")
        self._begin.sType = vk.VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO
        self._first_on_queue = {}
        self._last_on_queue = {}
        for seg in plan.segments:
            self._first_on_queue.setdefault(seg.queue, seg.index)
            self._last_on_queue[seg.queue] = seg.index
        self._build_submits()
        # per slot: (timeline, value) pairs the slot's last frame signals
        self.pending: list[list[tuple[Timeline, int]]] = [[] for _ in range(slots)]
        self._last_values: dict[str, int] = {}
        # per slot: graphics command buffers for work after that slot's frame
        # (readbacks), allocated as needed and free again once the slot is waited for
        self._after: list[list[Any]] = [[] for _ in range(slots)]
        self._after_used = [0] * slots

    def queue_of(self, pass_name: str) -> str:
        return self._queue_of[pass_name]

    # -- recording --------------------------------------------------------------------------

    def begin(self, segment: int, slot: int) -> Any:
        cmd = self.cmds[(segment, slot)]
        vk.check(vk.lib.vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer")
        vk.check(vk.lib.vkBeginCommandBuffer(cmd, self._begin), "vkBeginCommandBuffer")
        return cmd

    def end(self, segment: int, slot: int) -> None:
        vk.check(vk.lib.vkEndCommandBuffer(self.cmds[(segment, slot)]), "vkEndCommandBuffer")

    # -- submitting ---------------------------------------------------------------------------

    def _build_submits(self) -> None:
        self._submits: dict[tuple[int, int], tuple[Any, Any, Any, list[tuple[str, int]]]] = {}
        queues = {s.queue for s in self.plan.segments}
        for seg in self.plan.segments:
            # (queue, segment index or -1 for "last segment of previous frame")
            waits = [(w.queue, w.segment) for w in seg.waits]
            if self._first_on_queue[seg.queue] == seg.index:
                waits += [(q, -1) for q in sorted(queues) if q != seg.queue]
            for slot in range(self.slots):
                # one spare entry each for a presentation's binary semaphores
                info, keep, wait_infos, signal = _submit_info(
                    self.cmds[(seg.index, slot)], len(waits) + 1, 2)
                for i, (q, _) in enumerate(waits):
                    wait_infos[i].semaphore = self.timelines[q].semaphore
                signal[0].semaphore = self.timelines[seg.queue].semaphore
                info.waitSemaphoreInfoCount = len(waits)
                info.signalSemaphoreInfoCount = 1
                self._submits[(seg.index, slot)] = (info, keep, signal, waits)

    def submit(self, slot: int, present: Any = None) -> None:
        """``present``: a PresentSync whose binary semaphores the frame waits for (the
        swapchain image is acquired) and signals (rendering into it is done)."""
        values: dict[int, int] = {}
        pending = []
        for seg in self.plan.segments:
            info, _, signal, waits = self._submits[(seg.index, slot)]
            wait_infos = info.pWaitSemaphoreInfos
            for i, (q, target) in enumerate(waits):
                value = values.get(target) if target >= 0 else self._last_values.get(q)
                # nothing to wait for on the very first frame: wait on a reached value
                wait_infos[i].value = value if value is not None else 0
            info.waitSemaphoreInfoCount = len(waits)
            info.signalSemaphoreInfoCount = 1
            if present is not None:
                if seg.index == present.wait_segment:
                    extra = wait_infos[len(waits)]
                    extra.sType = vk.VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO
                    extra.semaphore = present.acquired
                    extra.value = 0
                    extra.stageMask = vk.VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT
                    info.waitSemaphoreInfoCount = len(waits) + 1
                if seg.index == present.signal_segment:
                    signal[1].sType = vk.VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO
                    signal[1].semaphore = present.rendered
                    signal[1].value = 0
                    signal[1].stageMask = vk.VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT
                    info.signalSemaphoreInfoCount = 2
            timeline = self.timelines[seg.queue]
            value = timeline.next()
            signal[0].value = value
            values[seg.index] = value
            queue = self.ctx.queues[QUEUE_ROLE[seg.queue]].handle
            vk.check(vk.lib.vkQueueSubmit2(queue, 1, info, vk.ffi.NULL), "vkQueueSubmit2")
            if self._last_on_queue[seg.queue] == seg.index:
                pending.append((timeline, value))
                self._last_values[seg.queue] = value
        self.pending[slot] = pending
        for hook in self.ctx.commands.on_submit:
            hook(self.ctx.timeline.value)

    def begin_after_frame(self, slot: int) -> Any:
        """A command buffer for work after the frame last submitted in ``slot``; submit it
        with ``submit_after_frame`` before beginning another."""
        pool = self._after[slot]
        if self._after_used[slot] == len(pool):
            pool.extend(self.ctx.commands.allocate("graphics", 1))
        cmd = pool[self._after_used[slot]]
        vk.check(vk.lib.vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer")
        vk.check(vk.lib.vkBeginCommandBuffer(cmd, self._begin), "vkBeginCommandBuffer")
        return cmd

    def submit_after_frame(self, slot: int) -> int:
        """Submit ``begin_after_frame``'s command buffer on the graphics queue, after the
        frame's last work on every queue; the next frame waits for it on every queue too.
        Returns the graphics timeline value it signals."""
        cmd = self._after[slot][self._after_used[slot]]
        vk.check(vk.lib.vkEndCommandBuffer(cmd), "vkEndCommandBuffer")
        others = [(self.timelines[q], v) for q, v in sorted(self._last_values.items())
                  if q != "graphics"]
        info, _keep, waits, signal = _submit_info(cmd, max(1, len(others)), 1)
        for w, (timeline, value) in zip(waits, others, strict=False):
            w.semaphore = timeline.semaphore
            w.value = value
        info.waitSemaphoreInfoCount = len(others)
        value = self.ctx.timeline.next()
        signal[0].semaphore = self.ctx.timeline.semaphore
        signal[0].value = value
        queue = self.ctx.queues[QUEUE_ROLE["graphics"]].handle
        vk.check(vk.lib.vkQueueSubmit2(queue, 1, info, vk.ffi.NULL), "vkQueueSubmit2")
        self._last_values["graphics"] = value
        self.pending[slot].append((self.ctx.timeline, value))
        self._after_used[slot] += 1
        for hook in self.ctx.commands.on_submit:
            hook(value)
        return value

    def wait_slot(self, slot: int) -> None:
        for timeline, value in self.pending[slot]:
            timeline.wait(value)
        self.pending[slot] = []
        self._after_used[slot] = 0
        if self.ctx.resources is not None:
            self.ctx.resources.collect()

    def wait_all(self) -> None:
        for slot in range(self.slots):
            self.wait_slot(slot)

    def destroy(self) -> None:
        self.wait_all()
        by_queue: dict[str, list[Any]] = {}
        for seg in self.plan.segments:
            for slot in range(self.slots):
                by_queue.setdefault(QUEUE_ROLE[seg.queue], []).append(self.cmds[(seg.index, slot)])
        for pool in self._after:
            by_queue.setdefault(QUEUE_ROLE["graphics"], []).extend(pool)
            pool.clear()
        for role, buffers in by_queue.items():
            self.ctx.commands.free(role, buffers)
        for t in self._own:
            t.destroy()
        self.cmds.clear()


def _submit_info(cmd: Any, waits: int, signals: int) -> tuple[Any, Any, Any, Any]:
    """A VkSubmitInfo2 of one command buffer with ``waits`` and ``signals`` semaphore
    entries at every stage (the caller sets semaphores, values and counts); returns
    (info, what must stay alive with it, wait entries, signal entries)."""
    ffi = vk.ffi
    cmd_info = ffi.new("VkCommandBufferSubmitInfo*")
    cmd_info.sType = vk.VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO
    cmd_info.commandBuffer = cmd
    wait_infos = ffi.new("VkSemaphoreSubmitInfo[]", waits)
    signal_infos = ffi.new("VkSemaphoreSubmitInfo[]", signals)
    for entry in (*wait_infos, *signal_infos):
        entry.sType = vk.VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO
        entry.stageMask = vk.VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT
    info = ffi.new("VkSubmitInfo2*")
    info.sType = vk.VK_STRUCTURE_TYPE_SUBMIT_INFO_2
    info.commandBufferInfoCount = 1
    info.pCommandBufferInfos = cmd_info
    info.waitSemaphoreInfoCount = waits
    info.pWaitSemaphoreInfos = wait_infos
    info.signalSemaphoreInfoCount = signals
    info.pSignalSemaphoreInfos = signal_infos
    return info, (cmd_info, wait_infos, signal_infos), wait_infos, signal_infos
