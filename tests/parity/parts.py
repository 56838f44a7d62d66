"""Pieces of generated glTF scenes: transforms, geometry, primitives, materials,
textures, cameras; the parity scenes (scenes.py) are built from them."""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from PIL import Image

from tests.scene.gltf_builder import GltfBuilder

Layout = Literal["file", "datauri", "glb"]
Vec = Sequence[float]

NEAREST = 9728
TEXTURE_TRANSFORM = "KHR_texture_transform"
GPU_INSTANCING = "EXT_mesh_gpu_instancing"


@dataclass(frozen=True)
class ParityScene:
    name: str
    path: Path  # the written .gltf/.glb
    camera: int | None  # glTF camera index to render with, or None (first camera / framing)


# ---------------------------------------------------------------------------- math


def quat(axis: Vec, degrees: float) -> list[float]:
    """Unit quaternion (x, y, z, w), as glTF stores rotations."""
    a = np.asarray(axis, np.float64)
    a = a / np.linalg.norm(a)
    h = np.radians(degrees) / 2.0
    return [*(a * np.sin(h)).tolist(), float(np.cos(h))]


def quat_from_matrix(m: np.ndarray) -> list[float]:
    """(x, y, z, w) of a 3x3 rotation (Shepperd's method: stable for any angle)."""
    t = float(np.trace(m))
    if t > 0.0:
        s = np.sqrt(t + 1.0) * 2.0
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s,
             0.25 * s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2.0
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    v = np.asarray(q, np.float64)
    return (v / np.linalg.norm(v)).tolist()


def trs_matrix(t: Vec = (0, 0, 0), r: Vec = (0, 0, 0, 1), s: Vec = (1, 1, 1)) -> np.ndarray:
    """T @ R @ S, the glTF node transform (column vectors), in float64."""
    x, y, z, w = np.asarray(r, np.float64) / np.linalg.norm(np.asarray(r, np.float64))
    rot = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = rot * np.asarray(s, np.float64)[None, :]
    m[:3, 3] = t
    return m


def node_matrix(node: dict[str, Any]) -> np.ndarray:
    """A written node's local matrix (``matrix`` is column-major, as glTF stores it)."""
    if "matrix" in node:
        return np.asarray(node["matrix"], np.float64).reshape(4, 4).T
    return trs_matrix(node.get("translation", (0, 0, 0)), node.get("rotation", (0, 0, 0, 1)),
                      node.get("scale", (1, 1, 1)))


def column_major(m: np.ndarray) -> list[float]:
    return np.asarray(m, np.float64).T.reshape(-1).tolist()


# ---------------------------------------------------------------------------- geometry


@dataclass
class Geometry:
    """One primitive's vertex data before it is written (None: the attribute is left out)."""

    positions: np.ndarray
    indices: np.ndarray | None = None
    normals: np.ndarray | None = None
    uv0: np.ndarray | None = None
    uv1: np.ndarray | None = None
    colors: np.ndarray | None = None


# Box faces as (outward normal, first in-face axis); the second is normal x first, so
# each face's corners run counter-clockwise seen from outside.
BOX_FACES = {"+x": ((1, 0, 0), (0, 0, -1)), "-x": ((-1, 0, 0), (0, 0, 1)),
             "+y": ((0, 1, 0), (1, 0, 0)), "-y": ((0, -1, 0), (1, 0, 0)),
             "+z": ((0, 0, 1), (1, 0, 0)), "-z": ((0, 0, -1), (-1, 0, 0))}
ALL_FACES = tuple(BOX_FACES)


def box(center: Vec, size: Vec | float, faces: Sequence[str] = ALL_FACES) -> Geometry:
    """Box faces with unshared corners (4 per face), so generated normals stay flat."""
    half = np.broadcast_to(np.asarray(size, np.float64), (3,)) / 2.0
    pos: list[np.ndarray] = []
    nrm: list[np.ndarray] = []
    idx: list[np.ndarray] = []
    for f in faces:
        n, u = (np.asarray(v, np.float64) for v in BOX_FACES[f])
        v = np.cross(n, u)
        c = np.asarray(center, np.float64) + n * half
        corners = [c + (su * u + sv * v) * half for su, sv in ((-1, -1), (1, -1), (1, 1),
                                                                (-1, 1))]
        idx.append(4 * len(idx) + np.array([0, 1, 2, 0, 2, 3]))
        pos.extend(corners)
        nrm.extend([n] * 4)
    uv = np.tile(np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32), (len(faces), 1))
    return Geometry(np.array(pos, np.float32), np.concatenate(idx), np.array(nrm, np.float32),
                    uv0=uv)


def quad(origin: Vec, a: Vec, b: Vec) -> Geometry:
    """The parallelogram origin + s*a + t*b; its front (counter-clockwise) side faces a x b.
    u runs along a, v against b (v = 0 at the far edge), as in the builder's unit quad."""
    o, ea, eb = (np.asarray(x, np.float64) for x in (origin, a, b))
    pos = np.array([o, o + ea, o + ea + eb, o + eb], np.float32)
    n = np.cross(ea, eb)
    n /= np.linalg.norm(n)
    return Geometry(pos, np.array([0, 1, 2, 0, 2, 3]), np.tile(n, (4, 1)).astype(np.float32),
                    uv0=np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32))


