"""The built-in default scene."""

from __future__ import annotations

import numpy as np

from himalaya.scene.default_scene import default_scene

from .checks import assert_valid_scene


def test_default_scene_is_valid() -> None:
    scene = default_scene()
    assert scene.source == "builtin:default"
    assert_valid_scene(scene)
    assert "directional_light" in scene.features()
    assert not scene.textures and not scene.images


def test_bounds_and_floor() -> None:
    lo, hi = default_scene().bounds()
    np.testing.assert_allclose(lo, [-10, 0, -10], atol=1e-4)
    np.testing.assert_allclose(hi[[0, 2]], [10, 10], atol=1e-4)
    assert 2.0 < hi[1] < 5.0  # the pillar is the tallest thing


def test_material_grid() -> None:
    scene = default_scene()
    spheres = [m for m in scene.materials if m.name.startswith("sphere")]
    assert len(spheres) == 25
    metallic = sorted({m.metallic for m in spheres})
    roughness = sorted({m.roughness for m in spheres})
    np.testing.assert_allclose(metallic, np.linspace(0, 1, 5))
    np.testing.assert_allclose(roughness, np.linspace(0, 1, 5))
    # metallic grows along +X, roughness along +Z
    by_material = {inst.name: inst.transform[:3, 3] for inst in scene.instances}
    for m in spheres:
        x, _, z = by_material[m.name]
        assert np.isclose(m.metallic, (x + 2.2) / 4.4) and np.isclose(m.roughness, (z + 2.2) / 4.4)
    floor = scene.materials[0]
    assert floor.metallic == 0.0 and floor.roughness > 0.7


def test_sun_and_camera() -> None:
    scene = default_scene()
    (sun,) = scene.lights
    assert sun.type == "directional" and sun.intensity > 1000
    assert sun.direction[1] < -0.5  # from above
    (camera,) = scene.cameras
    assert camera.type == "perspective"
    eye = camera.transform[:3, 3]
    forward = -camera.transform[:3, 2]
    assert eye[1] > 1.0 and forward[1] < 0  # slightly above, looking down at the grid
    to_centre = -eye / np.linalg.norm(eye)
    assert np.dot(forward, to_centre) > 0.97
    r = camera.transform[:3, :3]
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
