"""Forward lighting: PBR with the sun's cascaded shadows, punctual lights and IBL."""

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
    depth_read,
    sampled,
)
from himalaya.passes.raster.common import (
    mesh_pipelines,
    msaa,
    record_mesh_pass,
    scene_draws,
)
from himalaya.rhi.desc import SamplerDesc

# reverse-Z: a point is lit when its depth is at least the occluder's
SHADOW_SAMPLER = SamplerDesc(min_filter="linear", mag_filter="linear", mip_filter="nearest",
                             wrap_u="clamp", wrap_v="clamp", compare_op="GREATER_OR_EQUAL")


def lit_slots(color: Slot) -> list[Slot]:
    """The slots of a pass that shades scene surfaces into ``color``."""
    return [
        buffer_read("commands", usage=Usage.INDIRECT),
        depth_read("depth"),
        sampled("shadow_map", optional=True, sampler=SHADOW_SAMPLER),
        buffer_read("light_grid", optional=True),
        # how to look the shadow map up (csm_shadow's cascades): wired with shadow_map
        buffer_read("cascades", Usage.UNIFORM, optional=True),
        color,
    ]


def screen_slots() -> list[Slot]:
    """The screen-space effects an opaque surface's pixel reads: GTAO's ``ao`` (bent
    normal, visibility) darkens its ambient light, ``contact_shadow`` its sun."""
    return [sampled("ao", optional=True, sampler="nearest_clamp"),
            sampled("contact_shadow", optional=True, sampler="nearest_clamp")]


def forward_color(settings: Mapping[str, Any]) -> Slot:
    return color_attachment("color", ImageSpec("rgba16f", samples=msaa(settings)),
                            clear=(0.0, 0.0, 0.0, 0.0))


@register_pass("forward")
class Forward(Pass):
    """Shades opaque and alpha-masked surfaces once per sample (depth EQUAL after the
    prepass). Without a shadow map wired, the sun lights everything; without a light grid
    (Forward+ tiles), every light is evaluated everywhere."""

    kind = "graphics"

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [*lit_slots(forward_color(settings)), *screen_slots()]

    alpha_modes: tuple[str, ...] = ("OPAQUE", "MASK")

    def pipeline_options(self) -> dict[str, Any]:
        return {"depth_compare": "EQUAL", "depth_write": False}

    def setup(self, setup: PassSetup) -> None:
        self.draws = scene_draws(setup.settings)
        if setup.wired("shadow_map") != setup.wired("cascades"):
            raise ValueError(
                f"pass '{self.name}' ({self.type_name}): wire 'shadow_map' and 'cascades' "
                "together (both written by the csm_shadow pass), or neither")
        base = {} if setup.wired("shadow_map") else {"NO_SHADOWS": "1"}
        if setup.wired("light_grid"):
            base["LIGHT_GRID"] = "1"
        if setup.wired("ao"):
            base["AMBIENT_OCCLUSION"] = "1"
            base["AO_BINDING"] = str(setup.binding("ao"))
        if setup.wired("contact_shadow"):
            base["CONTACT_SHADOWS"] = "1"
            base["CONTACT_BINDING"] = str(setup.binding("contact_shadow"))
        base.update(self.shading_defines(setup))
        self.pipelines: dict[str, dict[str, Any]] = {}
        for alpha in self.alpha_modes:
            defines = dict(base)
            if alpha == "MASK":
                defines["ALPHA_MASK_TEST"] = "1"
            if alpha == "BLEND":
                defines["TRANSPARENT"] = "1"
            self.pipelines[alpha] = mesh_pipelines(
                setup, "raster/forward.frag", f"{self.type_name}:{alpha}", defines,
                **self.pipeline_options())

    def shading_defines(self, setup: PassSetup) -> dict[str, str]:
        """What a subclass adds to every pipeline's defines (the baked light's)."""
        return {}

    def record(self, rec: PassRecording) -> None:
        record_mesh_pass(rec, self.pipelines, self.draws)


@register_pass("forward_transparent")
class ForwardTransparent(Forward):
    """Alpha-blended materials over the opaque result, depth tested, not written.
    Unsorted: order-independent transparency is not part of this pass."""

    requires = ("transparent",)
    alpha_modes = ("BLEND",)

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return lit_slots(color_attachment("color", load="load"))

    def pipeline_options(self) -> dict[str, Any]:
        return {"depth_compare": "GREATER_OR_EQUAL", "depth_write": False, "blend": "alpha"}
