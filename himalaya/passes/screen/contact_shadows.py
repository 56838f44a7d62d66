"""Contact shadows: a short screen-space ray march toward the sun on the depth pyramid.

Shadow maps lose what is smaller than their texels: where a small object meets the
ground, the cascade's depth and bias let light through. Each pixel marches ``ray_length``
metres toward the sun through the depth buffer; a step that passes behind a surface by
less than ``thickness`` is in that surface's shadow. The forward pass multiplies the sun's
shadow-map visibility by the result, so it only ever darkens.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write
from himalaya.passes.screen.depth_pyramid import PYRAMID_FORMAT


@register_pass("contact_shadows")
class ContactShadows(Pass):
    """Reads the depth pyramid (``depth``, mip 0) and the resolved world normal; writes
    the sun's visibility per pixel (``shadow``: 1 lit, 0 in a contact shadow)."""

    kind = "compute"
    requires = ("directional_light",)
    uniform_params = True

    class Params(PassParams):
        enabled: bool = structural(True, "off: the pass is culled and the sun is shadowed "
                                   "by the shadow map alone")
        ray_length: float = knob(0.25, "how far toward the sun each pixel looks", unit="m",
                                 ge=1.0e-3, le=100.0)
        steps: int = knob(12, "depth samples along the ray", ge=1, le=64)
        thickness: float = knob(0.1, "how deep a surface is taken to be behind what the "
                                "depth buffer shows: a ray passing further behind it goes "
                                "on lit", unit="m", ge=1.0e-3, le=100.0)
        max_screen_length: float = knob(0.1, "longest march on screen, as a fraction of the "
                                        "viewport height", gt=0.0, le=1.0)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            sampled("depth", formats=(PYRAMID_FORMAT,), sampler="nearest_clamp"),
            sampled("normal", sampler="nearest_clamp"),
            storage_write("shadow", ImageSpec("r8")),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("screen/contact_shadows.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("shadow", local=(8, 8))
