"""Small scenes for the screen-space effects: boxes on a wide floor, optionally sunlit."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tests.baked.rooms import pbr
from tests.parity.parts import box, camera, mesh, primitive, quad, quat_from_matrix, uses
from tests.scene.gltf_builder import GltfBuilder

Box = tuple[tuple[float, float, float], float | tuple[float, float, float]]  # centre, size (m)


def boxes_on_a_floor(folder: Path, name: str, boxes: Sequence[Box], *,
                     eye=(0.0, 2.5, 4.0), target=(0.0, 0.0, 0.0),
                     sun: tuple[float, float, float] | None = None, floor: float = 40.0,
                     sun_lux: float = 20000.0) -> Path:
    """Grey boxes (each its own node, so a test can move one) on a ``floor`` metres wide,
    a camera at ``eye``; ``sun``: the direction a directional light travels."""
    b = GltfBuilder()
    grey = pbr(b, "floor", (0.5, 0.5, 0.5), roughness=0.9)
    half = floor / 2
    ground = quad((-half, 0.0, half), (floor, 0.0, 0.0), (0.0, 0.0, -floor))
    b.node(mesh=mesh(b, [primitive(b, ground, grey)], "floor"), name="floor")
    for i, (centre, size) in enumerate(boxes):
        geometry = box((0.0, 0.0, 0.0), size)
        b.node(mesh=mesh(b, [primitive(b, geometry, grey)], f"box{i}"), name=f"box{i}",
               translation=list(centre))
    camera(b, eye, target)
    if sun is not None:
        d = np.asarray(sun, np.float64) / np.linalg.norm(sun)
        # a glTF light shines down its node's -Z
        side = np.cross(d, [0.0, 1.0, 0.0] if abs(d[1]) < 0.99 else [1.0, 0.0, 0.0])
        side /= np.linalg.norm(side)
        up = np.cross(side, d)
        rot = quat_from_matrix(np.stack([side, up, -d], axis=1))
        uses(b, "KHR_lights_punctual")
        b.doc.setdefault("extensions", {})["KHR_lights_punctual"] = {"lights": [
            {"type": "directional", "intensity": sun_lux, "color": [1.0, 1.0, 1.0]}]}
        b.node(rotation=rot, name="sun", extensions={"KHR_lights_punctual": {"light": 0}})
    Path(folder).mkdir(parents=True, exist_ok=True)
    return b.write(Path(folder) / f"{name}.gltf")


def machine_part(folder: Path, name: str = "machine_part") -> Path:
    """A machined bracket on a floor: a base plate carrying five thin ribs and a boss,
    so that deep narrow slots, inner corners and a raised block meet at every scale an
    ambient-occlusion radius of half a metre spans. Lit by whatever environment the
    renderer is given."""
    b = GltfBuilder()
    floor_material = pbr(b, "floor", (0.5, 0.5, 0.5), roughness=0.9)
    steel = pbr(b, "steel", (0.62, 0.62, 0.64), roughness=0.55)
    ground = quad((-3.0, 0.0, 3.0), (6.0, 0.0, 0.0), (0.0, 0.0, -6.0))
    b.node(mesh=mesh(b, [primitive(b, ground, floor_material)], "floor"), name="floor")
    parts = [box((0.0, 0.05, 0.0), (0.8, 0.1, 0.5))]  # the base plate
    for i in range(5):  # ribs 2 cm thick, 12 cm tall, in slots 9 cm wide
        parts.append(box((-0.3 + 0.11 * i, 0.16, 0.0), (0.02, 0.12, 0.46)))
    parts.append(box((0.3, 0.19, 0.0), (0.16, 0.18, 0.3)))  # the boss
    b.node(mesh=mesh(b, [primitive(b, g, steel) for g in parts], "bracket"), name="bracket")
    camera(b, (0.9, 0.85, 1.1), (0.0, 0.1, 0.0))
    Path(folder).mkdir(parents=True, exist_ok=True)
    return b.write(Path(folder) / f"{name}.gltf")
