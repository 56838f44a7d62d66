"""The spatial filter of GTAO: an edge-preserving (depth- and normal-aware) bilateral blur
that also brings a half-resolution AO image up to the viewport's resolution."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write
from himalaya.passes.screen.depth_pyramid import PYRAMID_FORMAT
from himalaya.passes.screen.gtao import AO_FORMAT


@register_pass("ao_filter")
class AoFilter(Pass):
    """Each pixel averages the AO texels around it (``ao``: full or half resolution) with
    weights that fall with screen distance, with distance from the pixel's tangent plane
    (``depth``: the depth pyramid's mip 0) and with the angle between normals
    (``normal``), so occlusion does not bleed across edges. Out: ``out`` at the
    viewport's resolution, as ``ao``'s format."""

    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        radius: int = knob(2, "taps on each side of the pixel, in AO texels", ge=0, le=8)
        depth_sigma: float = knob(0.02, "distance from the pixel's tangent plane at which a "
                                  "tap's weight falls to 1/e, as a fraction of the "
                                  "pixel's depth", gt=0.0, le=1.0)
        normal_power: float = knob(8.0, "exponent of the normals' cosine in a tap's "
                                   "weight (larger: sharper at creases)", ge=0.0, le=128.0)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            sampled("ao", sampler="nearest_clamp"),
            sampled("depth", formats=(PYRAMID_FORMAT,), sampler="nearest_clamp"),
            sampled("normal", sampler="nearest_clamp"),
            storage_write("out", ImageSpec(AO_FORMAT)),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("screen/ao_filter.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("out", local=(8, 8))
