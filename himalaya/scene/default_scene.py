"""The built-in default scene, generated in code: a material test bench in daylight.

Y up, metres. A 20 m grey floor; a 5 x 5 grid of spheres whose metallic factor rises
0 -> 1 along +X and perceptual roughness 0 -> 1 along +Z; a tall pillar whose shadow
falls across the grid's +X column; two boxes, the smaller in the larger one's shadow.
The sun is a directional light of 100 000 lux (clear-sky noon sunlight); at that level
an exposure around EV100 15 ("sunny 16") gives a mid-grey floor, so renderers should
apply physical exposure rather than show raw radiance.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from himalaya.scene.procedural import box, plane, uv_sphere
from himalaya.scene.scene_data import (
    Camera,
    Instance,
    Light,
    Material,
    Mesh,
    Primitive,
    SceneData,
)

SUN_ILLUMINANCE_LUX = 100_000.0
SUGGESTED_EV100 = 15.0
# Direction the sunlight travels: down, towards -X and a little towards -Z (47 degrees
# above the horizon), so the pillar's shadow crosses the sphere grid.
SUN_DIRECTION = (-1.0, -1.2, -0.5)

GRID = 5
SPHERE_RADIUS = 0.4
SPHERE_SPACING = 1.1
WARM_WHITE = (0.95, 0.88, 0.78, 1.0)  # linear


def default_scene() -> SceneData:
    scene = SceneData(name="default", source="builtin:default")
    _add_floor(scene)
    _add_sphere_grid(scene)
    _add_blocks(scene)
    scene.lights.append(Light(
        type="directional", color=(1.0, 0.97, 0.92), intensity=SUN_ILLUMINANCE_LUX,
        transform=_look_along(np.array([0.0, 10.0, 0.0]), np.array(SUN_DIRECTION)),
        name="sun",
    ))
    eye, target = np.array([0.0, 3.0, 7.5]), np.array([0.0, 0.3, 0.0])
    scene.cameras.append(Camera(
        name="overview", type="perspective", transform=_look_along(eye, target - eye),
        yfov=np.radians(45.0), znear=0.05, zfar=None,
    ))
    return scene


def _add(scene: SceneData, name: str, material: Material, geometry: Primitive,
         transform: np.ndarray) -> None:
    """One mesh per object: the material belongs to the primitive, not the instance.
    ``replace`` keeps the geometry's arrays shared between objects that reuse it."""
    scene.materials.append(material)
    prim = replace(geometry, material=len(scene.materials) - 1)
    scene.meshes.append(Mesh(name=name, primitives=[prim]))
    scene.instances.append(Instance(mesh=len(scene.meshes) - 1, transform=transform,
                                    name=name))


def _add_floor(scene: SceneData) -> None:
    floor = Material(name="floor", base_color=(0.5, 0.5, 0.5, 1.0), metallic=0.0,
                     roughness=0.9)
    _add(scene, "floor", floor, plane(20.0, subdivisions=4), np.eye(4))


def _add_sphere_grid(scene: SceneData) -> None:
    geometry = uv_sphere(SPHERE_RADIUS, rings=24, segments=48)
    offset = (GRID - 1) / 2 * SPHERE_SPACING
    for iz in range(GRID):
        for ix in range(GRID):
            metallic, roughness = ix / (GRID - 1), iz / (GRID - 1)
            name = f"sphere m{metallic:.2f} r{roughness:.2f}"
            material = Material(name=name, base_color=WARM_WHITE, metallic=metallic,
                                roughness=roughness)
            position = (ix * SPHERE_SPACING - offset, SPHERE_RADIUS,
                        iz * SPHERE_SPACING - offset)
            _add(scene, name, material, geometry, _translation(position))


def _add_blocks(scene: SceneData) -> None:
    stone = (0.6, 0.58, 0.55, 1.0)
    blocks = [  # name, size, position of the centre, rotation about Y (degrees), colour
        ("pillar", (0.6, 3.0, 0.6), (3.4, 1.5, 0.0), 0.0, stone),
        ("large box", (1.2, 1.2, 1.2), (-3.4, 0.6, 1.0), 20.0, (0.7, 0.3, 0.2, 1.0)),
        ("small box", (0.5, 0.5, 0.5), (-4.5, 0.25, 0.4), -15.0, (0.2, 0.35, 0.6, 1.0)),
    ]
    for name, size, position, angle, colour in blocks:
        material = Material(name=name, base_color=colour, metallic=0.0, roughness=0.6)
        transform = _translation(position) @ _rotation_y(np.radians(angle))
        _add(scene, name, material, box(size), transform)


def _translation(t: tuple[float, float, float]) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def _rotation_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    m = np.eye(4)
    m[0, 0], m[0, 2], m[2, 0], m[2, 2] = c, s, -s, c
    return m


def _look_along(eye: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """Camera/light to world: local -Z along ``forward``, local +Y as close to world +Y as
    it can be."""
    f = forward / np.linalg.norm(forward)
    right = np.cross(f, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, -f, eye
    return m
