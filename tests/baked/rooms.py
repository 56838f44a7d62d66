"""Closed rooms written as glTF files, for the raster path's baked light against the path
tracer: lit only by an emissive ceiling panel (no environment reaches inside), so
everything but the panel's direct light is indirect, which without a bake the raster
path does not have at all."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tests.parity.parts import Geometry, box, camera, mesh, primitive, quad, uses
from tests.scene.gltf_builder import GltfBuilder

SIZE = (4.0, 3.0, 5.0)  # metres: x, y (height), z
PANEL = 1.2  # metres a side
PANEL_RADIANCE = (8.0, 7.0, 6.0)  # W/(sr·m²)


def inward(g: Geometry) -> Geometry:
    """The faces of ``g`` turned to face the other way (a box seen from inside)."""
    assert g.indices is not None and g.normals is not None
    return Geometry(g.positions, g.indices.reshape(-1, 3)[:, ::-1].reshape(-1), -g.normals,
                    uv0=g.uv0)


def pbr(b: GltfBuilder, name: str, rgb: tuple[float, float, float], *, metallic: float = 0.0,
        roughness: float = 0.7, emissive: tuple[float, float, float] | None = None) -> int:
    m: dict[str, Any] = {"name": name, "pbrMetallicRoughness": {
        "baseColorFactor": [*rgb, 1.0], "metallicFactor": metallic,
        "roughnessFactor": roughness}}
    if emissive is not None:
        strength = max(emissive)
        m["emissiveFactor"] = [c / strength for c in emissive]
        m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": strength}}
        uses(b, "KHR_materials_emissive_strength")
    return b.add("materials", m)


def room(folder: Path, name: str = "room", *, mirror_floor: bool = False) -> Path:
    """The room: grey walls (or, with ``mirror_floor``, walls of three colours over a
    near-mirror metal floor, so a reflection shows which wall it comes from), a red box
    on the floor and the panel, with a camera at one end looking down the room."""
    b = GltfBuilder()
    _, h, d = SIZE
    centre = (0.0, h / 2, 0.0)
    grey = pbr(b, "walls", (0.6, 0.6, 0.6), roughness=0.8)
    faces: dict[str, int] = dict.fromkeys(("+x", "-x", "+y", "-y", "+z", "-z"), grey)
    if mirror_floor:
        faces["-y"] = pbr(b, "mirror", (0.9, 0.9, 0.9), metallic=1.0, roughness=0.02)
        faces["+x"] = pbr(b, "green", (0.1, 0.6, 0.15), roughness=0.8)
        faces["-x"] = pbr(b, "red", (0.7, 0.12, 0.08), roughness=0.8)
        faces["-z"] = pbr(b, "blue", (0.1, 0.2, 0.7), roughness=0.8)
    prims = [primitive(b, inward(box(centre, SIZE, faces=(f,))), material)
             for f, material in faces.items()]
    b.node(mesh=mesh(b, prims, "room"), name="room")
    red = pbr(b, "box", (0.7, 0.2, 0.1), roughness=0.6)
    b.node(mesh=mesh(b, [primitive(b, box((0.8, 0.4, -1.0), 0.8), red)], "box"), name="box")
    lamp = pbr(b, "lamp", (0.0, 0.0, 0.0), emissive=PANEL_RADIANCE)
    s = PANEL
    # facing down (a x b = -y), just under the ceiling
    panel = quad((-s / 2, h - 0.01, -s / 2), (s, 0.0, 0.0), (0.0, 0.0, s))
    b.node(mesh=mesh(b, [primitive(b, panel, lamp)], "panel"), name="panel")
    camera(b, (0.3, 1.6, d / 2 - 0.4), (-0.2, 0.6 if not mirror_floor else 0.0, -d / 2))
    Path(folder).mkdir(parents=True, exist_ok=True)
    return b.write(Path(folder) / f"{name}.gltf")


def room_bounds() -> tuple[np.ndarray, np.ndarray]:
    w, h, d = SIZE
    return np.array([-w / 2, 0.0, -d / 2]), np.array([w / 2, h, d / 2])
