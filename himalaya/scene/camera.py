"""Cameras: reverse-Z projections (near = 1, far = 0), views, and framing a scene.

Matrices here are in row-by-column notation acting on column vectors (p' = M @ p); the
executor transposes them for GLSL. Clip space is Vulkan's: y down, depth in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from himalaya.scene.scene_data import Camera, SceneData


def perspective(yfov: float, aspect: float, near: float, far: float | None = None) -> np.ndarray:
    """Reverse-Z perspective; ``far=None`` gives the infinite projection."""
    f = 1.0 / np.tan(yfov / 2.0)
    p = np.zeros((4, 4))
    p[0, 0] = f / aspect
    p[1, 1] = -f  # Vulkan's y points down
    p[3, 2] = -1.0
    if far is None:
        p[2, 3] = near
    else:
        p[2, 2] = near / (far - near)
        p[2, 3] = near * far / (far - near)
    return p


def orthographic(xmag: float, ymag: float, near: float, far: float) -> np.ndarray:
    """Reverse-Z orthographic projection of the box |x| <= xmag, |y| <= ymag, -z in [near, far]."""
    p = np.zeros((4, 4))
    p[0, 0] = 1.0 / xmag
    p[1, 1] = -1.0 / ymag
    p[2, 2] = 1.0 / (far - near)
    p[2, 3] = far / (far - near)
    p[3, 3] = 1.0
    return p


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """World-to-view matrix of a camera at ``eye`` looking at ``target`` (view looks down -Z)."""
    eye = np.asarray(eye, float)
    forward = np.asarray(target, float) - eye
    forward /= max(np.linalg.norm(forward), 1e-12)
    up = np.array([0.0, 1.0, 0.0]) if up is None else np.asarray(up, float)
    if abs(np.dot(forward, up)) > 0.999:
        up = np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.999 else np.array([1.0, 0, 0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    v = np.eye(4)
    v[0, :3], v[1, :3], v[2, :3] = right, true_up, -forward
    v[:3, 3] = -v[:3, :3] @ eye
    return v


@dataclass(frozen=True)
class View:
    """A camera for one frame: matrices and the numbers shaders need."""

    view: np.ndarray
    proj: np.ndarray
    near: float
    far: float | None
    yfov: float
    orthographic: bool = False

    # A View does not change once made: derived matrices are computed once.
    @cached_property
    def inv_view(self) -> np.ndarray:
        return np.linalg.inv(self.view)

    @cached_property
    def inv_proj(self) -> np.ndarray:
        return np.linalg.inv(self.proj)

    @cached_property
    def position(self) -> np.ndarray:
        return self.inv_view[:3, 3]

    @cached_property
    def view_proj(self) -> np.ndarray:
        return self.proj @ self.view


def scene_view(camera: Camera, aspect: float) -> View:
    view = np.linalg.inv(camera.transform)
    if camera.type == "orthographic":
        far = camera.zfar if camera.zfar is not None else 1000.0
        return View(view, orthographic(camera.xmag, camera.ymag, camera.znear, far),
                    camera.znear, far, 0.0, orthographic=True)
    a = camera.aspect if camera.aspect else aspect
    return View(view, perspective(camera.yfov, a, camera.znear, camera.zfar),
                camera.znear, camera.zfar, camera.yfov)


def framing_view(scene: SceneData, aspect: float, yfov: float = np.radians(45.0)) -> View:
    """A perspective camera that sees the whole scene, from the front and a little above."""
    lo, hi = scene.bounds()
    centre = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
    fov = min(yfov, 2.0 * np.arctan(np.tan(yfov / 2.0) * aspect))
    distance = radius / np.sin(fov / 2.0)
    direction = np.array([0.0, 0.35, 1.0])
    direction /= np.linalg.norm(direction)
    eye = centre + direction * distance
    near = max(distance - radius, distance * 1e-3) * 0.5
    return View(look_at(eye, centre), perspective(yfov, aspect, near), near, None, yfov)
