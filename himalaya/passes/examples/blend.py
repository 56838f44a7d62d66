"""Weighted sum of two images in compute: out = a * weight_a + b * weight_b."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write


@register_pass("blend")
class Blend(Pass):
    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        weight_a: float = knob(0.5, "weight of input a", ge=-100.0, le=100.0)
        weight_b: float = knob(0.5, "weight of input b", ge=-100.0, le=100.0)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [sampled("a"), sampled("b"), storage_write("out", ImageSpec("rgba16f"))]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("examples/blend.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("out", local=(8, 8))
