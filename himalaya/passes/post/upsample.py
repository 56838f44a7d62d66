"""One level up an image pyramid, in place: ``dst = dst * keep + weight * tent(src)``,
the 3x3 tent upsample of Jimenez (2014) in compute.

``src`` is the next smaller level (``chain@mip4``), ``dst`` the level it adds into
(``chain@mip3``), read and written by the one slot.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import Slot, sampled, storage_read_write


@register_pass("upsample")
class Upsample(Pass):
    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        radius: float = knob(1.0, "distance between the tent's taps", unit="source texels",
                             ge=0.0, le=8.0)
        weight: float = knob(1.0, "weight of the upsampled smaller level", ge=0.0, le=16.0)
        keep: float = knob(1.0, "weight of what dst held", ge=0.0, le=16.0)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [sampled("src", sampler="linear_clamp"), storage_read_write("dst")]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("post/upsample.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("dst", local=(8, 8))
