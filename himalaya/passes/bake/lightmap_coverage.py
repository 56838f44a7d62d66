"""Which lightmap texels each lightmapped triangle covers, conservatively.

Every texel whose square a triangle touches in page space gets a coverage key (r32ui):
the triangle that holds the texel's centre wins, else the nearest one. Thin charts that
miss every texel centre still get texels, so the bake leaves no holes in them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import Slot, storage_write
from himalaya.passes.bake.pages import (
    PUSH,
    LightmapDraws,
    defines,
    page_image,
    page_size,
    pages,
)

GROUPS_X = 65535  # one workgroup per triangle, folded into y past the dispatch limit


@register_pass("lightmap_coverage")
class LightmapCoverage(Pass):
    kind = "compute"
    requires = ("lightmap_uvs",)

    class Params(PassParams):
        """No knobs: page size and count come from the scene's lightmap layout."""

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [storage_write("coverage", page_image("r32ui", settings))]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("bake/lightmap_coverage.comp",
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
        if not self.draws.triangles:
            return
        rec.compute_barrier()  # the atomics read the cleared texels
        rec.push_constants(self.pipeline, self.draws.push(self.size, 1))
        t = self.draws.triangles
        rec.dispatch(min(t, GROUPS_X), -(-t // GROUPS_X), 1)
