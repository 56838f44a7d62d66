"""Irradiance / pi of the environment for every normal: the cosine-weighted integral over
one mip of the environment cube (wire source to a small mip, e.g. environment@mip3)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Size, Slot, sampled, storage_write


@register_pass("ibl_irradiance")
class Irradiance(Pass):
    kind = "compute"
    # no uniform_params: its one parameter is structural, and the shader reads both face
    # sizes off the bound images, so a block would be empty

    class Params(PassParams):
        size: int = structural(32, "face size of the irradiance cube", unit="texels",
                               ge=1, le=1024)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, Irradiance.Params)
        n = params.size
        return [
            sampled("source", sampler="nearest_clamp", view="array"),
            storage_write("irradiance", ImageSpec("rgba16f", Size.absolute(n, n), layers=6,
                                                  cube=True)),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("ibl/irradiance.comp")

    def record(self, rec: PassRecording) -> None:
        n = rec.extent("irradiance")[0]
        rec.bind(self.pipeline)
        rec.dispatch(-(-n // 8), -(-n // 8), 6)
