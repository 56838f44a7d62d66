"""Dear ImGui over the display image: our own renderer backend for imgui-bundle (its
Python build ships none for Vulkan), as a pass that is recorded anew every frame.

The pass copies ``background`` into ``target`` (a fullscreen triangle) and draws the
current ImGui draw data over it. Without an ImGui context, or before ``imgui.render()``,
it only copies the background, so headless pipelines can end with it too.

GPU objects live in one ``ImGuiBackend`` per Vulkan context, not in the pass: the viewer
recompiles the graph (new pass instances) when it switches pipelines, and ImGui sends a
texture's ``WantCreate`` only once. The application's side:

    imgui.create_context(); configure_io(imgui.get_io())
    ... every frame: imgui.new_frame(); widgets; imgui.render(); executor.render_frame(...)
    at exit: shutdown(ctx) before imgui.destroy_context() and ctx.destroy()

ImTextureID is an index into the bindless texture table (set 1), so ``imgui.image()`` can
show any texture registered with ``ctx.descriptors.register_texture``. One ImGui context
per Vulkan context at a time: textures the draw data no longer lists are destroyed.
"""

from __future__ import annotations

import ctypes
import itertools
import struct
import sys
import weakref
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from himalaya.graph.pass_api import Pass, PassParams, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageDesc, Slot, color_attachment, sampled
from himalaya.rhi import vk
from himalaya.rhi.barriers import BarrierBatch, ImageBarrier
from himalaya.rhi.desc import ImageDesc as GpuImageDesc
from himalaya.rhi.handles import BufferHandle, ImageHandle
from himalaya.rhi.pipelines import VertexAttribute, VertexBinding
from himalaya.rhi.rendering import ColorAttachment, RenderingScope
from himalaya.rhi.resources import Buffer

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
_MIN_STREAM_BYTES = 64 * 1024
_MAX_STREAMS = 8  # (command buffer, pass) streams kept; a viewer uses two
_INSTANCE_SERIALS = itertools.count(1)
_TEXTURE_SAMPLER = "linear_clamp"  # ImGui needs bilinear filtering (baked AA lines)


def _imgui() -> Any | None:
    """The imgui module if the application has imported it; otherwise no ImGui context can
    exist, and a headless run does not pay for importing imgui-bundle (~0.2 s)."""
    bundle = sys.modules.get("imgui_bundle")
    return None if bundle is None else bundle.imgui


def _current_draw_data() -> tuple[Any, Any] | None:
    """(imgui module, ImDrawData) when the current ImGui context has rendered a frame."""
    imgui = _imgui()
    if imgui is None or imgui.get_current_context() is None:
        return None
    dd = imgui.get_draw_data()  # None between new_frame() and render()
    return (imgui, dd) if dd is not None and dd.valid else None


def configure_io(io: Any, ctx: Any = None) -> None:
    """What a renderer backend declares, once after ``imgui.create_context()``: it handles
    ImGui's texture requests (1.92 protocol) and honours ``ImDrawCmd.vtx_offset``; with
    ``ctx``, the device's largest 2D image bounds ImGui's textures (the current context's).
    (imgui-bundle exposes ``io.backend_renderer_name`` read-only, so no name is set.)"""
    from imgui_bundle import imgui

    io.backend_flags |= (imgui.BackendFlags_.renderer_has_textures
                         | imgui.BackendFlags_.renderer_has_vtx_offset)
    if ctx is not None:
        platform = imgui.get_platform_io()
        platform.renderer_texture_max_width = ctx.caps.max_image_dimension_2d
        platform.renderer_texture_max_height = ctx.caps.max_image_dimension_2d


# -- the backend: GPU objects of one Vulkan context -------------------------------------


@dataclass
class _Texture:
    image: ImageHandle
    index: int  # bindless index, which is the ImTextureID
    width: int
    height: int


