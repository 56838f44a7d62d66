"""The environment behind everything drawn, in compute (depth 0 is the far plane)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import Slot, sampled, storage_read_write


@register_pass("skybox")
class Skybox(Pass):
    kind = "compute"
    requires = ("environment",)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [sampled("depth", sampler="nearest_clamp"), storage_read_write("color")]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("raster/skybox.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("color")
