"""A hard-coded RGB triangle drawn into an HDR color attachment."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, color_attachment


@register_pass("triangle")
class Triangle(Pass):
    kind = "graphics"
    uniform_params = True

    class Params(PassParams):
        intensity: float = knob(1.0, "radiance of the vertex colours", unit="W/(sr·m²)",
                                ge=0.0, le=1e4)
        # structural: the clear value is part of the attachment the graph describes
        background: tuple[float, float, float] = structural(
            (0.0, 0.0, 0.0), "clear colour (linear radiance)")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, Triangle.Params)
        return [color_attachment("color", ImageSpec("rgba16f"), clear=(*params.background, 1.0))]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.graphics("examples/triangle.vert", "examples/triangle.frag",
                                       cull="none")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.draw(3)
