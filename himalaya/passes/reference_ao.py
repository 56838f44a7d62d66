"""The path-traced reference of ambient occlusion: the ground truth screen-space AO is
measured against."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, storage_read, storage_write


@register_pass("reference_ao")
class ReferenceAmbientOcclusion(Pass):
    """Accumulates one ambient-occlusion sample per pixel and frame into ``ao``
    (rgba32f). At the camera ray's first hit one direction is drawn from the
    cosine-weighted hemisphere around the shading normal and traced ``radius`` metres;
    it is visible (1) if it hits nothing, occluded (0) if it hits anything, or if it
    points below the geometric surface (a shading normal tilted off the triangle's).

    - r: the running mean of that visibility, the cosine-weighted unoccluded fraction of
      the hemisphere within ``radius`` (1 where the camera ray misses: nothing occludes
      the sky);
    - g: the fraction of the pixel's camera rays that hit geometry (1 or 0 without
      ``jitter``; between them at silhouettes and stochastic transparency with it);
    - b: 0;
    - a: the number of samples accumulated.

    Wire ``ao_history`` to ``ao.history``. Any change (camera, parameter, resize)
    restarts the accumulation, as the path tracer's does. Alpha-masked texels are holes
    for both the camera and the occlusion rays (the shared any-hit shader), blended
    surfaces occlude with probability alpha."""

    kind = "ray_tracing"
    requires = ("ray_tracing",)
    uniform_params = True

    class Params(PassParams):
        radius: float = knob(0.5, "largest distance at which geometry occludes",
                             unit="m", gt=0.0)
        target_samples: int = knob(0, "samples per pixel after which accumulation stops "
                                   "(the image then stays as it is); 0: never stops",
                                   ge=0, le=1 << 24)
        jitter: bool = knob(False, "spread each pixel's camera rays over its area; off "
                            "(the default): every ray through the pixel centre, the one "
                            "point per pixel a screen-space AO sees")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [storage_read("ao_history", history=True),
                storage_write("ao", ImageSpec("rgba32f"))]

    def setup(self, setup: PassSetup) -> None:
        # the path tracer's hit and miss shaders: the same surfaces, alpha and culling
        self.pipeline = setup.ray_tracing(
            "pt/ao.rgen", ("pt/pt.rmiss", "pt/pt_shadow.rmiss"),
            (("pt/pt.rchit", "pt/pt.rahit"),))

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        w, h = rec.extent("ao")
        rec.trace(self.pipeline, w, h)
