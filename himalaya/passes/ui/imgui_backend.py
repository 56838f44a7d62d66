"""The GPU side of Dear ImGui on one Vulkan context: the textures ImGui asks for (the 1.92
texture protocol) and the host-visible vertex/index streams the overlay pass draws from.

It outlives graph rebuilds: the viewer recompiles the graph (new pass instances) when it
switches pipelines, and ImGui sends a texture's ``WantCreate`` only once. ImTextureID is
an index into the bindless texture table (set 1), so ``imgui.image()`` can show any
texture registered with ``ctx.descriptors.register_texture``. One ImGui context per
Vulkan context at a time: textures the draw data no longer lists are destroyed.
"""

from __future__ import annotations

import sys
import weakref
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.barriers import BarrierBatch, ImageBarrier
from himalaya.rhi.desc import ImageDesc as GpuImageDesc
from himalaya.rhi.handles import BufferHandle, ImageHandle
from himalaya.rhi.resources import Buffer

_MIN_STREAM_BYTES = 64 * 1024
_MAX_STREAMS = 8  # (command buffer, pass) streams kept; a viewer uses two
_TEXTURE_SAMPLER = "linear_clamp"  # ImGui needs bilinear filtering (baked AA lines)


def imported_imgui() -> Any | None:
    """The imgui module if the application has imported it; otherwise no ImGui context can
    exist, and a headless run does not pay for importing imgui-bundle (~0.2 s)."""
    bundle = sys.modules.get("imgui_bundle")
    return None if bundle is None else bundle.imgui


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


@dataclass
class _Texture:
    image: ImageHandle
    index: int  # bindless index, which is the ImTextureID
    width: int
    height: int


class UserTexture:
    """An RGBA8 texture the application fills (a denoised frame), drawn by ImGui through
    its bindless index. ``set`` keeps the pixels; their upload is recorded into the next
    overlay frame, before its draws, so neither the caller nor the render loop waits for
    the GPU. Draw it only once ``set`` has been called."""

    def __init__(self, owner: ImGuiBackend, texture: _Texture) -> None:
        self._owner = owner
        self._texture = texture
        self.pending: np.ndarray | None = None
        self.uploaded = False  # an upload has been recorded

    @property
    def index(self) -> int:
        return self._texture.index

    @property
    def size(self) -> tuple[int, int]:
        return self._texture.width, self._texture.height

    @property
    def drawable(self) -> bool:
        return self.uploaded or self.pending is not None

    def set(self, pixels: np.ndarray) -> None:
        """New (h, w, 4) uint8 contents, shown from the next overlay frame on."""
        w, h = self.size
        if pixels.shape != (h, w, 4) or pixels.dtype != np.uint8:
            raise ValueError(f"a {w}x{h} user texture takes ({h}, {w}, 4) uint8 pixels, "
                             f"not {pixels.shape} {pixels.dtype}")
        self.pending = np.ascontiguousarray(pixels)

    def release(self) -> None:
        """Give it up; frames in flight may still sample it, so it goes once they are done."""
        self._owner._release_user(self)


