"""EXT_mesh_gpu_instancing: per-instance TRS accessors expand into one instance each."""

from __future__ import annotations

import numpy as np
import pygltflib

from himalaya.scene.gltf.accessors import AccessorReader
from himalaya.scene.gltf.errors import SceneError
from himalaya.scene.gltf.transforms import trs_matrices

EXTENSION = "EXT_mesh_gpu_instancing"
_WIDTHS = {"TRANSLATION": 3, "ROTATION": 4, "SCALE": 3}
_DEFAULTS = {"TRANSLATION": (0.0, 0.0, 0.0), "ROTATION": (0.0, 0.0, 0.0, 1.0),
             "SCALE": (1.0, 1.0, 1.0)}


def instance_matrices(node: pygltflib.Node, reader: AccessorReader,
                      what: str) -> np.ndarray | None:
    """(K, 4, 4) local instance transforms, or None when the node is not instanced."""
    ext = (node.extensions or {}).get(EXTENSION)
    if ext is None:
        return None
    attrs = ext.get("attributes") if isinstance(ext, dict) else None
    if not isinstance(attrs, dict):
        raise SceneError(f"{what}: {EXTENSION} has no 'attributes' object")
    arrays: dict[str, np.ndarray] = {}
    for name, width in _WIDTHS.items():
        if name not in attrs:
            continue
        data = reader.floats(attrs[name], what, f"{EXTENSION} {name}")
        if data.shape[1] != width:
            raise SceneError(f"{what}: {EXTENSION} {name} has {data.shape[1]} components; "
                             f"expected {width}")
        if not np.isfinite(data).all():
            raise SceneError(f"{what}: {EXTENSION} {name} holds NaN or Inf")
        arrays[name] = data
    if not arrays:
        return None
    counts = {len(a) for a in arrays.values()}
    if len(counts) != 1:
        raise SceneError(f"{what}: {EXTENSION} attributes have different counts "
                         f"({', '.join(f'{k} {len(v)}' for k, v in arrays.items())})")
    k = counts.pop()
    t, r, s = (arrays.get(n, np.tile(_DEFAULTS[n], (k, 1))) for n in _WIDTHS)
    return trs_matrices(t, r, s)
