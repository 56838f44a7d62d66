"""Dilation of the baked lightmap: texels without light of their own (gutters between
charts, texels inside geometry) take the mean of the nearest valid texels, up to
``radius`` rings out, so no chart edge shows black under bilinear filtering or in mip
levels. Valid texels pass through unchanged; a filled texel's alpha is 0."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import PassParams, knob
from himalaya.graph.recording import PassRecording
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import Slot, storage_read, storage_write
from himalaya.passes.bake.pages import PageComputePass, page_image

LIGHT = ("irradiance", "sh_r", "sh_g", "sh_b")


@register_pass("lightmap_dilate")
class LightmapDilate(PageComputePass):
    shader = "bake/lightmap_dilate.comp"
    draws_needed = False
    uniform_params = True

    class Params(PassParams):
        radius: int = knob(4, "how far a texel without light looks for one with it (rings "
                           "of texels); at least the UV padding fills every gutter",
                           unit="texels", ge=0, le=32)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            storage_read("position", formats=("rgba32f",)),
            storage_read("backface"),
            *(storage_read(name) for name in LIGHT),
            *(storage_write(f"{name}_out", page_image("rgba32f", settings)) for name in LIGHT),
        ]

    def record(self, rec: PassRecording) -> None:
        self.dispatch_pages(rec)
