"""Float64 references for tests/ibl/test_prefilter_lobe.py, written from the math and
sharing no code with the renderer: an analytic environment of smooth coloured lobes on a
sky gradient, and the split-sum prefiltered GGX lobe over it.

With N = V = R (Karis 2013) the prefiltered radiance of perceptual roughness r is

    P(R, r) = int L(l) D(h) (R.l)+ dl / int D(h) (R.l)+ dl,   h = normalize(l + R),

where D is GGX with alpha = max(r, 0.045)^2 (brdf.glsl's perceptual_to_alpha, written
again here). Since h lies halfway between R and l, R.h = cos(theta / 2) for l at angle
theta from R, so D depends on theta alone: the integral is a midpoint rule over a polar
grid around R, fine in theta (the lobe at r = 0.25 is a few degrees wide).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_PERCEPTUAL_ROUGHNESS = 0.045


@dataclass(frozen=True)
class Lobe:
    """Radiance colour * exp((d.axis - 1) / width^2): a bump of angular radius ~width."""

    axis: tuple[float, float, float]
    width: float  # radians
    color: tuple[float, float, float]

    def unit_axis(self) -> np.ndarray:
        a = np.asarray(self.axis, np.float64)
        return a / np.linalg.norm(a)


# a broad warm lobe, two mid-sized coloured ones and a small bright one; smooth enough
# for a 256 x 128 equirect and a 64^2 cube to resolve, different enough in size that
# every prefiltered mip blurs one of them visibly more than the mip before
LOBES = (
    Lobe((0.6, 0.45, -0.65), np.radians(28.0), (3.0, 1.8, 0.8)),
    Lobe((-0.7, 0.2, 0.3), np.radians(12.0), (0.3, 5.0, 1.2)),
    Lobe((0.1, -0.3, 0.95), np.radians(12.0), (0.6, 0.8, 6.0)),
    Lobe((-0.2, 0.85, -0.45), np.radians(6.0), (24.0, 18.0, 12.0)),
)


def radiance(d: np.ndarray) -> np.ndarray:
    """(..., 3) linear RGB radiance of unit directions (..., 3)."""
    d = np.asarray(d, np.float64)
    sky = 0.08 + 0.3 * (0.5 + 0.5 * d[..., 1:2])  # brighter towards +Y
    out = sky * np.array([0.6, 0.8, 1.0])
    for lobe in LOBES:
        out = out + np.asarray(lobe.color) * np.exp((d @ lobe.unit_axis() - 1.0)
                                                    / lobe.width**2)[..., None]
    return out


def equirect_direction(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The equirect convention of himalaya.scene.environment, spelled out again:
    phi = 2 pi (u - 1/2) turns from -Z towards +X, theta = pi v from +Y."""
    phi, theta = 2 * np.pi * (u - 0.5), np.pi * v
    return np.stack([np.sin(theta) * np.sin(phi), np.cos(theta),
                     -np.sin(theta) * np.cos(phi)], -1)


def equirect(width: int, height: int) -> np.ndarray:
    """(height, width, 3) float32: the radiance at each texel centre."""
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    uu, vv = np.meshgrid(u, v)
    return radiance(equirect_direction(uu, vv)).astype(np.float32)


def alpha(perceptual_roughness: float) -> float:
    r = min(max(perceptual_roughness, MIN_PERCEPTUAL_ROUGHNESS), 1.0)
    return r * r


def ggx_d(cos_h: np.ndarray, a: float) -> np.ndarray:
    a2 = a * a
    return a2 / (np.pi * (cos_h * cos_h * (a2 - 1.0) + 1.0) ** 2)


def basis(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing r to an orthonormal basis."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(r[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t = np.cross(r, helper)
    t /= np.linalg.norm(t)
    return t, np.cross(r, t)


def prefiltered(r_dir: np.ndarray, perceptual_roughness: float, n_theta: int = 1024,
                n_phi: int = 128) -> np.ndarray:
    """P(R, r) above, (3,) RGB; r = 0 is the mirror, L(R) itself."""
    r_dir = np.asarray(r_dir, np.float64)
    r_dir = r_dir / np.linalg.norm(r_dir)
    if perceptual_roughness <= 0.0:
        return radiance(r_dir)
    a = alpha(perceptual_roughness)
    theta = (np.arange(n_theta) + 0.5) / n_theta * (np.pi / 2)  # R.l > 0
    phi = (np.arange(n_phi) + 0.5) / n_phi * (2 * np.pi)
    # D(h) (R.l) and the polar grid's sin(theta)
    weight = ggx_d(np.cos(theta / 2), a) * np.cos(theta) * np.sin(theta)
    t, b = basis(r_dir)
    st, ct = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    l_dir = (ct * r_dir + st * (np.cos(phi)[None, :, None] * t
                                + np.sin(phi)[None, :, None] * b))
    mean_over_phi = radiance(l_dir).mean(axis=1)  # (n_theta, 3)
    return (weight[:, None] * mean_over_phi).sum(axis=0) / weight.sum()


def lod_blend(lobes: np.ndarray, lod: float) -> np.ndarray:
    """What a chain of mips holding ``lobes`` (mips, ...) returns at ``lod`` with linear
    filtering between mips: the two neighbouring mips blended by lod's fraction."""
    mips = len(lobes)
    lod = min(max(lod, 0.0), mips - 1.0)
    lo = min(int(np.floor(lod)), mips - 2)
    t = lod - lo
    return (1.0 - t) * lobes[lo] + t * lobes[lo + 1]
