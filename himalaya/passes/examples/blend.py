"""Weighted sum of two images in compute: out = a * weight_a + b * weight_b."""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageDesc, Slot, sampled, storage_write


@register_pass("blend")
class Blend(Pass):
    kind = "compute"

    class Params(PassParams):
        weight_a: float = knob(0.5, "weight of input a", ge=-100.0, le=100.0)
        weight_b: float = knob(0.5, "weight of input b", ge=-100.0, le=100.0)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [sampled("a"), sampled("b"), storage_write("out", ImageDesc("rgba16f"))]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("examples/blend.comp", push_constant_size=8)

    def record(self, rec: PassRecording) -> None:
        p = self.params
        assert isinstance(p, Blend.Params)
        rec.bind(self.pipeline)
        rec.push_constants(self.pipeline, struct.pack("<2f", p.weight_a, p.weight_b))
        rec.dispatch_image("out", local=(8, 8))
