"""What the lightmap passes share: the page images' shape from the settings, and the
scene's lightmapped-draw table as push constants."""

from __future__ import annotations

import struct
from collections.abc import Mapping
from typing import Any

from himalaya.graph.pass_api import Pass
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.slots import ImageSpec, Size

# vertices, indices and table addresses; rows, triangles, page size, and one more word
PUSH = struct.Struct("<3Q4I")


def page_size(settings: Mapping[str, Any]) -> int:
    """The application puts the scene's lightmap layout into the settings (as it does the
    draw count), so images can be sized at compile time."""
    return max(1, int(settings.get("lightmap_page_size", 1024)))


def pages(settings: Mapping[str, Any]) -> int:
    return max(1, int(settings.get("lightmap_pages", 1)))


def page_image(fmt: str, settings: Mapping[str, Any]) -> ImageSpec:
    size = page_size(settings)
    return ImageSpec(fmt, Size.absolute(size, size), layers=pages(settings))


def defines(settings: Mapping[str, Any]) -> dict[str, str] | None:
    return {"LM_ARRAY": "1"} if pages(settings) > 1 else None


class LightmapDraws:
    """The GPU scene's lightmapped draws as the shaders reach them (device addresses)."""

    def __init__(self, scene: Any) -> None:
        table = None if scene is None else scene.lightmap_draws
        self.rows = 0 if table is None else len(table)
        self.triangles = 0 if table is None or not len(table) else int(
            table["first_triangle"][-1] + table["triangles"][-1])
        if self.rows:
            res = scene.ctx.resources
            self.addresses = (res.buffer(scene.vertex_buffer).address,
                              res.buffer(scene.index_buffer).address,
                              res.buffer(scene.lightmap_buffer).address)
        else:
            self.addresses = (0, 0, 0)

    def push(self, page_size: int, last: int) -> bytes:
        return PUSH.pack(*self.addresses, self.rows, self.triangles, page_size, last)


class PageComputePass(Pass):
    """A compute pass over every texel of every page (8 x 8 groups, z the page), its
    shader named by ``shader``; with ``draws`` its push constants reach the scene's
    lightmapped draws."""

    kind = "compute"
    requires = ("lightmap_uvs",)
    shader = ""
    draws_needed = True

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute(self.shader, defines=defines(setup.settings),
                                      push_constant_size=PUSH.size if self.draws_needed else 0)
        self.draws = LightmapDraws(setup.scene)
        self.size = page_size(setup.settings)
        self.pages = pages(setup.settings)

    def dispatch_pages(self, rec: PassRecording, mode: int = 0) -> None:
        rec.bind(self.pipeline)
        if self.draws_needed:
            rec.push_constants(self.pipeline, self.draws.push(self.size, mode))
        groups = -(-self.size // 8)
        rec.dispatch(groups, groups, self.pages)
