"""Scene textures: mip generation, BC7/BC5 compression, a KTX2 cache and GPU upload.

The CPU side (everything but ``upload``) needs no Vulkan loader, so preparation can run
in worker processes; ``upload_texture`` and ``supports_format`` load the RHI on first use.
"""

from __future__ import annotations

from typing import Any

from himalaya.scene.textures.cache import (
    CACHE_VERSION,
    PreparedTexture,
    cache_key,
    default_cache_dir,
    prepare_texture,
    prepare_textures,
)
from himalaya.scene.textures.compress import TextureUsage, texture_format
from himalaya.scene.textures.mips import generate_mips, mip_count
from himalaya.scene.textures.slots import (
    ImageUse,
    image_uses,
    prepare_scene_textures,
    slot_usage,
)

__all__ = [
    "CACHE_VERSION",
    "ImageUse",
    "PreparedTexture",
    "TextureUsage",
    "cache_key",
    "default_cache_dir",
    "generate_mips",
    "image_uses",
    "mip_count",
    "prepare_scene_textures",
    "prepare_texture",
    "prepare_textures",
    "slot_usage",
    "supports_compression",
    "supports_format",
    "texture_format",
    "upload_texture",
]

_GPU_NAMES = ("supports_compression", "supports_format", "upload_texture")


def __getattr__(name: str) -> Any:
    if name in _GPU_NAMES:
        from himalaya.scene.textures import upload

        return getattr(upload, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
