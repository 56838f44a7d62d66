"""The split-sum BRDF LUT (Karis 2013): scale and bias of F0 by n.v and roughness."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Size, Slot, storage_write


@register_pass("ibl_brdf_lut")
class BrdfLut(Pass):
    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        size: int = structural(128, "LUT resolution", unit="texels", ge=1, le=4096)
        samples: int = knob(1024, "GGX samples per texel", ge=1, le=65536)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, BrdfLut.Params)
        return [storage_write("lut", ImageSpec("rg16f", Size.absolute(params.size,
                                                                      params.size)))]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("ibl/brdf_lut.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("lut", local=(8, 8))
