"""The uniform Params blocks of a plan's passes that set ``uniform_params``
(himalaya.graph.uniforms): one host-visible buffer per pass, written when the plan is
built and whenever a parameter changes (with the device idle), read where it is by the
recorded frames."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from himalaya.graph.pass_api import PassParams
from himalaya.graph.uniforms import block_size, pack
from himalaya.rhi import vk

if TYPE_CHECKING:
    from himalaya.rhi.context import Context
    from himalaya.rhi.handles import BufferHandle
    from himalaya.rhi.resources import Buffer


class ParamsBlocks:
    def __init__(self, ctx: Context) -> None:
        self.ctx = ctx
        self._buffers: dict[str, BufferHandle] = {}

    def create(self, pass_name: str, params: PassParams) -> None:
        self._buffers[pass_name] = self.ctx.resources.create_buffer(
            f"{pass_name}.params", block_size(type(params)),
            vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "upload")
        self.write(pass_name, params)

    def write(self, pass_name: str, params: PassParams) -> None:
        """Only while no frame that reads the block is in flight."""
        data = pack(params)
        mapped = self.ctx.resources.buffer(self._buffers[pass_name]).mapped
        assert mapped is not None
        mapped[: len(data)] = np.frombuffer(data, np.uint8)

    def buffer(self, pass_name: str) -> Buffer | Any:
        """The pass's block, or None for a pass without one."""
        handle = self._buffers.get(pass_name)
        return self.ctx.resources.buffer(handle) if handle is not None else None

    def destroy(self) -> None:
        for handle in self._buffers.values():
            self.ctx.resources.destroy(handle)
        self._buffers = {}
