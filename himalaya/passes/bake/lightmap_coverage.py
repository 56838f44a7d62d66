"""Which lightmap texels each lightmapped triangle covers, conservatively.

Every texel whose square a triangle touches in page space gets a coverage key (r32ui):
the triangle that holds the texel's centre wins, else the nearest one. Thin charts that
miss every texel centre still get texels, so the bake leaves no holes in them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import PassParams
from himalaya.graph.recording import PassRecording
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import Slot, storage_write
from himalaya.passes.bake.pages import PageComputePass, page_image

GROUPS_X = 65535  # one workgroup per triangle, folded into y past the dispatch limit


@register_pass("lightmap_coverage")
class LightmapCoverage(PageComputePass):
    shader = "bake/lightmap_coverage.comp"

    class Params(PassParams):
        """No knobs: page size and count come from the scene's lightmap layout."""

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [storage_write("coverage", page_image("r32ui", settings))]

    def record(self, rec: PassRecording) -> None:
        self.dispatch_pages(rec, mode=0)  # clear
        if not self.draws.triangles:
            return
        rec.compute_barrier()  # the atomics read the cleared texels
        rec.push_constants(self.pipeline, self.draws.push(self.size, 1))
        t = self.draws.triangles
        rec.dispatch(min(t, GROUPS_X), -(-t // GROUPS_X), 1)
