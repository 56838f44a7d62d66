"""One level down an image pyramid: the 13-tap filter of Jimenez (2014) in compute.

Wire ``src`` to the level above (``hdr``, or ``chain@mip2``) and ``dst`` to the level
below (``chain@mip3``); one image holds the whole chain, and the graph orders and
synchronizes its mips one by one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Size, Slot, sampled, storage_write


@register_pass("downsample")
class Downsample(Pass):
    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        karis: bool = knob(
            False, "weight each 2x2 box by 1 / (1 + luma) (Karis average): keeps single "
            "bright pixels from spreading; use it on the first level of a bloom chain")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        # the size holds only where dst creates a new image; a chain's size comes from
        # its first level (resources: {chain: {size: {of: hdr, scale: 0.5}, mips: full}})
        return [
            sampled("src", sampler="linear_clamp"),
            storage_write("dst", ImageSpec("rgba16f", Size.relative(0.5))),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("post/downsample.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("dst", local=(8, 8))
