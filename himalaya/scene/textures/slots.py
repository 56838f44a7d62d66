"""What each glTF material texture slot needs from its image.

One image can serve several slots with different needs (a texture used both as base
colour and as occlusion must be decoded as sRGB in one and linear in the other), so
images are prepared per (image, usage, srgb) request, not per image.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from himalaya.scene.scene_data import SRGB_SLOTS, TEXTURE_SLOTS, SceneData, TextureSlot
from himalaya.scene.textures.cache import PreparedTexture, prepare_textures
from himalaya.scene.textures.compress import TextureUsage

_SLOT_USAGE: dict[str, TextureUsage] = {
    "base_color": "color",
    "emissive": "color",
    "metallic_roughness": "data",
    "occlusion": "data",
    "normal": "normal",
}


def slot_usage(slot: TextureSlot | str) -> tuple[TextureUsage, bool]:
    """(usage, srgb) of a material texture slot."""
    if slot not in _SLOT_USAGE:
        raise ValueError(f"unknown texture slot '{slot}' (known: {', '.join(TEXTURE_SLOTS)})")
    return _SLOT_USAGE[slot], slot in SRGB_SLOTS


@dataclass(frozen=True, order=True)
class ImageUse:
    image: int  # index into SceneData.images
    usage: TextureUsage
    srgb: bool


def image_uses(scene: SceneData) -> dict[ImageUse, list[tuple[int, str]]]:
    """Every distinct way the scene's materials use an image, sorted, each with the
    (material index, slot) pairs that use it that way."""
    uses: dict[ImageUse, list[tuple[int, str]]] = {}
    for m, material in enumerate(scene.materials):
        for slot, ref in material.textures.items():
            usage, srgb = slot_usage(slot)
            use = ImageUse(scene.textures[ref.texture].image, usage, srgb)
            uses.setdefault(use, []).append((m, slot))
    return dict(sorted(uses.items()))


def prepare_scene_textures(
    scene: SceneData,
    *,
    compress: bool = True,
    cache_dir: Path | None = None,
    workers: int = 2,
    progress: bool = True,
) -> dict[ImageUse, PreparedTexture]:
    uses = list(image_uses(scene))
    prepared = prepare_textures(
        [(scene.images[u.image], u.usage, u.srgb) for u in uses],
        compress=compress,
        cache_dir=cache_dir,
        workers=workers,
        progress=progress,
    )
    return dict(zip(uses, prepared, strict=True))
