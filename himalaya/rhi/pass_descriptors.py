"""A pass's set 2 as an ordinary descriptor set, written once and bound with one call.

The same slots as ``PushDescriptorWriter``, but bound instead of pushed: the validation
layer's synchronization checks (1.3.239 on Debian 12) follow the accesses of bound sets
and miss those of push descriptors, and the graph relies on those checks to prove its
barriers. Updates happen while no command buffer using the set is pending (the executor
waits for the device before it rebuilds).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from himalaya.rhi import vk
from himalaya.rhi.push_descriptors import PASS_SET, PushDescriptorWriter

if TYPE_CHECKING:
    from himalaya.rhi.context import Context


class PassDescriptorSet(PushDescriptorWriter):
    def __init__(
        self,
        ctx: Context,
        kinds: Sequence[str],
        resources: Sequence[Any] | None = None,
        *,
        sampler: str | Any = "linear_clamp",
    ) -> None:
        self.set = ctx.descriptors.allocate_pass_set(tuple(kinds)) if kinds else None
        self._sets = vk.ffi.new("VkDescriptorSet[1]", [self.set] if self.set else [])
        self._dirty = True
        super().__init__(ctx, kinds, resources, sampler=sampler)
        for i in range(self.count):
            self.writes[i].dstSet = self.set

    def update(self, i: int, resource: Any, **kw: Any) -> None:
        super().update(i, resource, **kw)
        self._dirty = True

    def flush(self) -> None:
        if self._unset:
            missing = ", ".join(f"{i} ({self.kinds[i]})" for i in sorted(self._unset))
            raise RuntimeError(f"pass descriptors: bindings never written: {missing}")
        if self._dirty and self.count:
            vk.lib.vkUpdateDescriptorSets(self.ctx.device, self.count, self.writes, 0, vk.ffi.NULL)
        self._dirty = False

    def push(self, cmd: Any, bind_point: int, layout: Any) -> None:
        """Bind set 2 (the name matches PushDescriptorWriter so passes need not care)."""
        self.flush()
        if self.count:
            vk.lib.vkCmdBindDescriptorSets(
                cmd, bind_point, layout, PASS_SET, 1, self._sets, 0, vk.ffi.NULL
            )

    def destroy(self) -> None:
        if self.set is not None:
            self.ctx.descriptors.free_pass_set(self.set)
            self.set = None
