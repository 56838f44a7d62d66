"""What the path tracer's images mean for the CLI: rejected-sample counts, the
denoised result, and a CPU tonemap matching the tonemap pass for denoised PNGs."""

from __future__ import annotations

import numpy as np


def rejected_samples(radiance: np.ndarray, samples: int) -> int:
    """The radiance image's alpha counts the accepted samples of each pixel."""
    h, w = radiance.shape[:2]
    # summed in float64: a float32 sum over a 720p frame at 1024 spp steps by 64
    return round(samples * w * h - float(radiance[..., 3].sum(dtype=np.float64)))


def aces_fitted(c: np.ndarray) -> np.ndarray:
    """Hill's ACES fit, as shaders/common/color.glsl (rows of its column-major mats)."""
    m_in = np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566],
                     [0.02840, 0.13383, 0.83777]])
    m_out = np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605],
                      [-0.00327, -0.07276, 1.07602]])
    v = np.clip(c @ m_in.T, -1e8, 1e8)
    a = v * (v + 0.0245786) - 0.000090537
    b = v * (0.983729 * v + 0.4329510) + 0.238081
    return np.clip((a / b) @ m_out.T, 0.0, 1.0)


def display(radiance: np.ndarray, exposure_scale: float, operator: str = "aces") -> np.ndarray:
    """Linear radiance to an 8-bit sRGB image, like the tonemap pass."""
    c = np.clip(np.nan_to_num(radiance[..., :3], nan=0.0), 0.0, 65504.0) * exposure_scale
    mapped = aces_fitted(c) if operator == "aces" else np.clip(c, 0.0, 1.0)
    srgb = np.where(mapped <= 0.0031308, mapped * 12.92, 1.055 * mapped ** (1 / 2.4) - 0.055)
    out = np.empty((*c.shape[:2], 4), np.uint8)
    out[..., :3] = (srgb * 255.0 + 0.5).astype(np.uint8)
    out[..., 3] = 255
    return out
