"""Temporal accumulation: blends the current image into its own history."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write


@register_pass("temporal_blend")
class TemporalBlend(Pass):
    """``history`` reads last frame's ``out``: wire both to the same resource."""

    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        alpha: float = knob(0.1, "weight of the current frame", ge=0.0, le=1.0)
        cumulative: bool = knob(
            False, "running mean over all frames since the last reset instead of a fixed alpha")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            sampled("current", sampler="nearest_clamp"),
            sampled("history", history=True, sampler="nearest_clamp"),
            storage_write("out", ImageSpec("rgba16f")),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("examples/temporal_blend.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("out", local=(8, 8))
