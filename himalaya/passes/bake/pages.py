"""What the lightmap passes share: the page images' shape from the settings, and the
scene's lightmapped-draw table as push constants."""

from __future__ import annotations

import struct
from collections.abc import Mapping
from typing import Any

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
