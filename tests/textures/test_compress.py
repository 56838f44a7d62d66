"""BC7 and BC5 through etcpak, checked by decoding with texture2ddecoder."""

from __future__ import annotations

import numpy as np
import pytest
import texture2ddecoder

from himalaya.rhi.formats import format_info
from himalaya.scene.textures.compress import (
    compress_level,
    decompress_level,
    pad_to_blocks,
    texture_format,
)


def _smooth(h: int, w: int, alpha: bool = False) -> np.ndarray:
    # smooth at the scale of a 4x4 block: features tens of texels wide
    y, x = np.mgrid[0:h, 0:w] / 128.0
    img = np.empty((h, w, 4), np.uint8)
    img[..., 0] = np.rint(127.5 + 120 * np.sin(6.0 * x))
    img[..., 1] = np.rint(127.5 + 120 * np.cos(5.0 * y))
    img[..., 2] = np.rint(255 * x * y)
    img[..., 3] = np.rint(255 * (1 - x)) if alpha else 255
    return img


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(((a.astype(np.float64) - b) ** 2).mean())
    return 10 * np.log10(255.0**2 / max(mse, 1e-12))


def _decode_bgra(decoder, data: bytes, w: int, h: int) -> np.ndarray:
    pw, ph = -(-w // 4) * 4, -(-h // 4) * 4
    bgra = np.frombuffer(decoder(data, pw, ph), np.uint8).reshape(ph, pw, 4)
    return bgra[:h, :w, [2, 1, 0, 3]]


@pytest.mark.parametrize(("h", "w"), [(48, 64), (22, 30), (3, 5), (1, 1)])
def test_bc7_round_trip(h: int, w: int) -> None:
    img = _smooth(h, w, alpha=True)
    data = compress_level(img, "bc7", "data")
    assert len(data) == format_info("bc7").level_size(w, h) == -(-w // 4) * -(-h // 4) * 16
    out = _decode_bgra(texture2ddecoder.decode_bc7, data, w, h)
    assert _psnr(out, img) > 40.0


def test_bc7_colour_keeps_opaque_alpha_exact() -> None:
    img = _smooth(32, 32)
    data = compress_level(img, "bc7_srgb", "color")
    out = _decode_bgra(texture2ddecoder.decode_bc7, data, 32, 32)
    assert (out[..., 3] == 255).all()
    assert _psnr(out[..., :3], img[..., :3]) > 40.0


def test_bc5_keeps_red_and_green() -> None:
    img = _smooth(20, 36)
    data = compress_level(img, "bc5", "normal")
    assert len(data) == 9 * 5 * 16
    out = _decode_bgra(texture2ddecoder.decode_bc5, data, 36, 20)
    assert _psnr(out[..., :2], img[..., :2]) > 40.0


def test_bc5_decompression_rebuilds_z() -> None:
    n = np.array([0.3, -0.4, np.sqrt(1 - 0.25)])
    img = np.empty((4, 4, 4), np.uint8)
    img[...] = (*np.rint((n * 0.5 + 0.5) * 255), 255)
    out = decompress_level(compress_level(img, "bc5", "normal"), "bc5", 4, 4)
    decoded = out[..., :3].astype(np.float64) / 255 * 2 - 1
    np.testing.assert_allclose(decoded, np.broadcast_to(n, decoded.shape), atol=0.02)
    assert (out[..., 3] == 255).all()


def test_uncompressed_levels_are_the_texels() -> None:
    img = _smooth(3, 5)
    assert compress_level(img, "rgba8_srgb", "color") == img.tobytes()


def test_padding_repeats_the_edge() -> None:
    img = _smooth(5, 6)
    padded = pad_to_blocks(img)
    assert padded.shape == (8, 8, 4)
    assert (padded[5:, :6] == img[4]).all() and (padded[:, 6:] == padded[:, 5:6]).all()
    assert pad_to_blocks(_smooth(8, 4)).shape == (8, 4, 4)


@pytest.mark.parametrize(
    ("usage", "srgb", "compress", "fmt"),
    [
        ("color", True, True, "bc7_srgb"),
        ("color", False, True, "bc7"),
        ("data", False, True, "bc7"),
        ("normal", False, True, "bc5"),
        ("color", True, False, "rgba8_srgb"),
        ("data", False, False, "rgba8"),
        ("normal", False, False, "rgba8"),
    ],
)
def test_formats_by_usage(usage, srgb: bool, compress: bool, fmt: str) -> None:
    assert texture_format(usage, srgb, compress) == fmt


def test_bad_usages() -> None:
    with pytest.raises(ValueError, match="unknown texture usage 'albedo'"):
        texture_format("albedo", True, True)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="normal map"):
        texture_format("normal", True, True)