class _Stream:
    """Host-visible vertex and index buffers for one command buffer. Re-recording
    a command buffer means its last submission has finished, so its stream can be
    rewritten then; ``rec.cmd`` names the frame slot without reaching into the executor."""

    _USAGE = {
        "vertex": vk.VK_BUFFER_USAGE_VERTEX_BUFFER_BIT,
        "index": vk.VK_BUFFER_USAGE_INDEX_BUFFER_BIT,
    }

    def __init__(self, ctx: Any) -> None:
        self.ctx = ctx
        self.handles: dict[str, BufferHandle] = {}
        self.buffers: dict[str, Buffer] = {}
        self.vk_buffers = vk.ffi.new("VkBuffer[1]")
        self.offsets = vk.ffi.new("VkDeviceSize[1]", [0])

    def reserve(self, kind: str, nbytes: int) -> Buffer:
        """A buffer of at least ``nbytes``; a larger one replaces a too small one (the old
        one is destroyed once the GPU has finished everything submitted so far)."""
        buf = self.buffers.get(kind)
        if buf is not None and buf.size >= nbytes:
            return buf
        size = max(_MIN_STREAM_BYTES, 1 << max(0, nbytes - 1).bit_length())
        if buf is not None:
            size = max(size, 2 * buf.size)
            self.ctx.resources.destroy(self.handles[kind], after=self.ctx.timeline.value)
        res = self.ctx.resources
        handle = res.create_buffer(f"imgui.{kind}", size, self._USAGE[kind], "upload")
        self.handles[kind] = handle
        self.buffers[kind] = buf = res.buffer(handle)
        return buf

    def destroy(self, after: int) -> None:
        for handle in self.handles.values():
            self.ctx.resources.destroy(handle, after=after)
        self.handles.clear()
        self.buffers.clear()


