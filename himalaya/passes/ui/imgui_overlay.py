"""Dear ImGui over the display image: our own renderer backend for imgui-bundle (its
Python build ships none for Vulkan), as a pass that is recorded anew every frame.

The pass copies ``background`` into ``target`` (a fullscreen triangle) and draws the
current ImGui draw data over it. Without an ImGui context, or before ``imgui.render()``,
it only copies the background, so headless pipelines can end with it too.

GPU objects live in one ``ImGuiBackend`` per Vulkan context (``imgui_backend``), not in
the pass. The application's side, with ``configure_io`` and ``shutdown`` from there:

    imgui.create_context(); configure_io(imgui.get_io())
    ... every frame: imgui.new_frame(); widgets; imgui.render(); executor.render_frame(...)
    at exit: shutdown(ctx) before imgui.destroy_context() and ctx.destroy()
"""

from __future__ import annotations

import ctypes
import itertools
import struct
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np

from himalaya.graph.pass_api import Pass, PassParams, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, color_attachment, sampled
from himalaya.passes.ui.imgui_backend import Stream, backend, imported_imgui
from himalaya.rhi import vk
from himalaya.rhi.pipelines import VertexAttribute, VertexBinding
from himalaya.rhi.rendering import ColorAttachment, RenderingScope

# ImDrawVert as the vertex shader reads it (shaders/ui/imgui.vert); a test checks it
# against imgui.VERTEX_SIZE and imgui.VERTEX_BUFFER_*_OFFSET.
VERTEX_DTYPE = np.dtype({
    "names": ["pos", "uv", "col"],
    "formats": [("<f4", 2), ("<f4", 2), ("u1", 4)],
    "offsets": [0, 8, 16],
    "itemsize": 20,
})
VERTEX_BINDINGS = (VertexBinding(0, VERTEX_DTYPE.itemsize),)
VERTEX_ATTRIBUTES = (
    VertexAttribute(0, 0, "rg32f", VERTEX_DTYPE.fields["pos"][1]),
    VertexAttribute(1, 0, "rg32f", VERTEX_DTYPE.fields["uv"][1]),
    VertexAttribute(2, 0, "rgba8", VERTEX_DTYPE.fields["col"][1]),  # UNORM: 0..1 in the shader
)
# vec2 scale, vec2 translate, uint texture_index (imgui.vert / imgui.frag)
PUSH_FORMAT = "<4fI"
PUSH_SIZE = struct.calcsize(PUSH_FORMAT)

# What the background may be: display-encoded UNORM, or float values (copied, clamped by
# a UNORM target).
BACKGROUND_FORMATS = ("rgba8", "bgra8", "rgba16f", "rgba32f", "r11g11b10f")
_INSTANCE_SERIALS = itertools.count(1)


def _current_draw_data() -> tuple[Any, Any] | None:
    """(imgui module, ImDrawData) when the current ImGui context has rendered a frame."""
    imgui = imported_imgui()
    if imgui is None or imgui.get_current_context() is None:
        return None
    dd = imgui.get_draw_data()  # None between new_frame() and render()
    return (imgui, dd) if dd is not None and dd.valid else None


# -- the pass ----------------------------------------------------------------------------


