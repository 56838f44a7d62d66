"""Mip chains of 8-bit RGBA images, filtered in linear light.

Each level is a box filter of the one above it over the exact footprint of its texels:
2x2 texels for even sizes, and for an odd size ``2m + 1`` three texels per output with
weights ``(m - i, m, i + 1) / (2m + 1)``, so that the last row and column count as much
as the others. The chain is carried in float32 and only each level's output is rounded,
so rounding errors do not compound down the chain.
"""

from __future__ import annotations

import numpy as np


def mip_count(width: int, height: int) -> int:
    """Levels of a full chain down to 1x1."""
    return max(width, height).bit_length()


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """sRGB-encoded values in [0, 1] -> linear light (IEC 61966-2-1)."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


_SRGB_DECODE = srgb_to_linear(np.arange(256) / 255.0).astype(np.float32)


def _to_unorm8(x: np.ndarray) -> np.ndarray:
    return np.rint(np.clip(x, 0.0, 1.0) * 255.0).astype(np.uint8)


def _decode(pixels: np.ndarray, srgb: bool, normal_map: bool) -> np.ndarray:
    out = pixels.astype(np.float32) * np.float32(1.0 / 255.0)
    if normal_map:
        out[..., :3] = out[..., :3] * 2.0 - 1.0
    elif srgb:
        out[..., :3] = _SRGB_DECODE[pixels[..., :3]]
    return out


def _encode(level: np.ndarray, srgb: bool, normal_map: bool) -> np.ndarray:
    out = np.empty(level.shape, np.uint8)
    rgb = level[..., :3]
    if normal_map:
        rgb = rgb * 0.5 + 0.5
    elif srgb:
        rgb = linear_to_srgb(rgb)
    out[..., :3] = _to_unorm8(rgb)
    out[..., 3] = _to_unorm8(level[..., 3])
    return out


def _renormalize(level: np.ndarray) -> np.ndarray:
    xyz = level[..., :3]
    length = np.sqrt(np.einsum("...i,...i->...", xyz, xyz))[..., None]
    # texels whose normals cancel out (a sharp crease) have no direction left: face up
    degenerate = length < 1e-6
    xyz = np.where(degenerate, np.float32(0.0), xyz / np.maximum(length, 1e-6))
    xyz[..., 2:3] = np.where(degenerate, np.float32(1.0), xyz[..., 2:3])
    level[..., :3] = xyz
    return level


def _halve(a: np.ndarray, axis: int) -> np.ndarray:
    n = a.shape[axis]
    if n == 1:
        return a
    a = np.moveaxis(a, axis, 0)
    m = n // 2
    if n % 2 == 0:
        out = (a[0::2] + a[1::2]) * np.float32(0.5)
    else:
        i = np.arange(m, dtype=np.float32).reshape((m,) + (1,) * (a.ndim - 1))
        w0, w1, w2 = (m - i) / n, np.float32(m / n), (i + 1) / n
        out = w0 * a[0 : 2 * m : 2] + w1 * a[1 : 2 * m : 2] + w2 * a[2::2]
    return np.moveaxis(out.astype(np.float32, copy=False), 0, axis)


def generate_mips(pixels: np.ndarray, *, srgb: bool, normal_map: bool) -> list[np.ndarray]:
    """Every level from ``pixels`` (level 0, returned as given) down to 1x1.

    ``srgb``: the RGB channels are sRGB-encoded; they are averaged as linear light and
    encoded back. Alpha is always averaged as stored. ``normal_map``: RGB holds a
    tangent-space normal in [0, 255] -> [-1, 1]; averages are renormalized.
    """
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] != 4:
        raise ValueError(f"expected (H, W, 4) uint8 pixels, got {pixels.shape} {pixels.dtype}")
    if srgb and normal_map:
        raise ValueError("a normal map holds vectors, not sRGB colours")
    levels = [pixels]
    work = _decode(pixels, srgb, normal_map)
    while work.shape[0] > 1 or work.shape[1] > 1:
        work = _halve(_halve(work, 0), 1)
        if normal_map:
            work = _renormalize(work)
        levels.append(_encode(work, srgb, normal_map))
    return levels
