"""Ground-truth ambient occlusion (GTAO, Jimenez et al. 2016) with bent normals, in compute.

For each pixel, a few slices through the view direction at per-pixel, per-frame rotations;
in each, the horizon on both sides is searched on the depth pyramid out to ``radius``
metres, samples beyond it fading out over ``falloff``; the cosine-weighted visible arc
between the horizons and the mean open direction (the bent normal) follow in closed form
(shaders/common/ambient_occlusion.glsl). The visibility is the slices' arcs over the same
with nothing in the way, so an open surface is exactly 1 in every frame. The image
(``ao``: world-space bent normal, visibility) is noisy by design: the spatial and temporal
filters (``ao_filter``, ``ao_temporal``) resolve it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Literal

from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Size, Slot, sampled, storage_write
from himalaya.passes.screen.depth_pyramid import PYRAMID_FORMAT

AO_FORMAT = "rgba16f"  # xyz: bent normal (world, unit), w: visibility in [0, 1]


@register_pass("gtao")
class Gtao(Pass):
    """Reads the depth pyramid (``depth``, all its mips) and the resolved world normal
    (``normal``); writes ``ao`` at full or half the viewport's resolution."""

    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        enabled: bool = structural(True, "off: the ambient-occlusion passes are culled and "
                                   "ambient light is unoccluded")
        resolution: Literal["full", "half"] = structural(
            "full", "of the AO image: half traces a quarter of the pixels and the spatial "
            "filter brings it up to full resolution, edge-aware")
        radius: float = knob(0.5, "distance within which geometry occludes", unit="m",
                             ge=1.0e-3, le=100.0)
        slices: int = knob(2, "slice directions per pixel and frame (the temporal filter "
                           "adds more over frames)", ge=1, le=16)
        steps: int = knob(4, "horizon samples per slice side", ge=1, le=32)
        falloff: float = knob(0.1, "fraction of the radius over which a sample's "
                              "occlusion fades out toward the radius", ge=0.0, le=1.0)
        thickness: float = knob(0.0, "thickness heuristic: how fast the horizon falls back "
                                "toward samples below it (0: every occluder infinitely "
                                "thick; larger: thin occluders shadow less)", ge=0.0, le=1.0)
        max_screen_radius: float = knob(0.25, "largest search radius on screen, as a "
                                        "fraction of the viewport height (bounds the cost "
                                        "close to the camera)", gt=0.0, le=1.0)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, Gtao.Params)
        scale = 1.0 if params.resolution == "full" else 0.5
        return [
            sampled("depth", formats=(PYRAMID_FORMAT,), sampler="nearest_clamp"),
            sampled("normal", sampler="nearest_clamp"),
            storage_write("ao", ImageSpec(AO_FORMAT, Size.relative(scale))),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("screen/gtao.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("ao", local=(8, 8))
