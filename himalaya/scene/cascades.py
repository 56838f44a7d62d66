"""Cascaded shadow map fitting: practical splits, tight light-space boxes, texel snapping.

Pure numpy, no device: the CSM pass calls it every frame from the camera and the sun.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from himalaya.scene.camera import View, look_at, orthographic


@dataclass(frozen=True)
class Cascades:
    view_proj: np.ndarray  # (n, 4, 4) world -> light clip, reverse-Z orthographic
    splits: np.ndarray  # (n,) view-space far distance of each cascade


def practical_splits(near: float, far: float, count: int, blend: float) -> np.ndarray:
    """Far distance of each cascade: ``blend`` between logarithmic (1) and uniform (0)
    splits (Zhang et al., "Parallel-split shadow maps")."""
    i = np.arange(1, count + 1) / count
    log = near * (far / near) ** i
    uniform = near + (far - near) * i
    return blend * log + (1.0 - blend) * uniform


def _slice_corners(camera: View, d0: float, d1: float, aspect: float) -> np.ndarray:
    """World-space corners of the camera frustum between view distances d0 and d1."""
    inv_view = np.linalg.inv(camera.view)
    if camera.orthographic:
        sx, sy = 1.0 / camera.proj[0, 0], -1.0 / camera.proj[1, 1]
        xs, ys = np.array([sx, sx]), np.array([sy, sy])
    else:
        t = np.tan(camera.yfov / 2.0)
        xs, ys = np.array([d0, d1]) * t * aspect, np.array([d0, d1]) * t
    corners = []
    for k, d in enumerate((d0, d1)):
        for sx_ in (-1, 1):
            for sy_ in (-1, 1):
                corners.append(inv_view @ np.array([sx_ * xs[k], sy_ * ys[k], -d, 1.0]))
    return np.array(corners)[:, :3]


def fit_cascades(
    camera: View,
    aspect: float,
    light_direction: np.ndarray,
    scene_bounds: tuple[np.ndarray, np.ndarray],
    *,
    count: int,
    distance: float,
    split_blend: float,
    resolution: int,
) -> Cascades:
    """Light-space boxes around each cascade's frustum slice, snapped to whole shadow
    texels so that the map does not shimmer while the camera moves; depth range from the
    scene bounds so casters outside the slice still cast."""
    d = np.asarray(light_direction, float)
    d /= max(np.linalg.norm(d), 1e-12)
    near = max(camera.near, 1e-3)
    far = max(min(distance, camera.far or distance), near * 1.01)
    splits = practical_splits(near, far, count, split_blend)
    lo, hi = scene_bounds
    centre = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
    light_view = look_at(centre - d * radius * 2.0, centre)
    scene_corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0])
                              for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    scene_ls = (light_view @ scene_corners.T).T[:, :3]
    matrices = []
    start = near
    for end in splits:
        corners = _slice_corners(camera, start, end, aspect)
        ls = (light_view[:3, :3] @ corners.T).T + light_view[:3, 3]
        mn, mx = ls.min(axis=0), ls.max(axis=0)
        # a square box of the slice's largest extent, snapped to texels: besides a 2%
        # margin it has room for the snap, which moves its centre by up to one texel
        # (2 / resolution of its width), so that the slice stays inside at any resolution
        extent = max(mx[0] - mn[0], mx[1] - mn[1]) * 0.5 * 1.02 / (1.0 - 2.0 / resolution)
        texel = 2.0 * extent / resolution
        cx = np.floor((mn[0] + mx[0]) * 0.5 / texel) * texel
        cy = np.floor((mn[1] + mx[1]) * 0.5 / texel) * texel
        # the light looks down -Z: depth is -z; include every scene caster toward the light
        z_near = max(float(-scene_ls[:, 2].max()) - 1e-3, 1e-4)
        z_far = float(-min(scene_ls[:, 2].min(), mn[2])) + 1e-3
        shift = np.eye(4)
        shift[0, 3], shift[1, 3] = -cx, -cy
        proj = orthographic(extent, extent, z_near, max(z_far, z_near + 1e-3))
        matrices.append(proj @ shift @ light_view)
        start = end
    return Cascades(np.array(matrices), splits)
