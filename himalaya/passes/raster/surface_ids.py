"""What surface each pixel's centre sees: the raster path's side of the check that both
paths render the same scene (the path tracer's ``surface_aov`` writes the same ids)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import (
    ImageSpec,
    Slot,
    Usage,
    buffer_read,
    color_attachment,
    depth_attachment,
)
from himalaya.passes.raster.common import mesh_pipelines, record_mesh_pass, scene_draws

ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")
NO_PRIMITIVE = 0xFFFFFFFF  # the triangle id on devices without gl_PrimitiveID in fragments


@register_pass("surface_ids")
class SurfaceIds(Pass):
    """Draws the camera's culled draws single-sampled, whatever the pipeline's MSAA, into
    ``surface`` (rgba32ui: instance + 1, material, first index of the mesh primitive,
    triangle within it; 0 for background), ``albedo`` (rgba16f: the base colour, and the
    alpha in a) and ``normal`` (rgba16f: the shading normal), both sampled at the finest
    mip as the path tracer samples them, and its own ``depth``. Alpha-masked texels
    are holes; blended materials are drawn as if opaque. A debug output: pipelines keep
    it culled unless something reads it (``himalaya parity`` does)."""

    kind = "graphics"

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            buffer_read("commands", usage=Usage.INDIRECT),
            depth_attachment("depth", ImageSpec("d32f")),
            color_attachment("surface", ImageSpec("rgba32ui")),
            color_attachment("albedo", ImageSpec("rgba16f")),
            color_attachment("normal", ImageSpec("rgba16f")),
        ]

    def setup(self, setup: PassSetup) -> None:
        self.draws = scene_draws(setup.settings)
        base = {"SURFACE_IDS": "1"}
        if not setup.ctx.caps.primitive_id_in_fragment:
            base["NO_PRIMITIVE_ID"] = "1"
        self.pipelines: dict[str, dict[str, Any]] = {}
        for alpha in ALPHA_MODES:
            defines = {**base, **({"ALPHA_MASK_TEST": "1"} if alpha == "MASK" else {})}
            self.pipelines[alpha] = mesh_pipelines(
                setup, "raster/surface_ids.frag", f"surface_ids:{alpha}", defines)

    def record(self, rec: PassRecording) -> None:
        record_mesh_pass(rec, self.pipelines, self.draws)