@register_pass("imgui_overlay")
class ImGuiOverlay(Pass):
    """The background, then the ImGui draw data of this frame, into ``target``."""

    kind = "graphics"
    manual_rendering = True  # texture uploads are recorded before the rendering scope
    records_every_frame = True

    class Params(PassParams):
        format: Literal["bgra8", "rgba8"] = structural(
            "bgra8", "target format: bgra8 is the swapchain's (B8G8R8A8_UNORM), rgba8 an "
            "ordinary image; both hold display-encoded values")

    def __init__(self, name: str, params: PassParams, settings: Mapping[str, Any]) -> None:
        super().__init__(name, params, settings)
        self._serial = next(_INSTANCE_SERIALS)  # tells the backend of a rebuilt graph

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, ImGuiOverlay.Params)
        return [
            sampled("background", formats=BACKGROUND_FORMATS, sampler="nearest_clamp"),
            # every pixel is written by the composite: the old contents are not loaded
            color_attachment("target", ImageSpec(params.format), load="dont_care"),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.ctx = setup.ctx
        self.composite = setup.graphics("ui/composite.vert", "ui/composite.frag", cull="none",
                                        name="imgui_overlay:composite")
        self.draw_pipeline = setup.graphics(
            "ui/imgui.vert", "ui/imgui.frag", cull="none", blend="alpha",
            vertex_bindings=VERTEX_BINDINGS, vertex_attributes=VERTEX_ATTRIBUTES,
            push_constant_size=PUSH_SIZE, name="imgui_overlay:draw")
        self._scopes: dict[tuple[int, int, int], RenderingScope] = {}
        self._scissor = vk.ffi.new("VkRect2D*")

    def record(self, rec: PassRecording) -> None:
        current = _current_draw_data()
        target = rec.image("target")
        width, height = target.desc.width, target.desc.height
        stream = None
        if current is not None:
            imgui, draw_data = current
            b = backend(self.ctx)
            stream = b.stream(rec.cmd, self.name, self._serial)
            b.update_textures(imgui, rec.cmd, draw_data.textures)
        scope = self._scope(target.view, width, height)
        scope.begin(rec.cmd)
        rec.bind(self.composite)
        rec.draw(3)
        if current is not None and stream is not None:
            self._draw(*current, rec, stream, width, height)
        scope.end(rec.cmd)

    def _scope(self, view: Any, width: int, height: int) -> RenderingScope:
        """One prepared scope per target view (the swapchain has a few images)."""
        key = (int(vk.ffi.cast("uintptr_t", view)), width, height)
        scope = self._scopes.get(key)
        if scope is None:
            if len(self._scopes) >= 8:  # views of a recreated swapchain
                self._scopes.clear()
            scope = self._scopes[key] = RenderingScope(
                width, height, [ColorAttachment(view, load="dont_care")])
        return scope

    def _draw(self, imgui: Any, dd: Any, rec: PassRecording, stream: Stream,
              fb_width: int, fb_height: int) -> None:
        disp_w, disp_h = dd.display_size.x, dd.display_size.y
        index_size = imgui.INDEX_SIZE
        vtx_bytes = dd.total_vtx_count * VERTEX_DTYPE.itemsize
        idx_bytes = dd.total_idx_count * index_size
        if idx_bytes == 0 or disp_w <= 0 or disp_h <= 0:
            return
        vb = stream.reserve("vertex", vtx_bytes)
        ib = stream.reserve("index", idx_bytes)
        assert vb.mapped is not None and ib.mapped is not None
        lists = list(dd.cmd_lists)
        # all lists into one vertex and one index buffer (memmove: no Python per vertex)
        v_dst, i_dst = vb.mapped.ctypes.data, ib.mapped.ctypes.data
        for dl in lists:
            n = dl.vtx_buffer.size() * VERTEX_DTYPE.itemsize
            ctypes.memmove(v_dst, dl.vtx_buffer.data_address(), n)
            v_dst += n
            n = dl.idx_buffer.size() * index_size
            ctypes.memmove(i_dst, dl.idx_buffer.data_address(), n)
            i_dst += n

        cmd = rec.cmd
        rec.bind(self.draw_pipeline)
        stream.vk_buffers[0] = vb.vk
        vk.lib.vkCmdBindVertexBuffers(cmd, 0, 1, stream.vk_buffers, stream.offsets)
        vk.lib.vkCmdBindIndexBuffer(cmd, ib.vk, 0, vk.VK_INDEX_TYPE_UINT16 if index_size == 2
                                    else vk.VK_INDEX_TYPE_UINT32)
        # display coordinates -> clip space (Vulkan's y points down, as ImGui's does)
        ox, oy = dd.display_pos.x, dd.display_pos.y
        sx, sy = 2.0 / disp_w, 2.0 / disp_h
        tx, ty = -1.0 - ox * sx, -1.0 - oy * sy
        # clip rectangles are in display coordinates; scissors in framebuffer pixels
        fx, fy = dd.framebuffer_scale.x, dd.framebuffer_scale.y
        capacity = self.ctx.descriptors.bindless.textures.capacity
        scissor = self._scissor
        bound = -1
        vtx_base = idx_base = 0
        for dl in lists:
            for c in dl.cmd_buffer:
                count = c.elem_count
                if count == 0:  # user callbacks (not callable from Python) draw nothing
                    continue
                r = c.clip_rect
                x0 = max((r.x - ox) * fx, 0.0)
                y0 = max((r.y - oy) * fy, 0.0)
                x1 = min((r.z - ox) * fx, float(fb_width))
                y1 = min((r.w - oy) * fy, float(fb_height))
                if x1 <= x0 or y1 <= y0:
                    continue
                scissor.offset.x, scissor.offset.y = int(x0), int(y0)
                scissor.extent.width, scissor.extent.height = int(x1 - x0), int(y1 - y0)
                vk.lib.vkCmdSetScissor(cmd, 0, 1, scissor)
                tex_id = c.get_tex_id()
                if not 0 <= tex_id < capacity:
                    tex_id = 0  # an id that is no bindless index: the white default
                if tex_id != bound:
                    rec.push_constants(self.draw_pipeline,
                                       struct.pack(PUSH_FORMAT, sx, sy, tx, ty, tex_id))
                    bound = tex_id
                vk.lib.vkCmdDrawIndexed(cmd, count, 1, c.idx_offset + idx_base,
                                        c.vtx_offset + vtx_base, 0)
            vtx_base += dl.vtx_buffer.size()
            idx_base += dl.idx_buffer.size()
