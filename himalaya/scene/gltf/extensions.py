"""Which glTF extensions the loader understands: a required one it does not is an error,
an optional one a warning (the file still loads, without that extension's effect)."""

from __future__ import annotations

import logging

import pygltflib

from himalaya.scene.gltf.errors import SceneError

log = logging.getLogger("himalaya.scene")

SUPPORTED = frozenset({
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_texture_transform",
    "EXT_mesh_gpu_instancing",
    "KHR_mesh_quantization",  # nothing to do: accessor decoding handles the integer types
})


def check_extensions(gltf: pygltflib.GLTF2, source: str) -> None:
    """``source`` names the file in warnings (errors get it from the loader)."""
    required = [e for e in gltf.extensionsRequired or [] if e not in SUPPORTED]
    if required:
        names = ", ".join(required)
        raise SceneError(f"requires {'extension' if len(required) == 1 else 'extensions'} "
                         f"{names}, which this loader does not support (it supports "
                         f"{', '.join(sorted(SUPPORTED))})")
    for ext in gltf.extensionsUsed or []:
        if ext not in SUPPORTED:
            log.warning("%s: uses extension %s, which is not supported; it is ignored",
                        source, ext)

