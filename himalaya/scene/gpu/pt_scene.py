"""What the path tracer needs beyond the GPU scene, bound at set 0: the acceleration
structures (binding 6) and geometry info (5), the environment's sampling table (7) and
the emissive-triangle table (8). Built once per scene and environment."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.commands import upload_buffer, upload_image
from himalaya.rhi.context import Context
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.frame_bindings import FrameBindings
from himalaya.rhi.handles import BufferHandle, ImageHandle
from himalaya.scene.gpu.accel import SceneAccel
from himalaya.scene.light_sampling import emitter_table, environment_table

STORAGE = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT


class PtScene:
    def __init__(self, ctx: Context, gpu_scene: object, equirect: np.ndarray | None,
                 static_only: bool = False) -> None:
        """``static_only``: rays see no instance marked dynamic, nor its emission (a
        bake's scene: what moves leaves no shadow or light in it)."""
        self.ctx = ctx
        self.static_only = static_only
        self.accel = SceneAccel.build(ctx, gpu_scene,  # type: ignore[arg-type]
                                      static_only=static_only)
        self._buffers: list[BufferHandle] = []
        self.environment = EnvironmentSampling(ctx, equirect)
        scene = gpu_scene.scene  # type: ignore[attr-defined]
        if static_only:
            scene = replace(scene, instances=[i for i in scene.instances if not i.dynamic])
        emit = emitter_table(scene)
        self.emitter_count = emit.count
        # data[] starts after the four header words: the CDF, then the triangles
        header = np.array([emit.count, 0, 0, emit.count + 1], np.uint32)
        header[1] = np.float32(emit.total_power).view(np.uint32)
        tris = np.concatenate([emit.vertices, emit.radiance[:, None, :]], axis=1)
        tris4 = np.concatenate([tris, np.zeros((emit.count, 4, 1), np.float32)], axis=2)
        payload = np.concatenate([emit.cdf, tris4.reshape(-1)]).astype(np.float32)
        emitters = self._upload("pt.emitters", np.concatenate([header.view(np.uint8),
                                                               payload.view(np.uint8)]))
        bindings = FrameBindings.of(ctx)
        bindings.bind("geometry_info", self.accel.geometry_info)
        bindings.bind_tlas(self.accel.tlas)
        bindings.bind("emitters", emitters)

    def _upload(self, name: str, data: np.ndarray) -> BufferHandle:
        h = _upload(self.ctx, name, data)
        self._buffers.append(h)
        return h

    def destroy(self) -> None:
        self.accel.destroy()
        for h in self._buffers:
            self.ctx.resources.destroy(h)
        self._buffers.clear()
        self.environment.destroy()


class EnvironmentSampling:
    """The environment as the path tracer's importance sampler reads it: the equirect
    texture (bindless, nearest) and the table (binding 7: header w, h, pdf scale and the
    texture's index, then the marginal and conditional CDFs of light_sampling). Bound at
    construction; any integrator that samples the environment (the reference view, the
    bake) shares this packing."""

    def __init__(self, ctx: Context, equirect: np.ndarray | None) -> None:
        self.ctx = ctx
        self.image: ImageHandle | None = None
        self.index = 0
        self.table = _upload(ctx, "pt.environment", self._pack(equirect))
        FrameBindings.of(ctx).bind("env_table", self.table)

    def _pack(self, equirect: np.ndarray | None) -> np.ndarray:
        if equirect is None:
            return np.zeros(4, np.uint32).view(np.uint8)
        rgba = np.zeros((*equirect.shape[:2], 4), np.float32)
        rgba[..., :3] = np.nan_to_num(equirect[..., :3], nan=0.0, posinf=0.0).clip(min=0.0)
        h, w = rgba.shape[:2]
        self.image = self.ctx.resources.create_image("pt.environment", ImageDesc("rgba32f", w, h))
        upload_image(self.ctx, self.image, rgba, "SHADER_READ_ONLY_OPTIMAL")
        self.index = self.ctx.descriptors.register_texture(self.image, "nearest_clamp")
        table = environment_table(rgba)
        header = np.array([w, h, 0, self.index], np.uint32)
        header[2] = np.float32(table.pdf_scale).view(np.uint32)
        cdf = np.concatenate([table.marginal_cdf, table.conditional_cdf.reshape(-1)])
        return np.concatenate([header.view(np.uint8), cdf.astype(np.float32).view(np.uint8)])

    def destroy(self) -> None:
        self.ctx.resources.destroy(self.table)
        if self.image is not None:
            self.ctx.descriptors.release_texture(self.index)
            self.ctx.resources.destroy(self.image)
            self.image = None


def _upload(ctx: Context, name: str, data: np.ndarray) -> BufferHandle:
    raw = np.ascontiguousarray(data).view(np.uint8).reshape(-1)
    if raw.size < 16:  # a storage buffer binding of zero bytes is not allowed
        raw = np.concatenate([raw, np.zeros(16 - raw.size, np.uint8)])
    h = ctx.resources.create_buffer(name, raw.size, STORAGE, "device")
    upload_buffer(ctx, h, raw)
    return h
