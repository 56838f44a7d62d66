"""Mip chains: sizes, exact box weights for odd sizes, linear-light sRGB filtering and
unit-length normal-map mips."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.scene.textures.mips import (
    generate_mips,
    linear_to_srgb,
    mip_count,
    srgb_to_linear,
)


def _image(h: int, w: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)


@pytest.mark.parametrize(
    ("h", "w", "sizes"),
    [
        (8, 8, [(8, 8), (4, 4), (2, 2), (1, 1)]),
        (7, 5, [(7, 5), (3, 2), (1, 1)]),
        (1, 9, [(1, 9), (1, 4), (1, 2), (1, 1)]),
        (16, 3, [(16, 3), (8, 1), (4, 1), (2, 1), (1, 1)]),
        (1, 1, [(1, 1)]),
    ],
)
def test_chain_sizes(h: int, w: int, sizes: list[tuple[int, int]]) -> None:
    levels = generate_mips(_image(h, w), srgb=False, normal_map=False)
    assert [lv.shape for lv in levels] == [(*s, 4) for s in sizes]
    assert len(levels) == mip_count(w, h)
    assert all(lv.dtype == np.uint8 for lv in levels)


def test_level_zero_is_the_input() -> None:
    img = _image(4, 6)
    assert generate_mips(img, srgb=True, normal_map=False)[0] is img


def test_odd_sizes_weight_every_texel_by_its_footprint() -> None:
    # 5 texels -> 2: each output covers 2.5 input texels, the middle one is shared
    row = np.zeros((1, 5, 4), np.uint8)
    row[0, :, 0] = [0, 50, 100, 150, 250]
    row[..., 3] = 255
    mip1 = generate_mips(row, srgb=False, normal_map=False)[1]
    expected = [(2 * 0 + 2 * 50 + 1 * 100) / 5, (1 * 100 + 2 * 150 + 2 * 250) / 5]
    np.testing.assert_array_equal(mip1[0, :, 0], np.rint(expected))
    # 3 -> 1: a plain average of all three, in both directions
    col = np.zeros((3, 3, 4), np.uint8)
    col[..., 1] = np.arange(9).reshape(3, 3) * 30
    assert generate_mips(col, srgb=False, normal_map=False)[1][0, 0, 1] == 120


@pytest.mark.parametrize("srgb", [False, True])
def test_constant_images_stay_constant_at_every_size(srgb: bool) -> None:
    img = np.empty((13, 7, 4), np.uint8)
    img[...] = (200, 31, 77, 128)
    for level in generate_mips(img, srgb=srgb, normal_map=False):
        assert (level == img[0, 0]).all()


def test_srgb_checkerboard_averages_light_not_code_values() -> None:
    checker = np.zeros((8, 8, 4), np.uint8)
    checker[(np.indices((8, 8)).sum(axis=0) % 2) == 0] = (255, 255, 255, 255)
    srgb = generate_mips(checker, srgb=True, normal_map=False)
    linear = generate_mips(checker, srgb=False, normal_map=False)
    # half the light of white is sRGB 0.735 -> 188, not the code-value mean 128
    assert (srgb[1][..., :3] == 188).all() and (srgb[-1][..., :3] == 188).all()
    assert (linear[1][..., :3] == 128).all()
    # alpha is coverage, averaged as stored even in an sRGB texture
    assert (srgb[1][..., 3] == 128).all()


def test_srgb_transfer_functions_invert() -> None:
    x = np.linspace(0.0, 1.0, 1001)
    np.testing.assert_allclose(linear_to_srgb(srgb_to_linear(x)), x, atol=1e-12)
    assert abs(float(srgb_to_linear(np.array(0.5))) - 0.21404) < 1e-5


def _normals(level: np.ndarray) -> np.ndarray:
    return level[..., :3].astype(np.float64) / 255.0 * 2.0 - 1.0


def test_normal_map_mips_stay_unit_length() -> None:
    rng = np.random.default_rng(3)
    n = rng.normal(size=(37, 22, 3))
    n[..., 2] = np.abs(n[..., 2]) + 0.2  # tangent-space normals face out of the surface
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    img = np.empty((37, 22, 4), np.uint8)
    img[..., :3] = np.rint((n * 0.5 + 0.5) * 255)
    img[..., 3] = 255
    levels = generate_mips(img, srgb=False, normal_map=True)
    for level in levels[1:]:
        length = np.linalg.norm(_normals(level), axis=-1)
        # 8-bit quantization moves a unit vector by at most ~sqrt(3)/255
        assert np.abs(length - 1.0).max() < 0.01


def test_normals_that_cancel_out_face_up() -> None:
    img = np.zeros((1, 2, 4), np.uint8)
    # 8-bit codes are symmetric about 127.5: these two are exact opposites
    img[0, 0] = (255, 128, 128, 255)
    img[0, 1] = (0, 127, 127, 255)
    mip = generate_mips(img, srgb=False, normal_map=True)[1]
    np.testing.assert_array_equal(mip[0, 0], (128, 128, 255, 255))


def test_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="uint8"):
        generate_mips(np.zeros((4, 4, 3), np.uint8), srgb=False, normal_map=False)
    with pytest.raises(ValueError, match="uint8"):
        generate_mips(np.zeros((4, 4, 4), np.float32), srgb=False, normal_map=False)
    with pytest.raises(ValueError, match="normal map"):
        generate_mips(np.zeros((4, 4, 4), np.uint8), srgb=True, normal_map=True)
