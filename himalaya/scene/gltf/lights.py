"""KHR_lights_punctual: directional, point and spot lights at their node's transform."""

from __future__ import annotations

import math

import numpy as np
import pygltflib

from himalaya.scene.gltf.errors import SceneError, element, label
from himalaya.scene.gltf.values import number, numbers
from himalaya.scene.scene_data import Light

EXTENSION = "KHR_lights_punctual"
_TYPES = ("directional", "point", "spot")


def light_definitions(gltf: pygltflib.GLTF2) -> list[dict]:
    extensions = gltf.extensions or {}
    if not isinstance(extensions, dict):
        raise SceneError(f"extensions must be an object (is {extensions!r})")
    ext = extensions.get(EXTENSION) or {}
    if not isinstance(ext, dict):
        raise SceneError(f"extensions.{EXTENSION} must be an object (is {ext!r})")
    lights = ext.get("lights") or []
    if not isinstance(lights, list):
        raise SceneError(f"extensions.{EXTENSION}.lights must be a list")
    return lights


def node_light(node: pygltflib.Node) -> object | None:
    """The light index a node refers to, if any."""
    ext = (node.extensions or {}).get(EXTENSION)
    return None if not isinstance(ext, dict) else ext.get("light")


def read_light(definitions: list[dict], index: object, owner: str,
               world: np.ndarray) -> Light:
    if not isinstance(index, int) or not 0 <= index < len(definitions):
        raise SceneError(f"{owner}: {EXTENSION}.light refers to light {index}, "
                         "which does not exist")
    d = definitions[index]
    what = label("light", index, d.get("name") if isinstance(d, dict) else None)
    with element(what):
        kind = d.get("type")
        if kind not in _TYPES:
            raise SceneError(f"{what}: unknown type {kind!r}")
        color = numbers(d.get("color"), 3, (1.0, 1.0, 1.0), what, "color")
        intensity = number(d.get("intensity"), 1.0, what, "intensity")
        if intensity < 0.0 or min(color) < 0.0:
            raise SceneError(f"{what}: intensity and color must not be negative "
                             f"(intensity {intensity}, color {list(color)})")
        rng = d.get("range")
        rng = None if rng is None else number(rng, 0.0, what, "range")
        if rng is not None and rng <= 0.0:
            raise SceneError(f"{what}: range must be positive (is {rng})")
        inner, outer = 0.0, math.pi / 4
        if kind == "spot":
            spot = d.get("spot") or {}
            inner = number(spot.get("innerConeAngle"), 0.0, what, "spot.innerConeAngle")
            outer = number(spot.get("outerConeAngle"), math.pi / 4, what,
                           "spot.outerConeAngle")
            if not 0.0 <= inner < outer <= math.pi / 2:
                raise SceneError(f"{what}: needs 0 <= innerConeAngle < outerConeAngle <= pi/2 "
                                 f"(inner {inner}, outer {outer})")
        return Light(type=kind, color=color, intensity=intensity, transform=world.copy(),
                     range=rng, inner_cone=inner, outer_cone=outer, name=d.get("name") or "")
