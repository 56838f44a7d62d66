"""Forward+ light culling: per 16x16 tile, the point and spot lights that reach it."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import BufferDesc, Slot, buffer_write, sampled
from himalaya.passes.raster.common import msaa

TILE = 16
MAX_TILE_LIGHTS = 63  # shaders/raster/light_cull.comp; more lights in one tile are dropped


@register_pass("light_cull")
class LightCull(Pass):
    """Reads the multisampled depth (every sample bounds the tile) and writes ``grid``:
    per tile a count and up to 63 light indices. The forward pass loops over its tile's
    lights instead of all of them."""

    kind = "compute"
    requires = ("punctual_lights",)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        grid = BufferDesc(bytes_per_tile=4 * (MAX_TILE_LIGHTS + 1), tile=TILE)
        return [sampled("depth", sampler="nearest_clamp"), buffer_write("grid", grid)]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("raster/light_cull.comp",
                                      defines={"SAMPLES": str(msaa(setup.settings))})

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("depth", local=(TILE, TILE))