def without(g: Geometry, *names: str) -> Geometry:
    out = Geometry(**vars(g))
    for name in names:
        setattr(out, name, None)
    return out


def unindexed(g: Geometry) -> Geometry:
    """The same triangles with every corner its own vertex and no index list."""
    assert g.indices is not None
    i = g.indices
    out = Geometry(g.positions[i])
    for name in ("normals", "uv0", "uv1", "colors"):
        a = getattr(g, name)
        if a is not None:
            setattr(out, name, a[i])
    return out


def primitive(b: GltfBuilder, g: Geometry, material: int | None = None,
              index_type: type | None = np.uint16, mode: int | None = None) -> dict[str, Any]:
    """The primitive's JSON, writing its accessors; index_type None leaves indices out."""
    pos = np.asarray(g.positions, np.float32)
    attrs = {"POSITION": b.accessor(pos, min=pos.min(0).tolist(), max=pos.max(0).tolist())}
    for key, data in (("NORMAL", g.normals), ("TEXCOORD_0", g.uv0), ("TEXCOORD_1", g.uv1),
                      ("COLOR_0", g.colors)):
        if data is not None:
            attrs[key] = b.accessor(np.asarray(data, np.float32))
    prim: dict[str, Any] = {"attributes": attrs}
    if g.indices is not None and index_type is not None:
        prim["indices"] = b.accessor(np.asarray(g.indices).astype(index_type))
    if mode is not None:
        prim["mode"] = mode
    if material is not None:
        prim["material"] = material
    return prim


def mesh(b: GltfBuilder, prims: list[dict[str, Any]], name: str) -> int:
    return b.add("meshes", {"name": name, "primitives": prims})


# ---------------------------------------------------------------------------- materials


def material(b: GltfBuilder, name: str, rgba: Vec, *, alpha_mode: str | None = None,
             cutoff: float | None = None, double_sided: bool = False,
             texture: dict[str, Any] | None = None) -> int:
    """A dielectric (metallic 0), so albedo is the base colour in both renderers."""
    pbr: dict[str, Any] = {"baseColorFactor": list(rgba), "metallicFactor": 0.0,
                           "roughnessFactor": 0.7}
    if texture is not None:
        pbr["baseColorTexture"] = texture
    m: dict[str, Any] = {"name": name, "pbrMetallicRoughness": pbr}
    if alpha_mode is not None:
        m["alphaMode"] = alpha_mode
    if cutoff is not None:
        m["alphaCutoff"] = cutoff
    if double_sided:
        m["doubleSided"] = True
    return b.add("materials", m)


def png(pixels: np.ndarray) -> bytes:
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(pixels, np.uint8)).save(out, "PNG")
    return out.getvalue()


def texture(b: GltfBuilder, pixels: np.ndarray, name: str) -> int:
    """A PNG in a bufferView (works in every layout), sampled nearest without mips so texel
    edges land on the same pixels whichever renderer samples them."""
    image = b.add("images", {"bufferView": b.view(png(pixels)), "mimeType": "image/png",
                             "name": name})
    sampler = b.add("samplers", {"magFilter": NEAREST, "minFilter": NEAREST})
    return b.add("textures", {"source": image, "sampler": sampler, "name": name})


def checker(size: int, cell: int, a: Vec, c: Vec) -> np.ndarray:
    yy, xx = np.mgrid[:size, :size]
    odd = ((yy // cell + xx // cell) % 2).astype(bool)
    return np.where(odd[..., None], np.asarray(c, np.uint8), np.asarray(a, np.uint8))


def uses(b: GltfBuilder, extension: str) -> None:
    used = b.doc.setdefault("extensionsUsed", [])
    if extension not in used:
        used.append(extension)


# ---------------------------------------------------------------------------- camera


def camera(b: GltfBuilder, eye: Vec, target: Vec, aspect: float | None = None) -> int:
    """A root camera node at eye looking at target (glTF cameras look down their -Z)."""
    e, t = np.asarray(eye, np.float64), np.asarray(target, np.float64)
    forward = (t - e) / np.linalg.norm(t - e)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    persp: dict[str, Any] = {"yfov": 0.8, "znear": 0.05}
    if aspect is not None:
        persp["aspectRatio"] = aspect
    cam = b.add("cameras", {"type": "perspective", "perspective": persp, "name": "parity"})
    rot = quat_from_matrix(np.stack([right, up, -forward], axis=1))
    return b.node(camera=cam, translation=e.tolist(), rotation=rot, name="camera")


def write(b: GltfBuilder, folder: Path, name: str, layout: Layout = "file",
          scene_name: str | None = None) -> ParityScene:
    b.doc["scenes"][0]["name"] = name
    return ParityScene(scene_name or name, b.write(folder / name, layout), 0)
