"""Exposure and ACES tonemapping of linear HDR into the display image, in compute."""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from typing import Any, Literal

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageDesc, Slot, sampled, storage_write

HDR_FORMATS = ("rgba16f", "rgba32f", "r11g11b10f")


@register_pass("tonemap")
class Tonemap(Pass):
    kind = "compute"

    class Params(PassParams):
        exposure: float = knob(0.0, "exposure compensation", unit="EV", ge=-16.0, le=16.0)
        operator: Literal["aces", "clamp"] = knob(
            "aces", "tone curve: ACES fitted (Hill) or a plain clamp to [0, 1]"
        )
        metered: bool = knob(
            True, "scale by the exposure metered from the scene's light (GlobalUBO.exposure)"
            " before the compensation; off: radiance 1 is display white at 0 EV")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            sampled("color", formats=HDR_FORMATS, sampler="nearest_clamp"),
            storage_write("ldr", ImageDesc("rgba8")),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("passes/tonemap.comp", push_constant_size=12)

    def record(self, rec: PassRecording) -> None:
        p = self.params
        assert isinstance(p, Tonemap.Params)
        rec.bind(self.pipeline)
        op = 0 if p.operator == "aces" else 1
        rec.push_constants(self.pipeline, struct.pack("<fII", 2.0 ** p.exposure, op,
                                                      int(p.metered)))
        rec.dispatch_image("ldr", local=(8, 8))
