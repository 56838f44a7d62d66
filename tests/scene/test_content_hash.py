"""The scene content hash keys bakes: it moves with what light depends on, not with
names, cameras or the file's path."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from himalaya.scene.content_hash import scene_content_hash
from himalaya.scene.default_scene import default_scene


def test_the_same_scene_hashes_the_same():
    assert scene_content_hash(default_scene()) == scene_content_hash(default_scene())


def test_names_cameras_and_the_source_do_not_count():
    base = scene_content_hash(default_scene())
    s = default_scene()
    s.name, s.source = "renamed", "elsewhere.glb"
    s.cameras.clear()
    s.meshes[0] = replace(s.meshes[0], name="other")
    s.materials[0] = replace(s.materials[0], name="other")
    assert scene_content_hash(s) == base


def test_geometry_transforms_materials_and_lights_count():
    base = scene_content_hash(default_scene())
    moved = default_scene()
    moved.instances[0].transform = moved.instances[0].transform.copy()
    moved.instances[0].transform[1, 3] += 1e-3
    recoloured = default_scene()
    recoloured.materials[0] = replace(recoloured.materials[0], base_color=(0.2, 0.5, 0.5, 1.0))
    dimmed = default_scene()
    dimmed.lights[0] = replace(dimmed.lights[0], intensity=dimmed.lights[0].intensity / 2)
    bent = default_scene()
    prim = copy.copy(bent.meshes[1].primitives[0])
    prim.positions = prim.positions + np.float32(1e-4)
    bent.meshes[1].primitives[0] = prim
    hashes = {scene_content_hash(s) for s in (moved, recoloured, dimmed, bent)}
    assert base not in hashes and len(hashes) == 4
