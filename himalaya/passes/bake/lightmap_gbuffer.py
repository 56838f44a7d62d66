"""The texel G-buffer of the lightmap pages: per covered texel, the world-space surface
point the bake integrates at, with its shading and geometric normals, tangent frame and
albedo (base colour filtered over the texel's footprint). Empty texels are zero; a
texel's position.w is 1 where its triangle holds the centre, 0.5 where it only touches."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import Slot, storage_read, storage_write
from himalaya.passes.bake.pages import (
    PUSH,
    LightmapDraws,
    defines,
    page_image,
    page_size,
    pages,
)


@register_pass("lightmap_gbuffer")
class LightmapGBuffer(Pass):
    kind = "compute"
    requires = ("lightmap_uvs",)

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

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("bake/lightmap_gbuffer.comp",
                                      defines=defines(setup.settings),
                                      push_constant_size=PUSH.size)
        self.draws = LightmapDraws(setup.scene)
        self.size = page_size(setup.settings)
        self.pages = pages(setup.settings)

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.push_constants(self.pipeline, self.draws.push(self.size, 0))
        groups = -(-self.size // 8)
        rec.dispatch(groups, groups, self.pages)
