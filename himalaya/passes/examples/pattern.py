"""Procedural test images in compute: gradient, checkerboard or per-frame noise."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Literal

from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, storage_write

FORMATS = {"half": "rgba16f", "float": "rgba32f"}


@register_pass("pattern")
class Pattern(Pass):
    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        kind: Literal["gradient", "checker", "noise"] = knob(
            "gradient", "gradient left to right, checkerboard, or white noise new each frame")
        color_a: tuple[float, float, float, float] = knob(
            (0.0, 0.0, 0.0, 1.0), "first colour (linear)")
        color_b: tuple[float, float, float, float] = knob(
            (1.0, 1.0, 1.0, 1.0), "second colour (linear)")
        cell: int = knob(8, "checker cell size", unit="px", ge=1, le=4096)
        seed: int = knob(0, "noise seed", ge=0, le=2**31)
        precision: Literal["half", "float"] = structural(
            "half", "output precision: rgba16f or rgba32f (changes the graph's image format)")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, Pattern.Params)
        return [storage_write("out", ImageSpec(FORMATS[params.precision]))]

    def setup(self, setup: PassSetup) -> None:
        p = self.params
        assert isinstance(p, Pattern.Params)
        self.pipeline = setup.compute(
            "examples/pattern.comp", defines={"OUT_FORMAT": FORMATS[p.precision]},
)

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("out", local=(8, 8))
