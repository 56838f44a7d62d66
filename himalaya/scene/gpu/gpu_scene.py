"""The scene on the device: merged vertex/index buffers and the set-0 scene buffers.

Static: built once per scene; per-frame host work never depends on the object count.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.commands import upload_buffer
from himalaya.rhi.context import Context
from himalaya.rhi.frame_bindings import FrameBindings
from himalaya.rhi.handles import BufferHandle
from himalaya.scene.gpu.build import BUCKETS, SceneArrays, build_arrays
from himalaya.scene.gpu.layout import TEXTURE_SLOT_INDEX
from himalaya.scene.gpu.lightmap_draws import draw_lightmap_table, lightmap_draw_table
from himalaya.scene.gpu.probe_table import probe_table
from himalaya.scene.scene_data import SceneData

log = logging.getLogger("himalaya.scene")

# set 0 bindings of the scene buffers (shaders/common/scene.glsl)

# (scene, texture index, slot) -> bindless index; provided by himalaya.scene.gpu.textures
TextureBinder = Callable[[Context, SceneData, list[dict[str, int]]], dict[tuple[int, str], int]]


@dataclass(frozen=True)
class SceneStats:
    instances: int
    draws: int
    triangles: int
    materials: int
    textures: int
    lights: int
    geometry_bytes: int


class GpuScene:
    def __init__(self, ctx: Context, scene: SceneData, bind_textures: TextureBinder) -> None:
        self.ctx = ctx
        self.scene = scene
        arrays = self.arrays = build_arrays(scene)
        self._owned: list[BufferHandle] = []
        storage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
        geometry = storage
        if ctx.caps.ray_tracing:
            from himalaya.scene.gpu.accel import GEOMETRY_USAGE

            geometry |= GEOMETRY_USAGE  # acceleration-structure build inputs
        self.vertex_buffer = self._upload(
            "scene.vertices", arrays.vertices, vk.VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | geometry)
        self.index_buffer = self._upload(
            "scene.indices", arrays.indices, vk.VK_BUFFER_USAGE_INDEX_BUFFER_BIT | geometry)
        texture_indices = bind_textures(ctx, scene, arrays.material_textures)
        self._apply_textures(arrays, texture_indices)
        self.texture_count = len({i for i in texture_indices.values()})
        # static scene: bounds are needed every frame (shadow fitting), computed once
        self.bounds = scene.bounds()
        self.buffers = {
            "lights": self._upload("scene.lights", arrays.lights, storage),
            "materials": self._upload("scene.materials", arrays.materials, storage),
            "instances": self._upload("scene.instances", arrays.instances, storage),
            "draws": self._upload("scene.draws", arrays.draws, storage),
        }
        bindings = FrameBindings.of(ctx)
        for name, handle in self.buffers.items():
            bindings.bind(name, handle)
        # the lightmap passes reach this table by its device address
        self.lightmap_draws: np.ndarray | None = None
        self.lightmap_buffer: BufferHandle | None = None
        # and the raster path its per-draw rows (the baked light)
        self.draw_lightmap_buffer: BufferHandle | None = None
        if scene.lightmap is not None:
            self.lightmap_draws = lightmap_draw_table(arrays.draws, scene.lightmap)
            self.lightmap_buffer = self._upload(
                "scene.lightmap_draws", self.lightmap_draws, storage)
            self.draw_lightmap_buffer = self._upload(
                "scene.draw_lightmaps", draw_lightmap_table(arrays.draws, scene.lightmap),
                storage)
        # so are the reflection probes (the probe pass of the bake)
        self.probe_buffer: BufferHandle | None = None
        self.probe_count = len(scene.probes)
        if scene.probes:
            self.probe_buffer = self._upload("scene.probes", probe_table(scene.probes),
                                             storage)

    def _upload(self, name: str, data: np.ndarray, usage: int) -> BufferHandle:
        raw = np.ascontiguousarray(data).view(np.uint8).reshape(-1)
        if raw.size == 0:
            raw = np.zeros(16, np.uint8)  # an empty array still needs a valid buffer
        handle = self.ctx.resources.create_buffer(name, raw.size, usage, "device")
        upload_buffer(self.ctx, handle, raw)
        self._owned.append(handle)
        return handle

    @staticmethod
    def _apply_textures(arrays: SceneArrays, indices: dict[tuple[int, str], int]) -> None:
        for m, slots in enumerate(arrays.material_textures):
            for slot, tex in slots.items():
                bindless = indices.get((tex, slot))
                if bindless is not None:
                    arrays.materials[m]["tex"][TEXTURE_SLOT_INDEX[slot]] = bindless

    @property
    def draw_count(self) -> int:
        return len(self.arrays.draws)

    @property
    def bucket_ranges(self) -> list[tuple[int, int]]:
        """(first draw, draw count) of every bucket, in BUCKETS order."""
        return [(int(f), int(c)) for f, c in
                zip(self.arrays.bucket_first, self.arrays.bucket_count, strict=True)]

    def sun_index(self) -> int | None:
        for i, light in enumerate(self.scene.lights):
            if light.type == "directional":
                return i
        return None

    def stats(self) -> SceneStats:
        a = self.arrays
        geometry = a.vertices.nbytes + a.indices.nbytes
        drawn = int(a.draws["index_count"].sum()) // 3 if len(a.draws) else 0
        return SceneStats(len(a.instances), len(a.draws), drawn, len(a.materials) - 1,
                          self.texture_count, len(a.lights), geometry)

    def bind_geometry(self, cmd: object) -> None:
        res = self.ctx.resources
        buffers = vk.ffi.new("VkBuffer[1]", [res.buffer(self.vertex_buffer).vk])
        offsets = vk.ffi.new("VkDeviceSize[1]", [0])
        vk.lib.vkCmdBindVertexBuffers(cmd, 0, 1, buffers, offsets)
        vk.lib.vkCmdBindIndexBuffer(cmd, res.buffer(self.index_buffer).vk, 0,
                                    vk.VK_INDEX_TYPE_UINT32)

    def destroy(self) -> None:
        for h in self._owned:
            self.ctx.resources.destroy(h)
        self._owned.clear()


__all__ = ["BUCKETS", "GpuScene", "SceneStats"]
