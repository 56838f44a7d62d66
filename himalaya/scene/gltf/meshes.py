"""glTF meshes to scene meshes, for the meshes the displayed scene instances."""

from __future__ import annotations

import pygltflib

from himalaya.scene.gltf.accessors import AccessorReader
from himalaya.scene.gltf.errors import SceneError, element, label, lookup
from himalaya.scene.gltf.materials import normal_texcoord
from himalaya.scene.gltf.primitives import build_primitive
from himalaya.scene.scene_data import Material, Mesh, Primitive


def build_mesh(gltf: pygltflib.GLTF2, reader: AccessorReader, index: int,
               materials: list[Material]) -> Mesh:
    """The mesh's triangle primitives (points and lines are skipped with a warning)."""
    mesh = gltf.meshes[index]
    what = label("mesh", index, mesh.name)
    primitives: list[Primitive] = []
    with element(what):
        if not mesh.primitives:
            raise SceneError(f"{what}: has no primitives (a mesh needs at least one)")
        for pi, prim in enumerate(mesh.primitives or []):
            pwhat = f"{what} primitive {pi}"
            material = None
            if prim.material is not None:
                material = lookup(materials, prim.material, "material", pwhat, "material")
            built = build_primitive(reader, prim, pwhat, normal_texcoord(material))
            if built is not None:
                primitives.append(built)
    return Mesh(name=mesh.name or "", primitives=primitives)
