"""The temporal filter of GTAO: this frame's AO blended into last frame's, reprojected.

Each pixel finds where its surface was on the previous frame (the previous
view-projection), takes the history there from the bilinear taps whose depth and normal
(kept in ``meta``) say they saw the same surface, clamps it to the range of this frame's
AO around the pixel, and blends this frame in by 1 / (history length + 1), the length
growing to ``max_history``. So history survives camera motion, a disocclusion starts
afresh at once, and a moving occluder leaves no trail longer than the clamp allows.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write
from himalaya.passes.screen.depth_pyramid import PYRAMID_FORMAT
from himalaya.passes.screen.gtao import AO_FORMAT

# x: view depth (m, at most 65000), y: history length (frames), zw: the normal, octahedral
META_FORMAT = "rgba16f"


@register_pass("ao_temporal")
class AoTemporal(Pass):
    """Wire ``history`` to ``out``'s resource and ``meta_history`` to ``meta``'s, each as
    ``.history``."""

    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        max_history: int = knob(16, "longest history a pixel averages over; the weight of "
                                "the current frame never falls below 1 / max_history",
                                unit="frames", ge=1, le=256)
        depth_tolerance: float = knob(0.05, "largest difference between the history's depth "
                                      "and where this pixel's surface was, as a fraction "
                                      "of that depth, for the history to count",
                                      gt=0.0, le=1.0)
        normal_tolerance: float = knob(0.8, "smallest cosine between the history's normal "
                                       "and this pixel's for the history to count",
                                       ge=-1.0, le=1.0)
        clamp_margin: float = knob(0.05, "how far the history's visibility may lie outside "
                                   "the range of this frame's around the pixel", ge=0.0,
                                   le=1.0)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            sampled("current", sampler="nearest_clamp"),
            sampled("history", history=True, sampler="nearest_clamp"),
            sampled("meta_history", history=True, sampler="nearest_clamp"),
            sampled("depth", formats=(PYRAMID_FORMAT,), sampler="nearest_clamp"),
            sampled("normal", sampler="nearest_clamp"),
            storage_write("out", ImageSpec(AO_FORMAT)),
            storage_write("meta", ImageSpec(META_FORMAT)),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("screen/ao_temporal.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("out", local=(8, 8))
