"""Scene features: what a glTF scene contains that decides which passes a frame needs.

Computed once per scene from the file's JSON (no GPU, no image decoding) and fed to the
graph compiler's `requires` and `when:` checks.
"""

from __future__ import annotations

from pathlib import Path

import pygltflib

from himalaya.graph.features import FEATURES


class SceneFileError(ValueError):
    pass


def _load(path: Path) -> pygltflib.GLTF2:
    if not path.exists():
        raise SceneFileError(f"{path}: no such scene file")
    try:
        return pygltflib.GLTF2().load(str(path))
    except Exception as exc:  # pygltflib raises bare exceptions for malformed JSON/GLB
        raise SceneFileError(f"{path}: not a readable glTF file: {exc}") from None


def gltf_features(path: str | Path) -> frozenset[str]:
    gltf = _load(Path(path))
    found: set[str] = set()
    for m in gltf.materials or []:
        if m.alphaMode == "MASK":
            found.add("alpha_mask")
        elif m.alphaMode == "BLEND":
            found.add("transparent")
        if m.doubleSided:
            found.add("double_sided")
        emissive = m.emissiveFactor or [0.0, 0.0, 0.0]
        if m.emissiveTexture is not None or any(c > 0.0 for c in emissive):
            found.add("emissive")
    lights = ((gltf.extensions or {}).get("KHR_lights_punctual") or {}).get("lights", [])
    used = set()
    for node in gltf.nodes or []:
        ext = (node.extensions or {}).get("KHR_lights_punctual")
        if ext is not None and "light" in ext:
            used.add(ext["light"])
    for i in used:
        if 0 <= i < len(lights):
            kind = lights[i].get("type")
            found.add("directional_light" if kind == "directional" else "punctual_lights")
    assert found <= set(FEATURES)
    return frozenset(found)
