"""load_gltf: a .gltf or .glb file to SceneData."""

from __future__ import annotations

import os
from pathlib import Path

from himalaya.scene.gltf.accessors import AccessorReader
from himalaya.scene.gltf.buffers import BufferStore
from himalaya.scene.gltf.document import Document, read_document
from himalaya.scene.gltf.errors import SceneError
from himalaya.scene.gltf.extensions import check_extensions
from himalaya.scene.gltf.materials import read_material, remap_textures
from himalaya.scene.gltf.meshes import build_mesh
from himalaya.scene.gltf.nodes import walk_scene
from himalaya.scene.gltf.textures import build_textures
from himalaya.scene.scene_data import Instance, Mesh, SceneData


def load_gltf(path: str | os.PathLike[str]) -> SceneData:
    """Load the file's displayed scene (``scene``, else scene 0, else all root nodes).

    Raises SceneError, whose message starts with the file and names the broken element.
    Warnings (skipped primitives, unsupported optional extensions) go to the logger
    ``himalaya.scene``.
    """
    p = Path(path)
    try:
        return _load(p)
    except SceneError as exc:
        raise SceneError(f"{p}: {exc}") from None


def _load(path: Path) -> SceneData:
    doc = read_document(path)
    gltf = doc.gltf
    check_extensions(gltf, str(path))
    buffers = BufferStore(doc)
    reader = AccessorReader(gltf, buffers)

    materials = [read_material(gltf, i) for i in range(len(gltf.materials or []))]
    used = {ref.texture for m in materials for ref in m.textures.values()}
    textures, images, tex_map = build_textures(doc, buffers, used)
    for m in materials:
        remap_textures(m, tex_map)

    walk = walk_scene(gltf, reader)
    meshes, mesh_map = _meshes(doc, reader, [i.mesh for i in walk.instances], materials)
    instances = [Instance(mesh=mesh_map[i.mesh], transform=i.transform, name=i.name,
                          dynamic=i.dynamic)
                 for i in walk.instances if i.mesh in mesh_map]
    return SceneData(
        meshes=meshes, materials=materials, textures=textures, images=images,
        instances=instances, cameras=walk.cameras, lights=walk.lights,
        name=walk.name or path.stem, source=str(path),
    )


def _meshes(doc: Document, reader: AccessorReader, used: list[int],
            materials: list) -> tuple[list[Mesh], dict[int, int]]:
    """Meshes in order of first use. A mesh left without triangles (all points or lines)
    is dropped with its instances, so every scene mesh has something to draw."""
    meshes: list[Mesh] = []
    mesh_map: dict[int, int] = {}
    for index in dict.fromkeys(used):
        mesh = build_mesh(doc.gltf, reader, index, materials)
        if mesh.primitives:
            mesh_map[index] = len(meshes)
            meshes.append(mesh)
    return meshes, mesh_map
