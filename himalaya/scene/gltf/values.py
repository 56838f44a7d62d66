"""Checked reads of numeric JSON values: errors name the element and the field."""

from __future__ import annotations

import math

from himalaya.scene.gltf.errors import SceneError

# Scene values reach the GPU as float32: past this, 1e308 is infinity there.
FLOAT32_MAX = 3.4028234663852886e38


def number(value: object, default: float, owner: str, field: str) -> float:
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, int | float) or (
            isinstance(value, float) and not math.isfinite(value)):
        raise SceneError(f"{owner}: {field} must be a finite number (is {value!r})")
    if abs(value) > FLOAT32_MAX:  # an int of 400 digits too, which math.isfinite refuses
        raise SceneError(f"{owner}: {field} must be within float32 range, |x| <= 3.4e38 "
                         f"(is {value!r})")
    return float(value)


def numbers(value: object, n: int, default: tuple[float, ...], owner: str,
             field: str) -> tuple[float, ...]:
    if value is None:
        return default
    if not isinstance(value, list | tuple) or len(value) != n:
        raise SceneError(f"{owner}: {field} must be a list of {n} numbers (is {value!r})")
    return tuple(number(v, 0.0, owner, field) for v in value)
