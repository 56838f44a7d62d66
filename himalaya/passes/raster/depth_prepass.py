"""Depth and normal prepass, multisampled; the forward pass then shades with depth EQUAL."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams, structural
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
from himalaya.passes.raster.common import mesh_pipelines, msaa, record_mesh_pass, scene_draws


@register_pass("depth_prepass")
class DepthPrepass(Pass):
    """``masked: true`` draws the alpha-masked buckets into the depth and normal an
    opaque prepass wrote (pipeline files run it only ``when: alpha_mask``)."""

    kind = "graphics"

    class Params(PassParams):
        masked: bool = structural(
            False, "draw the alpha-masked materials (loading the opaque prepass's results)")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        assert isinstance(params, DepthPrepass.Params)
        samples = msaa(settings)
        load = "load" if params.masked else "clear"
        describe = not params.masked
        return [
            buffer_read("commands", usage=Usage.INDIRECT),
            depth_attachment("depth", ImageSpec("d32f", samples=samples) if describe else None,
                             load=load),
            color_attachment("normal",
                             ImageSpec("rgba16f", samples=samples) if describe else None,
                             load=load, clear=(0.0, 0.0, 0.0, 0.0)),
        ]

    def setup(self, setup: PassSetup) -> None:
        p = self.params
        assert isinstance(p, DepthPrepass.Params)
        defines = {"ALPHA_MASK_TEST": "1"} if p.masked else None
        alpha = "MASK" if p.masked else "OPAQUE"
        self.draws = scene_draws(setup.settings)
        self.pipelines = {alpha: mesh_pipelines(
            setup, "raster/prepass.frag", "prepass:masked" if p.masked else "prepass", defines)}

    def record(self, rec: PassRecording) -> None:
        record_mesh_pass(rec, self.pipelines, self.draws)
