"""MSAA resolves in compute: HDR colour (box filter), depth (nearest sample) and normal."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write
from himalaya.passes.raster.common import msaa


@register_pass("msaa_resolve")
class MsaaResolve(Pass):
    """With ``settings.msaa`` 1 it copies, so a pipeline file keeps one shape."""

    kind = "compute"

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [sampled("color", sampler="nearest_clamp"),
                storage_write("out", ImageSpec("rgba16f"))]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("raster/msaa_resolve.comp",
                                      defines={"SAMPLES": str(msaa(setup.settings))})

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("out")


@register_pass("depth_resolve")
class DepthResolve(Pass):
    """Single-sampled depth (r32f, reverse-Z, nearest sample) and normal for screen-space
    effects and the skybox."""

    kind = "compute"

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            sampled("depth_ms", sampler="nearest_clamp"),
            sampled("normal_ms", sampler="nearest_clamp"),
            storage_write("depth", ImageSpec("r32f")),
            storage_write("normal", ImageSpec("rgba16f"), optional=True),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("raster/depth_resolve.comp",
                                      defines={"SAMPLES": str(msaa(setup.settings))})

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("depth")
