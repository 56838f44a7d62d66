"""An equirect radiance map onto the faces of the environment cube's mip 0, and the same
texels into the prefiltered cube's mip 0 (roughness 0 is the environment itself)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import FULL_MIPS, ImageSpec, Size, Slot, sampled, storage_write


@register_pass("ibl_to_cube")
class EquirectToCube(Pass):
    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        cube_size: int = structural(256, "face size of the environment cube (a power of 2)",
                                    unit="texels", ge=1, le=8192)
        specular_mips: int = structural(6, "mips of the prefiltered cube", ge=1, le=14)
        subsamples: int = knob(1, "taps per cube texel along each axis (about one equirect "
                               "texel each)", ge=1, le=16)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, EquirectToCube.Params)
        n = params.cube_size
        return [
            sampled("equirect", sampler="nearest_clamp"),
            storage_write("environment", ImageSpec("rgba16f", Size.absolute(n, n), layers=6,
                                                   mips=FULL_MIPS, cube=True)),
            storage_write("mirror", ImageSpec("rgba16f", Size.absolute(n, n), layers=6,
                                              mips=params.specular_mips, cube=True)),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("ibl/equirect_to_cube.comp")

    def record(self, rec: PassRecording) -> None:
        n = rec.extent("environment")[0]
        rec.bind(self.pipeline)
        rec.dispatch(-(-n // 8), -(-n // 8), 6)
