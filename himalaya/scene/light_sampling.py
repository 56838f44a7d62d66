"""Tables for sampling light in proportion to its power, for the path tracer's
next-event estimation: the environment by luminance x sin(theta), emissive triangles by
emitted power. Pure numpy; the GPU reads them from storage buffers.

Environment: with f(u, v) = luminance(u, v) sin(pi v) over the equirect, a texel (i, j)
is chosen with probability f_ij / sum(f) (marginal CDF over rows, conditional CDF over
columns), a point uniformly inside it, and the direction's solid-angle pdf is

    pdf(w) = (f_ij / sum f) * W * H / (2 pi^2 sin(theta))   =  L_ij W H / (2 pi^2 sum f)

so it needs no sin(theta) at the poles. The equirect convention is environment.py's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from himalaya.scene.environment import LUMINANCE, equirect_to_direction


@dataclass(frozen=True)
class EnvironmentTable:
    width: int
    height: int
    marginal_cdf: np.ndarray  # (H + 1,) float32, rows, 0 ... 1
    conditional_cdf: np.ndarray  # (H, W + 1) float32, columns of each row, 0 ... 1
    pdf_scale: float  # pdf(w) = luminance_texel * pdf_scale
    total: float  # sum of luminance x sin(theta): 0 for a black environment

    def pdf(self, direction: np.ndarray, equirect: np.ndarray) -> np.ndarray:
        """Solid-angle pdf of directions (..., 3); the reference for the GPU sampler."""
        d = np.asarray(direction, np.float64)
        u = (0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * np.pi)) % 1.0
        v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
        j = np.minimum((u * self.width).astype(int), self.width - 1)
        i = np.minimum((v * self.height).astype(int), self.height - 1)
        return luminance(equirect)[i, j] * self.pdf_scale

    def sample(self, xi: np.ndarray) -> np.ndarray:
        """Directions (..., 3) for uniform samples xi (..., 2) in [0, 1): the reference
        for the GPU sampler."""
        xi = np.asarray(xi, np.float64)
        flat = xi.reshape(-1, 2)
        i = np.clip(np.searchsorted(self.marginal_cdf, flat[:, 0], side="right") - 1,
                    0, self.height - 1)
        j = np.array([np.searchsorted(self.conditional_cdf[r], x, side="right") - 1
                      for r, x in zip(i, flat[:, 1], strict=True)], dtype=np.int64)
        j = np.clip(j, 0, self.width - 1)
        u = (j + 0.5) / self.width
        v = (i + 0.5) / self.height
        return equirect_to_direction(u, v).reshape(*xi.shape[:-1], 3)


def luminance(rgb: np.ndarray) -> np.ndarray:
    return np.asarray(rgb[..., :3], np.float64) @ np.asarray(LUMINANCE, np.float64)


def environment_table(equirect: np.ndarray) -> EnvironmentTable:
    h, w = equirect.shape[:2]
    lum = np.nan_to_num(luminance(equirect), nan=0.0, posinf=0.0, neginf=0.0).clip(min=0.0)
    sin_theta = np.sin(np.pi * (np.arange(h) + 0.5) / h)
    f = lum * sin_theta[:, None]
    row_sums = f.sum(axis=1)
    total = float(row_sums.sum())
    marginal = np.zeros(h + 1)
    conditional = np.zeros((h, w + 1))
    if total > 0.0:
        marginal[1:] = np.cumsum(row_sums) / total
        for i in np.nonzero(row_sums > 0.0)[0]:
            conditional[i, 1:] = np.cumsum(f[i]) / row_sums[i]
        marginal[-1] = 1.0
    # rows of zero weight are never chosen; give them a uniform CDF so lookups stay defined
    empty = row_sums <= 0.0
    conditional[empty, 1:] = np.arange(1, w + 1) / w
    conditional[:, -1] = 1.0
    scale = w * h / (2.0 * np.pi**2 * total) if total > 0.0 else 0.0
    return EnvironmentTable(w, h, marginal.astype(np.float32), conditional.astype(np.float32),
                            scale, total)


@dataclass(frozen=True)
class EmitterTable:
    """Emissive triangles: world-space vertices, radiance and a power CDF."""

    vertices: np.ndarray  # (N, 3, 3) float32, world space
    radiance: np.ndarray  # (N, 3) float32, the emissive factor (textures not included)
    cdf: np.ndarray  # (N + 1,) float32
    total_power: float  # sum of luminance(radiance) x area x pi

    @property
    def count(self) -> int:
        return len(self.vertices)


def emitter_table(scene: object) -> EmitterTable:
    """Every triangle of every instance whose material emits a constant radiance (the
    emissive factor, no texture), chosen by power: luminance x area x pi. Textured
    emitters are left to BSDF sampling, where their MIS weight is then 1."""
    tris, rad = [], []
    for inst in scene.instances:  # type: ignore[attr-defined]
        model = np.asarray(inst.transform, np.float64)
        for prim in scene.meshes[inst.mesh].primitives:  # type: ignore[attr-defined]
            if prim.material < 0:
                continue
            material = scene.materials[prim.material]  # type: ignore[attr-defined]
            emissive = np.asarray(material.emissive)
            # textured emission varies over the triangle: found by BSDF sampling only
            if not (emissive > 0.0).any() or "emissive" in material.textures:
                continue
            world = prim.positions.astype(np.float64) @ model[:3, :3].T + model[:3, 3]
            t = world[prim.indices.reshape(-1, 3)]
            tris.append(t)
            rad.append(np.broadcast_to(emissive, (len(t), 3)))
    if not tris:
        return EmitterTable(np.zeros((0, 3, 3), np.float32), np.zeros((0, 3), np.float32),
                            np.zeros(1, np.float32), 0.0)
    v = np.concatenate(tris)
    r = np.concatenate(rad)
    area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
    power = luminance(r) * area * np.pi
    total = float(power.sum())
    cdf = np.zeros(len(v) + 1)
    if total > 0.0:
        cdf[1:] = np.cumsum(power) / total
        cdf[-1] = 1.0
    return EmitterTable(v.astype(np.float32), r.astype(np.float32), cdf.astype(np.float32),
                        total)
