"""Where each instance's lightmap lies on the atlas pages (no scene imports: the scene
data holds a layout)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class InstancePlacement:
    """Where one instance's lightmap lies: page and texel rectangle (gutter excluded)."""

    instance: int
    page: int
    x: int
    y: int
    width: int
    height: int

    def scale_offset(self, page_size: int) -> tuple[float, float, float, float]:
        """(sx, sy, ox, oy): page UV = mesh lightmap UV * (sx, sy) + (ox, oy)."""
        p = float(page_size)
        return (self.width / p, self.height / p, self.x / p, self.y / p)


@dataclass(frozen=True)
class LightmapLayout:
    page_size: int
    pages: int
    # one per instance of the scene; None for an instance with no surface area
    placements: tuple[InstancePlacement | None, ...]

    def texels_per_page(self) -> tuple[int, ...]:
        counts = [0] * self.pages
        for p in self.placements:
            if p is not None:
                counts[p.page] += p.width * p.height
        return tuple(counts)
