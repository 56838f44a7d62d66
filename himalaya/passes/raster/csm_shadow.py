"""Cascaded shadow maps of the sun: one depth layer per cascade, reverse-Z orthographic,
slope-scaled depth bias in the rasterizer and normal offset at lookup (shadows.glsl)."""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.recording import FrameUpdate, PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import (
    ImageSpec,
    Size,
    Slot,
    Usage,
    buffer_read,
    depth_attachment,
    host_uniform,
)
from himalaya.passes.raster.cascades_block import SHADOW_CASCADES, no_cascades
from himalaya.passes.raster.common import (
    VERTEX_ATTRIBUTES,
    VERTEX_BINDINGS,
    draw_buckets,
    scene_draws,
)
from himalaya.scene.cascades import fit_cascades
from himalaya.scene.gpu.build import CULL_MODES

_NO_CASCADES = np.frombuffer(no_cascades().tobytes(), np.uint8)


@register_pass("csm_shadow")
class CsmShadow(Pass):
    """The cascade count is ``settings.shadow_cascades`` (shared with shadow_cull). Each
    frame the cascades are fitted to the camera and written, with the lookup knobs, to the
    host_uniform slot ``cascades``, which shadow_cull and the lit passes read."""

    kind = "graphics"
    requires = ("directional_light",)
    manual_rendering = True

    class Params(PassParams):
        resolution: int = structural(2048, "shadow map size per cascade", unit="texels",
                                     ge=64, le=8192)
        distance: float = knob(60.0, "shadow distance from the camera", unit="m",
                               gt=0.0, le=1e5)
        split_blend: float = knob(0.75, "practical split scheme: 0 uniform, 1 logarithmic",
                                  ge=0.0, le=1.0)
        pcf_radius: int = knob(1, "PCF kernel radius ((2r+1)^2 bilinear taps)",
                               unit="texels", ge=0, le=4)
        blend_band: float = knob(0.1, "fraction of a cascade blended into the next",
                                 ge=0.0, le=0.5)
        fade_start: float = knob(0.9, "fraction of the shadow distance where shadows "
                                 "start to fade out", ge=0.0, le=1.0)
        constant_bias: float = knob(0.0, "depth bias added at lookup (reverse-Z depth)",
                                    ge=-0.01, le=0.01)
        slope_bias: float = knob(2.0, "rasterizer slope-scaled depth bias",
                                 ge=0.0, le=20.0)
        normal_offset: float = knob(1.5, "normal offset at lookup", unit="texels",
                                    ge=0.0, le=10.0)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, CsmShadow.Params)
        cascades = int(settings.get("shadow_cascades", 4))
        size = Size.absolute(params.resolution, params.resolution)
        return [
            buffer_read("commands", usage=Usage.INDIRECT),
            depth_attachment("shadow_map", ImageSpec("d32f", size, layers=cascades)),
            # the cascades fitted to this frame's camera, and how to look them up
            host_uniform("cascades", SHADOW_CASCADES.itemsize),
        ]

    def setup(self, setup: PassSetup) -> None:
        p = self.params
        assert isinstance(p, CsmShadow.Params)
        self.cascades = int(setup.settings.get("shadow_cascades", 4))
        self.draws = scene_draws(setup.settings)
        # (camera, params, viewport, sun) of the last fit, and its block as bytes
        self._fitted: tuple[Any, ...] | None = None
        self._block = _NO_CASCADES
        # reverse-Z: pushing a caster away from the light lowers its depth
        common = {
            "vertex_bindings": VERTEX_BINDINGS, "vertex_attributes": VERTEX_ATTRIBUTES,
            "defines": {"SHADOW": "1"}, "push_constant_size": 4, "color_formats": (),
            "depth_bias": (0.0, -p.slope_bias),
        }
        self.opaque = {cull: setup.graphics("raster/mesh.vert", None, cull=cull,
                                            name=f"shadow:{cull}", **common)
                       for cull in CULL_MODES}
        masked = {**common, "defines": {"SHADOW": "1", "ALPHA_MASK_TEST": "1"}}
        self.masked = {cull: setup.graphics("raster/mesh.vert", "raster/shadow_mask.frag",
                                            cull=cull, name=f"shadow:{cull}:masked", **masked)
                       for cull in CULL_MODES}

    def frame_update(self, frame: FrameUpdate) -> None:
        p = self.params
        assert isinstance(p, CsmShadow.Params)
        sun = frame.data["sun_direction"]
        if frame.camera is None or frame.scene is None or sun[3] == 0.0:
            frame.write("cascades", _NO_CASCADES)
            return
        # A static camera and sun keep last frame's cascades: refit only on a change. The
        # camera and params are held, not their ids, which a new object could reuse.
        fitted = (frame.camera, p, frame.viewport, sun.tobytes())
        last = self._fitted
        if (last is None or fitted[0] is not last[0] or fitted[1] is not last[1]
                or fitted[2:] != last[2:]):
            self._fitted = fitted
            self._block = np.frombuffer(self._fit(frame, p).tobytes(), np.uint8)
        frame.write("cascades", self._block)  # every frame: each frame slot has a copy

    def _fit(self, frame: FrameUpdate, p: CsmShadow.Params) -> np.ndarray:
        w, h = frame.viewport
        c = fit_cascades(frame.camera, w / h, frame.data["sun_direction"][:3],
                         frame.scene.bounds, count=self.cascades, distance=p.distance,
                         split_blend=p.split_blend, resolution=p.resolution)
        block = no_cascades()
        for i in range(self.cascades):
            block["view_proj"][i] = c.view_proj[i].T
        block["splits"][: self.cascades] = c.splits
        block["count"] = self.cascades
        block["pcf_radius"] = p.pcf_radius
        block["blend_band"] = p.blend_band
        block["fade_start"] = p.fade_start
        block["constant_bias"] = p.constant_bias
        block["normal_offset"] = p.normal_offset
        block["map_size"] = p.resolution
        return block

    def record(self, rec: PassRecording) -> None:
        for cascade in range(self.cascades):
            with rec.depth_layer("shadow_map", cascade):
                if rec.scene is None:
                    continue
                rec.scene.bind_geometry(rec.cmd)
                for pipelines, alpha in ((self.opaque, ("OPAQUE", "BLEND")),
                                         (self.masked, ("MASK",))):
                    first = next(iter(pipelines.values()))
                    rec.push_constants(first, struct.pack("<I", cascade))
                    draw_buckets(rec, pipelines, alpha, cascade, self.draws)