class Stream:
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
        self._streams: OrderedDict[tuple[int, str], Stream] = OrderedDict()
        self._instances: dict[str, int] = {}  # pass name -> instance serial now recording
        # textures ImGui gave up, released once the GPU passes the timeline value
        self._retired: list[tuple[int, _Texture]] = []
        self._temporary: list[BufferHandle] = []  # staging too large for the ring
        self._user: list[UserTexture] = []

    @property
    def stream_count(self) -> int:
        return len(self._streams)

    def stream(self, cmd: Any, owner: str, instance: int) -> Stream:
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
            stream = self._streams[key] = Stream(self.ctx)
            if len(self._streams) > _MAX_STREAMS:  # e.g. overlay passes of other names
                _, old = self._streams.popitem(last=False)
                old.destroy(after=self.ctx.timeline.value)
        self._streams.move_to_end(key)
        return stream

    # -- textures the application fills ----------------------------------------------

    def user_texture(self, name: str, width: int, height: int) -> UserTexture:
        texture = UserTexture(self, self._new_texture(f"imgui.user.{name}", width, height))
        self._user.append(texture)
        return texture

    def _release_user(self, texture: UserTexture) -> None:
        if texture in self._user:
            self._user.remove(texture)
            self._retire(texture._texture)
        self._collect_retired()

    def _user_uploads(self) -> list[tuple[_Texture, np.ndarray, int, int, str]]:
        uploads = []
        for t in self._user:
            if t.pending is not None:
                # the whole image, so whatever layout an earlier upload left does not
                # matter (nor whether that frame was ever submitted)
                uploads.append((t._texture, t.pending, 0, 0, "replace"))
                t.pending, t.uploaded = None, True
        return uploads

    # -- textures (ImGui 1.92 protocol) ------------------------------------------------

    def update_textures(self, imgui: Any, cmd: Any, textures: Any) -> None:
        """Answer every request in ``draw_data.textures``: create, update (the update
        rectangle) or destroy; and upload the user textures given new pixels. Uploads are
        recorded into ``cmd``, before the rendering scope; the executor submits the frame
        right after recording this pass."""
        self._collect_retired()
        for handle in self._temporary:  # staging of the frame before, submitted by now
            self.ctx.resources.destroy(handle, after=self.ctx.timeline.value)
        self._temporary.clear()
        uploads = self._user_uploads()
        if textures is None:  # the application handles ImGui's textures itself
            if uploads:
                self._record_uploads(cmd, uploads)
            return
        status = imgui.ImTextureStatus
        listed: set[int] = set()
        for tex in textures:
            state = tex.status
            ours = self.textures.get(tex.tex_id)
            if state == status.want_create or (state == status.want_updates and ours is None):
                # (an update of a texture we never made, e.g. after shutdown: made anew)
                ours = self._create(tex)
                uploads.append((ours, _texels(imgui, tex, 0, 0, tex.width, tex.height), 0, 0,
                                "new"))
                tex.set_tex_id(ours.index)
                tex.set_status(status.ok)
            elif state == status.want_updates and ours is not None:
                r = tex.update_rect
                if r.w > 0 and r.h > 0:
                    uploads.append((ours, _texels(imgui, tex, r.x, r.y, r.w, r.h), r.x, r.y,
                                    "update"))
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
        ours = self._new_texture(f"imgui.texture{tex.unique_id}", tex.width, tex.height)
        self.textures[ours.index] = ours
        return ours

    def _new_texture(self, name: str, width: int, height: int) -> _Texture:
        handle = self.ctx.resources.create_image(name, GpuImageDesc("rgba8", width, height))
        # sampled only after its first upload, whose barrier leaves it in this layout
        index = self.ctx.descriptors.register_texture(handle, _TEXTURE_SAMPLER)
        return _Texture(handle, index, width, height)

    def _record_uploads(
        self, cmd: Any, uploads: list[tuple[_Texture, np.ndarray, int, int, str]]
    ) -> None:
        res = self.ctx.resources
        before, after, copies = [], [], []
        for tex, texels, x, y, mode in uploads:
            image = res.image(tex.image)
            h, w = texels.shape[:2]
            src, offset = self._staging(texels)
            # A new image has no contents to keep and nobody sampled it. An update keeps
            # the rest of the texture, a replacement rewrites all of it; both wait for
            # earlier frames' sampling of it (write after read).
            src_stage, old = {"new": ("NONE", "UNDEFINED"),
                              "update": ("FRAGMENT_SHADER", "SHADER_READ_ONLY_OPTIMAL"),
                              "replace": ("FRAGMENT_SHADER", "UNDEFINED")}[mode]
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
        for user in self._user:
            self._release(user._texture)
        self._user.clear()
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
    imgui = imported_imgui()
    if imgui is not None and imgui.get_current_context() is not None:
        for tex in imgui.get_platform_io().textures:
            if tex.tex_id in b.textures:
                tex.set_tex_id(0)
                tex.set_status(imgui.ImTextureStatus.destroyed)
    b.shutdown()


