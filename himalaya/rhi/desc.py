"""Descriptions of images and samplers: pure data, importable without a Vulkan loader."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from himalaya.rhi.formats import format_info

# VK_IMAGE_USAGE_TRANSFER_SRC_BIT | TRANSFER_DST_BIT | SAMPLED_BIT, spelled as a number
# so this module stays loader-free.
DEFAULT_IMAGE_USAGE = 0x1 | 0x2 | 0x4

Filter = Literal["linear", "nearest"]
Wrap = Literal["repeat", "clamp", "mirror", "border"]


@dataclass(frozen=True)
class ImageDesc:
    format: str
    width: int
    height: int
    depth: int = 1
    mips: int = 1
    layers: int = 1
    samples: int = 1
    usage: int = DEFAULT_IMAGE_USAGE
    cube: bool = False
    # two or more distinct queue families: concurrent sharing (used on both at once)
    queue_families: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        format_info(self.format)
        if min(self.width, self.height, self.depth, self.mips, self.layers, self.samples) < 1:
            raise ValueError(f"image dimensions must be positive: {self}")
        if self.usage == 0:
            raise ValueError("image usage flags must not be empty")
        if self.cube and (self.layers % 6 != 0 or self.width != self.height):
            raise ValueError("a cube image needs square faces and a multiple of 6 layers")
        if self.samples & (self.samples - 1):
            raise ValueError(f"sample count must be a power of two, got {self.samples}")
        max_mips = max(self.width, self.height, self.depth).bit_length()
        if self.mips > max_mips:
            raise ValueError(
                f"{self.mips} mips requested, a {self.width}x{self.height} image has {max_mips}"
            )

    def mip_size(self, mip: int) -> tuple[int, int, int]:
        return (max(1, self.width >> mip), max(1, self.height >> mip), max(1, self.depth >> mip))


@dataclass(frozen=True)
class SamplerDesc:
    min_filter: Filter = "linear"
    mag_filter: Filter = "linear"
    mip_filter: Filter = "linear"
    wrap_u: Wrap = "repeat"
    wrap_v: Wrap = "repeat"
    wrap_w: Wrap = "repeat"
    # 0 or 1 disables anisotropic filtering; clamped to the device limit
    anisotropy: float = 0.0
    # e.g. "GREATER_OR_EQUAL" for reverse-Z shadow maps; None: no comparison
    compare_op: str | None = None
    min_lod: float = 0.0
    max_lod: float = 1000.0
    mip_bias: float = 0.0
    border: Literal["transparent_black", "opaque_black", "opaque_white"] = "opaque_black"