class ImGuiBackend:
    """ImGui's textures and per-command-buffer streams on one Vulkan context; it outlives
    graph rebuilds. Get it with ``backend(ctx)``; ``shutdown(ctx)`` releases it."""

    def __init__(self, ctx: Any) -> None:
        self.ctx = ctx
        self.textures: dict[int, _Texture] = {}  # by ImTextureID
        self._streams: OrderedDict[tuple[int, str], _Stream] = OrderedDict()
        self._instances: dict[str, int] = {}  # pass name -> instance serial now recording
        # textures ImGui gave up, released once the GPU passes the timeline value
        self._retired: list[tuple[int, _Texture]] = []
        self._temporary: list[BufferHandle] = []  # staging too large for the ring

    @property
    def stream_count(self) -> int:
        return len(self._streams)

    def stream(self, cmd: Any, owner: str, instance: int) -> _Stream:
        """The stream of ``owner`` (a pass name) in command buffer ``cmd``. A new pass
        instance of that name means a rebuilt graph, whose old command buffers are gone:
        their streams are released then, so rebuilds (resizes) leave nothing behind."""
        if self._instances.get(owner) != instance:
            self._instances[owner] = instance
            for stale in [k for k in self._streams if k[1] == owner]:
                self._streams.pop(stale).destroy(after=self.ctx.timeline.value)
        key = (int(vk.ffi.cast("uintptr_t", cmd)), owner)
        stream = self._streams.get(key)
        if stream is None:
            stream = self._streams[key] = _Stream(self.ctx)
            if len(self._streams) > _MAX_STREAMS:  # e.g. overlay passes of other names
                _, old = self._streams.popitem(last=False)
                old.destroy(after=self.ctx.timeline.value)
        self._streams.move_to_end(key)
        return stream

    # -- textures (ImGui 1.92 protocol) ------------------------------------------------

    def update_textures(self, imgui: Any, cmd: Any, textures: Any) -> None:
        """Answer every request in ``draw_data.textures``: create, update (the update
        rectangle) or destroy. Uploads are recorded into ``cmd``, before the rendering
        scope; the executor submits the frame right after recording this pass."""
        self._collect_retired()
        for handle in self._temporary:  # staging of the frame before, submitted by now
            self.ctx.resources.destroy(handle, after=self.ctx.timeline.value)
        self._temporary.clear()
        if textures is None:  # the application handles textures itself
            return
        status = imgui.ImTextureStatus
        uploads: list[tuple[_Texture, np.ndarray, int, int, bool]] = []
        listed: set[int] = set()
        for tex in textures:
            state = tex.status
            ours = self.textures.get(tex.tex_id)
            if state == status.want_create or (state == status.want_updates and ours is None):
                # (an update of a texture we never made, e.g. after shutdown: made anew)
                ours = self._create(tex)
                uploads.append((ours, _texels(imgui, tex, 0, 0, tex.width, tex.height), 0, 0,
                                True))
                tex.set_tex_id(ours.index)
                tex.set_status(status.ok)
            elif state == status.want_updates and ours is not None:
                r = tex.update_rect
                if r.w > 0 and r.h > 0:
                    uploads.append((ours, _texels(imgui, tex, r.x, r.y, r.w, r.h), r.x, r.y,
                                    False))
                tex.set_status(status.ok)
            elif state == status.want_destroy:
                if ours is not None:
                    self._retire(self.textures.pop(tex.tex_id))
                tex.set_tex_id(0)
                tex.set_status(status.destroyed)
            listed.add(tex.tex_id)
        # a texture ImGui no longer knows (its context was destroyed without shutdown)
        for tex_id in [t for t in self.textures if t not in listed]:
            self._retire(self.textures.pop(tex_id))
        if uploads:
            self._record_uploads(cmd, uploads)

    def _create(self, tex: Any) -> _Texture:
        res = self.ctx.resources
        handle = res.create_image(f"imgui.texture{tex.unique_id}",
                                  GpuImageDesc("rgba8", tex.width, tex.height))
        # sampled only after this frame's upload, whose barrier leaves it in this layout
        index = self.ctx.descriptors.register_texture(handle, _TEXTURE_SAMPLER)
        ours = _Texture(handle, index, tex.width, tex.height)
        self.textures[index] = ours
        return ours

    def _record_uploads(
        self, cmd: Any, uploads: list[tuple[_Texture, np.ndarray, int, int, bool]]
    ) -> None:
        res = self.ctx.resources
        before, after, copies = [], [], []
        for tex, texels, x, y, fresh in uploads:
            image = res.image(tex.image)
            h, w = texels.shape[:2]
            src, offset = self._staging(texels)
            # A new image has no contents to keep; an update keeps the rest of the texture
            # and waits for earlier frames' sampling of it (write after read).
            src_stage, old = ("NONE", "UNDEFINED") if fresh else (
                "FRAGMENT_SHADER", "SHADER_READ_ONLY_OPTIMAL")
            before.append(ImageBarrier(image.vk, image.aspect, src_stage, "NONE", "COPY",
                                       "TRANSFER_WRITE", old, "TRANSFER_DST_OPTIMAL"))
            after.append(ImageBarrier(image.vk, image.aspect, "COPY", "TRANSFER_WRITE",
                                      "FRAGMENT_SHADER", "SHADER_SAMPLED_READ",
                                      "TRANSFER_DST_OPTIMAL", "SHADER_READ_ONLY_OPTIMAL"))
            region = vk.ffi.new("VkBufferImageCopy*")
            region.bufferOffset = offset
            region.imageSubresource.aspectMask = image.aspect
            region.imageSubresource.layerCount = 1
            region.imageOffset.x, region.imageOffset.y = x, y
            region.imageExtent.width, region.imageExtent.height = w, h
            region.imageExtent.depth = 1
            copies.append((src, image.vk, region))
        BarrierBatch(images=before).record(cmd)
        for src, image_vk, region in copies:
            vk.lib.vkCmdCopyBufferToImage(cmd, src, image_vk,
                                          vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, region)
        BarrierBatch(images=after).record(cmd)

    def _staging(self, texels: np.ndarray) -> tuple[Any, int]:
        """Host-visible bytes holding ``texels`` until this frame has run: the context's
        staging ring (the frame's submit tags what was taken from it), or for a texture
        too large for it a buffer of its own, destroyed once the next frame is recorded
        (then this one has been submitted)."""
        ring = self.ctx.staging
        if texels.nbytes <= ring.capacity // 2:
            piece = ring.allocate(texels.nbytes, 16)
            piece.array.reshape(texels.shape)[...] = texels
            return piece.buffer, piece.offset
        res = self.ctx.resources
        handle = res.create_buffer("imgui.staging", texels.nbytes,
                                   vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "upload")
        self._temporary.append(handle)
        buf = res.buffer(handle)
        assert buf.mapped is not None
        buf.mapped[:texels.nbytes].reshape(texels.shape)[...] = texels
        return buf.vk, 0

    def _retire(self, tex: _Texture) -> None:
        # Frames still in flight may sample it: its bindless entry and image go once the
        # GPU has finished everything submitted so far.
        self._retired.append((self.ctx.timeline.value, tex))

    def _collect_retired(self, *, now: bool = False) -> None:
        if not self._retired:
            return
        done = self.ctx.timeline.completed()
        keep = []
        for value, tex in self._retired:
            if now or value <= done:
                self._release(tex)
            else:
                keep.append((value, tex))
        self._retired = keep

    def _release(self, tex: _Texture) -> None:
        self.ctx.descriptors.release_texture(tex.index)
        self.ctx.resources.destroy(tex.image)

    def shutdown(self) -> None:
        """Release everything now (waits for the device)."""
        self.ctx.wait_idle()
        for tex in self.textures.values():
            self._release(tex)
        self.textures.clear()
        self._collect_retired(now=True)
        for handle in self._temporary:
            self.ctx.resources.destroy(handle)
        self._temporary.clear()
        for stream in self._streams.values():
            stream.destroy(after=0)
        self._streams.clear()


