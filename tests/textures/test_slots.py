"""Which material slot needs which kind of texture, and one image serving several."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.scene.scene_data import (
    TEXTURE_SLOTS,
    ImageData,
    Material,
    SceneData,
    Texture,
    TextureRef,
)
from himalaya.scene.textures import ImageUse, image_uses, prepare_scene_textures, slot_usage


def test_slot_usages() -> None:
    assert {s: slot_usage(s) for s in TEXTURE_SLOTS} == {
        "base_color": ("color", True),
        "emissive": ("color", True),
        "metallic_roughness": ("data", False),
        "occlusion": ("data", False),
        "normal": ("normal", False),
    }
    with pytest.raises(ValueError, match="unknown texture slot 'albedo'"):
        slot_usage("albedo")


def _scene() -> SceneData:
    pixels = np.full((4, 4, 4), 200, np.uint8)
    images = [ImageData(f"img{i}", pixels.copy(), f"h{i}") for i in range(3)]
    # texture 0 and 1 both show image 0 (different samplers); texture 2 is image 1
    textures = [Texture(0), Texture(0), Texture(1), Texture(2)]
    materials = [
        Material(textures={"base_color": TextureRef(0), "occlusion": TextureRef(2),
                           "metallic_roughness": TextureRef(2)}),
        Material(textures={"emissive": TextureRef(1), "normal": TextureRef(3),
                           "occlusion": TextureRef(1)}),
    ]  # fmt: skip
    return SceneData(materials=materials, textures=textures, images=images)


def test_image_uses_split_an_image_by_need_and_merge_shared_ones() -> None:
    uses = image_uses(_scene())
    assert uses == {
        ImageUse(0, "color", True): [(0, "base_color"), (1, "emissive")],
        ImageUse(0, "data", False): [(1, "occlusion")],
        ImageUse(1, "data", False): [(0, "occlusion"), (0, "metallic_roughness")],
        ImageUse(2, "normal", False): [(1, "normal")],
    }


def test_prepare_scene_textures(tmp_path) -> None:
    out = prepare_scene_textures(_scene(), cache_dir=tmp_path, workers=1, progress=False)
    assert {u: p.format for u, p in out.items()} == {
        ImageUse(0, "color", True): "bc7_srgb",
        ImageUse(0, "data", False): "bc7",
        ImageUse(1, "data", False): "bc7",
        ImageUse(2, "normal", False): "bc5",
    }
    assert len(list(tmp_path.iterdir())) == 4
