"""Forward lighting with the bake's light: the forward pass, but its image-based light
comes from the scene's bake (``himalaya bake``) instead of the sky alone.

Diffuse: the lightmap's irradiance, turned to the normal-mapped normal by the texel's
L1 harmonics (in place of the sky's irradiance for lightmapped geometry: the bake holds
the environment's and emitters' light and the bounces of the sun and punctual lights,
which stay real time). Specular: the reflection probes, box-projected for parallax and
blended where their boxes meet, the sky's prefiltered map
behind them, darkened by a specular occlusion from the lightmap's irradiance against the
sky's unoccluded one. Draws without lightmap texels (objects marked dynamic) take the
probes' irradiance (their harmonics), the sky's where no probe covers them. Both lobes
are weighted as the path tracer's BRDF weights them (diffuse by the mean of its 1 - F,
specular by the split sum's DFG terms), so that with a converged bake the two agree.

The application imports the bake as persistent images (himalaya.scene.gpu.baked_light)
and gives the scene the feature ``lightmapped``; without a bake the pass is culled. The
page count and probe count come from the settings ``lightmap_pages`` and
``probe_count``, the probes' mips from ``probe_mips``.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import Slot, sampled
from himalaya.passes.raster.common import record_mesh_pass
from himalaya.passes.raster.forward import Forward, forward_color, lit_slots, screen_slots
from himalaya.rhi.desc import SamplerDesc

LIGHTMAP_SAMPLER = SamplerDesc(min_filter="linear", mag_filter="linear", mip_filter="nearest",
                               wrap_u="clamp", wrap_v="clamp")
PROBE_SAMPLER = SamplerDesc(min_filter="linear", mag_filter="linear", mip_filter="linear",
                            wrap_u="clamp", wrap_v="clamp")
LIGHTMAP_SLOTS = ("irradiance", "sh_r", "sh_g", "sh_b")
# the per-draw lightmap rows' and the probe table's device addresses, the probe count and
# the probes' mip of roughness 1 (BakedPush of shaders/common/baked_light.glsl)
PUSH = struct.Struct("<QQIf")


@register_pass("forward_baked")
class ForwardBaked(Forward):
    """Shades opaque and alpha-masked surfaces as ``forward`` does, with the bake's
    lightmaps (slots ``irradiance``, ``sh_r``, ``sh_g``, ``sh_b``) and reflection probes
    (``probes``, optional: without it the sky's prefiltered map is the only reflection)."""

    requires = ("lightmapped",)
    uniform_params = True

    class Params(PassParams):
        probe_blend: float = knob(0.5, "distance beyond a probe's box over which its "
                                  "weight falls from 1 (anywhere inside) to 0, so that "
                                  "neighbouring boxes blend", unit="m", ge=0.0)
        parallax: float = knob(1.0, "how far reflected rays are projected onto a "
                               "probe's box before its cube is looked up: 1 fully "
                               "(parallax-corrected), 0 not at all (the cube as if its "
                               "surroundings were infinitely far)", ge=0.0, le=1.0)
        specular_occlusion: float = knob(1.0, "how far the lightmap's occlusion darkens "
                                         "the sky's reflection: 0 not at all, 1 fully",
                                         ge=0.0, le=1.0)
        lightmap_ao: float = knob(0.0, "how far the screen-space ambient occlusion (slot "
                                  "ao) darkens the baked light of lightmapped surfaces: 0 "
                                  "not at all (the bake holds the occlusion its texels "
                                  "resolve; measured best), 1 fully (adds contacts smaller "
                                  "than a texel, and counts larger ones twice); objects "
                                  "without lightmap texels always take it", ge=0.0, le=1.0)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            *lit_slots(forward_color(settings)),
            *(sampled(name, sampler=LIGHTMAP_SAMPLER) for name in LIGHTMAP_SLOTS),
            sampled("probes", optional=True, sampler=PROBE_SAMPLER),
            *screen_slots(),
        ]

    def pipeline_options(self) -> dict[str, Any]:
        return {**super().pipeline_options(), "push_constant_size": PUSH.size}

    def shading_defines(self, setup: PassSetup) -> dict[str, str]:
        defines = {"BAKED_LIGHT": "1"}
        if int(setup.settings.get("lightmap_pages", 1)) > 1:
            defines["LM_ARRAY"] = "1"
        if setup.wired("probes"):
            defines["PROBES"] = "1"
            if int(setup.settings.get("probe_count", 1)) > 1:
                defines["PROBE_ARRAY"] = "1"
        return defines

    def setup(self, setup: PassSetup) -> None:
        super().setup(setup)
        scene = setup.scene
        resources = None if scene is None else scene.ctx.resources

        def address(buffer: Any) -> int:
            return 0 if buffer is None or resources is None else resources.buffer(buffer).address

        rows = address(None if scene is None else scene.draw_lightmap_buffer)
        if scene is not None and rows == 0:
            raise ValueError(f"pass '{self.name}' ({self.type_name}): the scene has no "
                             "lightmap layout (its bake gives it one)")
        probes = 0
        if setup.wired("probes") and scene is not None:
            # the shader reads no row past the table, whatever the setting says
            probes = min(int(setup.settings.get("probe_count", 0)), scene.probe_count)
        lod = max(0, int(setup.settings.get("probe_mips", 1)) - 1)
        self.push = PUSH.pack(rows, address(None if scene is None else scene.probe_buffer),
                              probes, float(lod))

    def record(self, rec: PassRecording) -> None:
        record_mesh_pass(rec, self.pipelines, self.draws, self.push)
