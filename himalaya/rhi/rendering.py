"""Dynamic-rendering scopes prepared once: ``begin`` also sets viewport and scissor."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from himalaya.rhi import vk

LoadOp = Literal["load", "clear", "dont_care"]
StoreOp = Literal["store", "dont_care"]

_LOAD = {
    "load": vk.VK_ATTACHMENT_LOAD_OP_LOAD,
    "clear": vk.VK_ATTACHMENT_LOAD_OP_CLEAR,
    "dont_care": vk.VK_ATTACHMENT_LOAD_OP_DONT_CARE,
}
_STORE = {
    "store": vk.VK_ATTACHMENT_STORE_OP_STORE,
    "dont_care": vk.VK_ATTACHMENT_STORE_OP_DONT_CARE,
}


@dataclass(frozen=True)
class ColorAttachment:
    view: Any  # VkImageView
    load: LoadOp = "clear"
    store: StoreOp = "store"
    clear: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    layout: str = "COLOR_ATTACHMENT_OPTIMAL"
    # multisampled attachments: resolved (averaged) into this single-sample view
    resolve_view: Any = None
    resolve_layout: str = "COLOR_ATTACHMENT_OPTIMAL"


@dataclass(frozen=True)
class DepthAttachment:
    view: Any
    load: LoadOp = "clear"
    store: StoreOp = "store"
    clear: float = 0.0  # reverse-Z: far plane is 0
    layout: str = "DEPTH_ATTACHMENT_OPTIMAL"


class RenderingScope:
    def __init__(
        self,
        width: int,
        height: int,
        colors: Sequence[ColorAttachment] = (),
        depth: DepthAttachment | None = None,
        layers: int = 1,
    ) -> None:
        ffi = vk.ffi
        self.colors = ffi.new("VkRenderingAttachmentInfo[]", max(1, len(colors)))
        for i, c in enumerate(colors):
            a = self.colors[i]
            a.sType = vk.VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO
            a.imageView = c.view
            a.imageLayout = vk.layout(c.layout)
            a.loadOp = _LOAD[c.load]
            a.storeOp = _STORE[c.store]
            for k in range(4):
                a.clearValue.color.float32[k] = c.clear[k]
            if c.resolve_view is not None:
                a.resolveMode = vk.VK_RESOLVE_MODE_AVERAGE_BIT
                a.resolveImageView = c.resolve_view
                a.resolveImageLayout = vk.layout(c.resolve_layout)
        self.depth = ffi.new("VkRenderingAttachmentInfo*")
        if depth is not None:
            d = self.depth
            d.sType = vk.VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO
            d.imageView = depth.view
            d.imageLayout = vk.layout(depth.layout)
            d.loadOp = _LOAD[depth.load]
            d.storeOp = _STORE[depth.store]
            d.clearValue.depthStencil.depth = depth.clear
        info = self.info = ffi.new("VkRenderingInfo*")
        info.sType = vk.VK_STRUCTURE_TYPE_RENDERING_INFO
        info.renderArea.extent.width = width
        info.renderArea.extent.height = height
        info.layerCount = layers
        info.colorAttachmentCount = len(colors)
        info.pColorAttachments = self.colors if colors else ffi.NULL
        info.pDepthAttachment = self.depth if depth is not None else ffi.NULL
        self.viewport = ffi.new("VkViewport*")
        self.scissor = ffi.new("VkRect2D*")
        self.resize(width, height)

    def resize(self, width: int, height: int) -> None:
        self.info.renderArea.extent.width = width
        self.info.renderArea.extent.height = height
        v = self.viewport
        v.x, v.y, v.width, v.height, v.minDepth, v.maxDepth = (
            0.0,
            0.0,
            float(width),
            float(height),
            0.0,
            1.0,
        )
        self.scissor.extent.width = width
        self.scissor.extent.height = height

    def set_color_view(self, index: int, view: Any, resolve_view: Any = None) -> None:
        self.colors[index].imageView = view
        if resolve_view is not None:
            self.colors[index].resolveImageView = resolve_view

    def set_depth_view(self, view: Any) -> None:
        self.depth.imageView = view

    def begin(self, cmd: Any) -> None:
        vk.lib.vkCmdBeginRendering(cmd, self.info)
        vk.lib.vkCmdSetViewport(cmd, 0, 1, self.viewport)
        vk.lib.vkCmdSetScissor(cmd, 0, 1, self.scissor)

    def end(self, cmd: Any) -> None:
        vk.lib.vkCmdEndRendering(cmd)
