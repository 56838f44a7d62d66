"""The GPU side of an IBL bake: every dispatch and barrier, recorded into one command buffer.

Order and synchronization (all compute; images stay in GENERAL while written):
1. every target UNDEFINED -> GENERAL;
2. equirect -> environment mip 0 and prefiltered mip 0; the BRDF LUT (independent);
3. environment mip m from mip m - 1, with a write -> read barrier on mip m - 1 each time;
4. the environment GENERAL -> SHADER_READ_ONLY_OPTIMAL (its final layout);
5. irradiance from one environment mip, prefiltered mips 1.. from the whole chain;
6. irradiance, prefiltered and LUT GENERAL -> SHADER_READ_ONLY_OPTIMAL.
Descriptor sets are ordinary bound sets (not push descriptors) so that synchronization
validation follows every access and can prove these barriers.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from himalaya.rhi import vk
from himalaya.rhi.barriers import BarrierBatch, ImageBarrier
from himalaya.rhi.handles import ImageHandle
from himalaya.rhi.pass_descriptors import PassDescriptorSet
from himalaya.rhi.pipelines import Pipeline
from himalaya.rhi.resources import Image
from himalaya.scene.ibl.params import BakeParams

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

_GROUP = 8
_ARRAY = vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY
# Consumers of the finished images are unknown (raster, compute, ray tracing, copies).
_ANY_READER = ("ALL_COMMANDS", "SHADER_SAMPLED_READ")

# shader -> (set-2 slot kinds, push-constant bytes)
SHADERS: dict[str, tuple[tuple[str, ...], int]] = {
    "ibl/equirect_to_cube.comp": (("sampled", "storage_image", "storage_image"), 8),
    "ibl/downsample.comp": (("storage_image", "storage_image"), 4),
    "ibl/irradiance.comp": (("sampled", "storage_image"), 8),
    "ibl/prefilter.comp": (("sampled", "storage_image"), 20),
    "ibl/brdf_lut.comp": (("storage_image",), 8),
}


@dataclass
class _Dispatch:
    pipeline: Pipeline
    descriptors: PassDescriptorSet
    push: bytes
    groups: tuple[int, int, int]
    before: BarrierBatch | None = None

    def record(self, cmd: Any) -> None:
        if self.before is not None:
            self.before.record(cmd)
        p = self.pipeline
        p.bind(cmd)
        self.descriptors.push(cmd, p.bind_point, p.layout)
        data = vk.ffi.from_buffer(self.push)
        vk.lib.vkCmdPushConstants(cmd, p.layout, vk.VK_SHADER_STAGE_ALL, 0, len(self.push), data)
        vk.lib.vkCmdDispatch(cmd, *self.groups)


def _groups(size: int, depth: int) -> tuple[int, int, int]:
    n = -(-size // _GROUP)
    return (n, n, depth)


def _barrier(
    image: Image,
    src: tuple[str, str],
    dst: tuple[str, str],
    old: str,
    new: str,
    *,
    mip: int | None = None,
) -> ImageBarrier:
    extra = {} if mip is None else {"base_mip": mip, "mip_count": 1}
    return ImageBarrier(image.vk, image.aspect, *src, *dst, old, new, **extra)


def _array_view(image: Image, mip: int) -> Any:
    return image.subview(base_mip=mip, mip_count=1, base_layer=0, layer_count=6, view_type=_ARRAY)


class BakeRecording:
    """Pipelines, descriptor sets and barriers of one bake, built before recording."""

    def __init__(
        self,
        ctx: Context,
        params: BakeParams,
        equirect: ImageHandle,
        targets: dict[str, ImageHandle],
        subsamples: int,
    ) -> None:
        self.ctx = ctx
        self._sets: list[PassDescriptorSet] = []
        res = ctx.resources
        src = res.image(equirect)
        env, irr = res.image(targets["environment"]), res.image(targets["irradiance"])
        pref, lut = res.image(targets["prefiltered"]), res.image(targets["brdf_lut"])
        n = params.cube_size
        write = ("COMPUTE_SHADER", "SHADER_STORAGE_WRITE")
        read = ("COMPUTE_SHADER", "SHADER_STORAGE_READ")
        try:
            start = BarrierBatch(images=[
                _barrier(img, ("NONE", "NONE"),
                         ("COMPUTE_SHADER", ("SHADER_STORAGE_READ", "SHADER_STORAGE_WRITE")),
                         "UNDEFINED", "GENERAL")
                for img in (env, irr, pref, lut)
            ])
            self.dispatches = [
                self._dispatch(
                    "ibl/equirect_to_cube.comp",
                    [(src, {"sampler": "nearest_clamp"}), (env, {"view": _array_view(env, 0)}),
                     (pref, {"view": _array_view(pref, 0)})],
                    struct.pack("<2I", n, subsamples), _groups(n, 6), before=start,
                ),
                self._dispatch(
                    "ibl/brdf_lut.comp", [(lut, {})],
                    struct.pack("<2I", params.lut_size, params.lut_samples),
                    _groups(params.lut_size, 1),
                ),
            ]
            for mip in range(1, params.environment_mips):
                size = n >> mip
                self.dispatches.append(self._dispatch(
                    "ibl/downsample.comp",
                    [(env, {"view": _array_view(env, mip - 1)}),
                     (env, {"view": _array_view(env, mip)})],
                    struct.pack("<I", size), _groups(size, 6),
                    before=BarrierBatch(images=[
                        _barrier(env, write, read, "GENERAL", "GENERAL", mip=mip - 1)
                    ]),
                ))
            env_ready = BarrierBatch(images=[
                _barrier(env, write, _ANY_READER, "GENERAL", "SHADER_READ_ONLY_OPTIMAL")
            ])
            source_mip = params.irradiance_source_mip
            self.dispatches.append(self._dispatch(
                "ibl/irradiance.comp",
                [(env, {"view": _array_view(env, source_mip), "sampler": "nearest_clamp"}),
                 (irr, {"view": _array_view(irr, 0)})],
                struct.pack("<2I", params.irradiance_size, n >> source_mip),
                _groups(params.irradiance_size, 6), before=env_ready,
            ))
            for mip in range(1, params.specular_mips):
                size = n >> mip
                self.dispatches.append(self._dispatch(
                    "ibl/prefilter.comp",
                    [(env, {"sampler": "linear_clamp"}), (pref, {"view": _array_view(pref, mip)})],
                    struct.pack("<2I3f", size, params.samples, params.roughness(mip), float(n),
                                float(params.environment_mips - 1)),
                    _groups(size, 6),
                ))
            self.finish = BarrierBatch(images=[
                _barrier(img, write, _ANY_READER, "GENERAL", "SHADER_READ_ONLY_OPTIMAL")
                for img in (irr, pref, lut)
            ])
        except Exception:
            self.destroy()
            raise

    def _dispatch(
        self,
        shader: str,
        bindings: list[tuple[Image, dict[str, Any]]],
        push: bytes,
        groups: tuple[int, int, int],
        *,
        before: BarrierBatch | None = None,
    ) -> _Dispatch:
        kinds, push_size = SHADERS[shader]
        assert len(push) == push_size, shader
        pipeline = self.ctx.pipelines.compute(
            shader, push_kinds=kinds, push_constant_size=push_size, bound_set=True
        )
        descriptors = PassDescriptorSet(self.ctx, kinds)
        self._sets.append(descriptors)
        for i, (image, options) in enumerate(bindings):
            descriptors.update(i, image, **options)
        return _Dispatch(pipeline, descriptors, push, groups, before)

    def record(self, cmd: Any) -> None:
        debug = self.ctx.debug
        debug.begin_label(cmd, "ibl.bake", (0.9, 0.7, 0.3, 1.0))
        for dispatch in self.dispatches:
            dispatch.record(cmd)
        self.finish.record(cmd)
        debug.end_label(cmd)

    def destroy(self) -> None:
        """Free the descriptor sets; only once the command buffer has completed."""
        for descriptors in self._sets:
            descriptors.destroy()
        self._sets.clear()
