"""The node hierarchy of the displayed scene: world matrices, and the mesh instances,
cameras and lights hanging off its nodes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pygltflib

from himalaya.scene.gltf.accessors import AccessorReader
from himalaya.scene.gltf.cameras import read_camera
from himalaya.scene.gltf.errors import SceneError, element, label, lookup
from himalaya.scene.gltf.instancing import instance_matrices
from himalaya.scene.gltf.lights import light_definitions, node_light, read_light
from himalaya.scene.gltf.transforms import local_matrix
from himalaya.scene.scene_data import Camera, Light


@dataclass
class NodeInstance:
    mesh: int  # glTF mesh index
    transform: np.ndarray
    name: str
    dynamic: bool = False  # its node or an ancestor's extras say "dynamic": true


@dataclass
class SceneWalk:
    name: str
    instances: list[NodeInstance] = field(default_factory=list)
    cameras: list[Camera] = field(default_factory=list)
    lights: list[Light] = field(default_factory=list)


def root_nodes(gltf: pygltflib.GLTF2) -> tuple[list[int], str, str]:
    """The displayed scene's roots, name and label: ``scene``, else scene 0, else every
    node that is no node's child."""
    if gltf.scene is not None:
        scene = lookup(gltf.scenes, gltf.scene, "scene", "the file", "scene")
    elif gltf.scenes:
        scene = gltf.scenes[0]
    else:
        children = {c for n in gltf.nodes or [] for c in n.children or []}
        roots = [i for i in range(len(gltf.nodes or [])) if i not in children]
        return roots, "", "the file (which has no scenes)"
    what = label("scene", gltf.scene or 0, scene.name)
    with element(what):
        return list(scene.nodes or []), scene.name or "", what


def walk_scene(gltf: pygltflib.GLTF2, reader: AccessorReader) -> SceneWalk:
    roots, name, owner = root_nodes(gltf)
    walk = SceneWalk(name=name)
    lights = light_definitions(gltf)
    stack = [(lookup_node(gltf, i, owner, "nodes"), np.eye(4), False) for i in reversed(roots)]
    seen: set[int] = set()
    while stack:
        index, parent, moving = stack.pop()
        node = gltf.nodes[index]
        what = label("node", index, node.name)
        if index in seen:
            raise SceneError(f"{what}: reached twice while walking the hierarchy (a cycle, "
                             "or a child of two parents)")
        seen.add(index)
        with element(what):
            world = parent @ local_matrix(node, what)
            moving = moving or _dynamic(node, what)
            _attach(gltf, reader, node, what, world, lights, walk, moving)
            children = [lookup_node(gltf, c, what, "children") for c in node.children or []]
        stack.extend((c, world, moving) for c in reversed(children))
    return walk


def _dynamic(node: pygltflib.Node, what: str) -> bool:
    """The node's extras mark it (and its subtree) as moving at run time: "dynamic": true
    (a Blender custom property exports as 1)."""
    extras = node.extras if isinstance(node.extras, dict) else {}
    value = extras.get("dynamic", False)
    if isinstance(value, bool) or (isinstance(value, int) and value in (0, 1)):
        return bool(value)
    raise SceneError(f"{what}: extras.dynamic is {value!r}; it is true or false")


def lookup_node(gltf: pygltflib.GLTF2, index: object, owner: str, field: str) -> int:
    lookup(gltf.nodes, index, "node", owner, field)
    return int(index)


def _attach(gltf: pygltflib.GLTF2, reader: AccessorReader, node: pygltflib.Node, what: str,
            world: np.ndarray, lights: list[dict], walk: SceneWalk, dynamic: bool) -> None:
    if node.mesh is not None:
        lookup(gltf.meshes, node.mesh, "mesh", what, "mesh")
        local = instance_matrices(node, reader, what)
        if local is None:
            walk.instances.append(NodeInstance(node.mesh, world, node.name or "", dynamic))
        else:
            for k, m in enumerate(world @ local):
                walk.instances.append(NodeInstance(node.mesh, m, f"{node.name or ''}[{k}]",
                                                   dynamic))
    if node.camera is not None:
        walk.cameras.append(read_camera(gltf, node.camera, what, world))
    light = node_light(node)
    if light is not None:
        walk.lights.append(read_light(lights, light, what, world))