def _texels(imgui: Any, tex: Any, x: int, y: int, w: int, h: int) -> np.ndarray:
    """The (h, w, 4) RGBA8 texels of a rectangle of an ImTextureData (a view of ImGui's
    pixels when they are RGBA32; Alpha8 becomes white with that alpha)."""
    pixels = tex.get_pixels_array()
    if tex.format == imgui.ImTextureFormat.rgba32:
        return pixels.reshape(tex.height, tex.width, 4)[y:y + h, x:x + w]
    out = np.full((h, w, 4), 255, np.uint8)
    out[..., 3] = pixels.reshape(tex.height, tex.width)[y:y + h, x:x + w]
    return out


_BACKENDS: weakref.WeakKeyDictionary[Any, ImGuiBackend] = weakref.WeakKeyDictionary()


def backend(ctx: Any) -> ImGuiBackend:
    """The ImGui backend of a Vulkan context, created on first use."""
    b = _BACKENDS.get(ctx)
    if b is None:
        b = _BACKENDS[ctx] = ImGuiBackend(ctx)
    return b


def shutdown(ctx: Any) -> None:
    """Release the context's ImGui textures and buffers (call before ``ctx.destroy()``).
    The current ImGui context, if any, is told its textures are gone, so it can go on and
    would ask for them again."""
    b = _BACKENDS.pop(ctx, None)
    if b is None:
        return
    imgui = _imgui()
    if imgui is not None and imgui.get_current_context() is not None:
        for tex in imgui.get_platform_io().textures:
            if tex.tex_id in b.textures:
                tex.set_tex_id(0)
                tex.set_status(imgui.ImTextureStatus.destroyed)
    b.shutdown()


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
            color_attachment("target", ImageDesc(params.format), load="dont_care"),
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

    def _draw(self, imgui: Any, dd: Any, rec: PassRecording, stream: _Stream,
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
