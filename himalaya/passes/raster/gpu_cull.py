"""GPU frustum culling: visible draws become indirect commands, per pipeline bucket."""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import BufferDesc, Slot, Usage, buffer_read, buffer_write
from himalaya.passes.raster.common import scene_draws, view_stride_bytes
from himalaya.scene.gpu.build import BUCKETS


class _Cull(Pass):
    kind = "compute"
    view_base = 0  # 0: the camera; 1: the first shadow cascade

    @classmethod
    def views(cls, settings: Mapping[str, Any]) -> int:
        return 1

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        size = cls.views(settings) * view_stride_bytes(scene_draws(settings))
        return [buffer_write("commands", BufferDesc(size=size))]

    defines: dict[str, str] = {}

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("raster/gpu_cull.comp", push_constant_size=16 + 4 * 9,
                                      defines=self.defines or None)
        self.draws = setup.scene.draw_count if setup.scene is not None else 0
        self.bucket_first = (
            [int(x) for x in setup.scene.arrays.bucket_first] if setup.scene is not None
            else [0] * len(BUCKETS))
        self.stride = view_stride_bytes(scene_draws(setup.settings)) // 4

    def record(self, rec: PassRecording) -> None:
        views = self.views(self.settings)
        rec.bind(self.pipeline)
        head = (self.draws, self.view_base, self.stride)
        rec.push_constants(self.pipeline, struct.pack("<4I9I", *head, 1, *self.bucket_first))
        rec.dispatch(1, 1, views)
        rec.compute_barrier()  # the counts are zero before any draw is appended
        if self.draws:
            rec.push_constants(self.pipeline, struct.pack("<4I9I", *head, 0, *self.bucket_first))
            rec.dispatch(-(-self.draws // 64), 1, views)


@register_pass("gpu_cull")
class CameraCull(_Cull):
    """Culls against the camera's frustum."""


@register_pass("shadow_cull")
class ShadowCull(_Cull):
    """Culls against each shadow cascade's light-space box (settings.shadow_cascades)."""

    requires = ("directional_light",)
    view_base = 1
    defines = {"SHADOW_VIEWS": "1"}

    @classmethod
    def views(cls, settings: Mapping[str, Any]) -> int:
        return int(settings.get("shadow_cascades", 4))

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        # the cascades csm_shadow fits this frame (written on the host: no ordering)
        return [*super().declare(params, settings), buffer_read("cascades", Usage.UNIFORM)]
