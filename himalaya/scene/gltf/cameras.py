"""glTF cameras placed at their node's world transform."""

from __future__ import annotations

import numpy as np
import pygltflib

from himalaya.scene.gltf.errors import SceneError, element, label, lookup
from himalaya.scene.gltf.values import number
from himalaya.scene.scene_data import Camera


def read_camera(gltf: pygltflib.GLTF2, index: object, owner: str,
                world: np.ndarray) -> Camera:
    cam = lookup(gltf.cameras, index, "camera", owner, "camera")
    what = label("camera", index, cam.name)
    with element(what):
        if np.linalg.norm(world[:3, :3], axis=0).min() < 1e-12:
            raise SceneError(f"{what}: its node's transform scales an axis to zero, so the "
                             "camera has no orientation")
        transform = _rigid(world)
        if cam.type == "perspective" and cam.perspective is not None:
            p = cam.perspective
            yfov = number(p.yfov, np.nan, what, "perspective.yfov")
            znear = number(p.znear, np.nan, what, "perspective.znear")
            zfar = None if p.zfar is None else number(p.zfar, 0.0, what, "perspective.zfar")
            aspect = (None if p.aspectRatio is None
                      else number(p.aspectRatio, 0.0, what, "perspective.aspectRatio"))
            if not (0.0 < yfov < np.pi) or not znear > 0.0:
                raise SceneError(f"{what}: needs 0 < yfov < pi and znear > 0 "
                                 f"(yfov {p.yfov}, znear {p.znear})")
            if (zfar is not None and zfar <= znear) or (aspect is not None and aspect <= 0):
                raise SceneError(f"{what}: needs zfar > znear and aspectRatio > 0")
            return Camera(name=cam.name or "", type="perspective", transform=transform,
                          yfov=yfov, aspect=aspect, znear=znear, zfar=zfar)
        if cam.type == "orthographic" and cam.orthographic is not None:
            o = cam.orthographic
            xmag = number(o.xmag, np.nan, what, "orthographic.xmag")
            ymag = number(o.ymag, np.nan, what, "orthographic.ymag")
            znear = number(o.znear, np.nan, what, "orthographic.znear")
            zfar = number(o.zfar, np.nan, what, "orthographic.zfar")
            if not (xmag != 0.0 and ymag != 0.0 and 0.0 <= znear < zfar):
                raise SceneError(f"{what}: needs non-zero xmag/ymag and 0 <= znear < zfar")
            return Camera(name=cam.name or "", type="orthographic", transform=transform,
                          znear=znear, zfar=zfar, xmag=xmag, ymag=ymag)
        raise SceneError(f"{what}: type {cam.type!r} without its '{cam.type}' object")


def _rigid(world: np.ndarray) -> np.ndarray:
    """The transform without scale: a view matrix must not stretch the image."""
    out = world.copy()
    norms = np.linalg.norm(out[:3, :3], axis=0)
    out[:3, :3] /= np.where(norms > 1e-12, norms, 1.0)
    return out
