"""The depth pyramid (Hi-Z) of the screen-space effects: linear view depth in one mip chain.

Mip 0 is the resolved depth turned into metres along the view axis (background: a depth
far beyond any scene, ``BACKGROUND_DEPTH``). Each further mip keeps two depths of the
texels it covers (odd sizes included): in r the nearest, so a ray marched on a coarse mip
never steps over an occluder; in g their harmonic mean, which for a plane in perspective
lies exactly on the plane at the texel's centre, so GTAO's far samples of an open floor
see no false horizon. Wire the first pass's ``depth`` to the resolved depth and ``dst`` to
``hiz@mip0``, the rest ``src: hiz@mip{m - 1}`` to ``dst: hiz@mip{m}`` (``repeat:``); the
pipeline file gives the chain its mip count (``resources: {hiz: {mips: 5}}``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Size, Slot, sampled, storage_write

# what a pixel without geometry holds: far enough to occlude nothing, small enough that its
# square stays finite in float32 (shaders/screen/view_depth.glsl says the same)
BACKGROUND_DEPTH = 1.0e8
PYRAMID_FORMAT = "rg32f"  # r: nearest depth, g: harmonic mean depth (metres)


@register_pass("depth_pyramid")
class DepthPyramid(Pass):
    """One level of the pyramid: from ``depth`` (reverse-Z, r32f) to mip 0, or from the
    level above (``src``) to the next. Exactly one of the two is wired."""

    kind = "compute"

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            sampled("depth", optional=True, sampler="nearest_clamp"),
            sampled("src", optional=True, sampler="nearest_clamp"),
            storage_write("dst", ImageSpec(PYRAMID_FORMAT, Size.relative(1.0))),
        ]

    def setup(self, setup: PassSetup) -> None:
        if setup.wired("depth") == setup.wired("src"):
            raise ValueError(
                f"pass '{self.name}' ({self.type_name}): wire 'depth' (the resolved depth, "
                "for mip 0) or 'src' (the level above), not both or neither")
        mode = "LINEARIZE" if setup.wired("depth") else "REDUCE"
        self.pipeline = setup.compute("screen/depth_pyramid.comp", defines={mode: "1"})

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("dst", local=(8, 8))
