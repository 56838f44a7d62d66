"""A scene's content hash: what its baked light depends on, and nothing else.

Geometry (every attribute and index of every mesh), materials with their textures'
content and samplers, instances and their transforms, and lights. Names, cameras and the
file path do not count: renaming a node or moving the camera keeps a bake valid; moving
an object or changing a colour does not, unless the object is marked dynamic (the bake
leaves it out: only that it is there counts). The lightmap layout is not part of the scene's
content; it follows from the scene and the bake's settings.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

import numpy as np

from himalaya.scene.scene_data import SceneData

HASH_VERSION = 1


def _plain(value: Any) -> Any:
    """Dataclass fields as JSON-able values, names left out."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.name != "name"}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in sorted(value.items())}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _array(h: Any, a: np.ndarray) -> None:
    a = np.ascontiguousarray(a)
    h.update(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.data)


def scene_content_hash(scene: SceneData) -> str:
    h = hashlib.sha256(f"himalaya-scene/{HASH_VERSION}".encode())
    for mesh in scene.meshes:
        h.update(b"mesh")
        for p in mesh.primitives:
            for a in (p.positions, p.normals, p.tangents, p.uv0, p.uv1, p.colors, p.indices):
                _array(h, a)
            h.update(f"material {p.material} uv1 {p.uv1_from_file}".encode())
    for inst in scene.instances:
        if inst.dynamic:  # not baked: where it is does not change the bake
            h.update(f"dynamic {inst.mesh}".encode())
            continue
        h.update(f"instance {inst.mesh}".encode())
        _array(h, np.asarray(inst.transform, np.float64))
    described = {
        "materials": [_plain(m) for m in scene.materials],
        "textures": [_plain(t) for t in scene.textures],
        "images": [image.content_hash for image in scene.images],
        "lights": [_plain(light) for light in scene.lights],
    }
    h.update(json.dumps(described, sort_keys=True, default=str).encode())
    return h.hexdigest()
