"""The reference path tracer: the ground truth the raster path is measured against."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, storage_read, storage_write


@register_pass("reference_pt")
class ReferencePathTracer(Pass):
    """Accumulates one path per pixel and frame into ``radiance`` (rgb: the mean of the
    accepted samples, a: how many were accepted; NaN/Inf samples are rejected and the
    shortfall is the rejected count) and first-hit ``albedo`` and ``normal`` for the
    denoiser. Wire each ``*_history`` slot to the same resource's ``.history``. Any
    change (camera, parameter, resize) restarts the accumulation.

    ``surface_aov`` adds two slots that the raster path's ``surface_ids`` pass mirrors, so
    that both paths can be checked to see the same scene (``himalaya parity``):
    ``surface`` (rgba32ui: instance + 1, material, first index of the mesh primitive,
    triangle; 0 where the camera ray misses) and ``depth`` (r32f, reverse-Z NDC depth of
    the first hit). They hold the latest sample's first hit, not an average; once
    accumulation has stopped (``target_samples``), the pixel centre's."""

    kind = "ray_tracing"
    requires = ("ray_tracing",)
    roles = {"radiance": "radiance", "albedo": "albedo", "normal": "normal"}
    uniform_params = True

    class Params(PassParams):
        max_bounces: int = knob(8, "longest path, in bounces after the camera ray",
                                ge=0, le=64)
        rr_start: int = knob(3, "bounce from which Russian roulette may end a path",
                             ge=1, le=64)
        clamp: float = knob(0.0, "largest radiance of one sample; 0 keeps the estimate "
                            "unbiased (the default)", unit="W/(sr·m²)", ge=0.0)
        target_samples: int = knob(0, "samples per pixel after which accumulation stops "
                                   "(the image then stays as it is); 0: never stops",
                                   ge=0, le=1 << 24)
        jitter: bool = knob(True, "spread each pixel's camera rays over its area (the "
                            "antialiased reference); off: every ray through the pixel centre, "
                            "as the raster path samples it")
        surface_aov: bool = structural(False, "also write the first hit's ids (slot surface) "
                                       "and depth (slot depth)")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, ReferencePathTracer.Params)
        slots = [
            storage_read("radiance_history", history=True),
            storage_read("albedo_history", history=True),
            storage_read("normal_history", history=True),
            storage_write("radiance", ImageSpec("rgba32f")),
            storage_write("albedo", ImageSpec("rgba16f")),
            storage_write("normal", ImageSpec("rgba16f")),
        ]
        if params.surface_aov:
            slots += [storage_write("surface", ImageSpec("rgba32ui")),
                      storage_write("depth", ImageSpec("r32f"))]
        return slots

    def setup(self, setup: PassSetup) -> None:
        p = self.params
        assert isinstance(p, ReferencePathTracer.Params)
        self.pipeline = setup.ray_tracing(
            "pt/pt.rgen", ("pt/pt.rmiss", "pt/pt_shadow.rmiss"),
            (("pt/pt.rchit", "pt/pt.rahit"),),
            defines={"SURFACE_AOV": "1"} if p.surface_aov else None)

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        w, h = rec.extent("radiance")
        rec.trace(self.pipeline, w, h)
