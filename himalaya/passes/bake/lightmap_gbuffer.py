"""The texel G-buffer of the lightmap pages: per covered texel, the world-space surface
point the bake integrates at, with its shading and geometric normals, tangent frame and
albedo (base colour filtered over the texel's footprint). Empty texels are zero; a
texel's position.w is 1 where its triangle holds the centre, 0.5 where it only touches."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import PassParams
from himalaya.graph.recording import PassRecording
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import Slot, storage_read, storage_write
from himalaya.passes.bake.pages import PageComputePass, page_image


@register_pass("lightmap_gbuffer")
class LightmapGBuffer(PageComputePass):
    shader = "bake/lightmap_gbuffer.comp"

    class Params(PassParams):
        """No knobs: what a texel holds follows from its coverage and the scene."""

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            storage_read("coverage", formats=("r32ui",)),
            storage_write("position", page_image("rgba32f", settings)),
            storage_write("normal", page_image("rgba16f", settings)),
            storage_write("geometric_normal", page_image("rgba16f", settings)),
            storage_write("tangent", page_image("rgba16f", settings)),
            storage_write("albedo", page_image("rgba16f", settings)),
        ]

    def record(self, rec: PassRecording) -> None:
        self.dispatch_pages(rec)
