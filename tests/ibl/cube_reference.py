"""The cube-map lookup of the Vulkan spec ("Cube Map Face Selection and Transformations"),
written from its table for the tests, independently of the baker's shaders."""

from __future__ import annotations

import numpy as np

FACES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")


def lookup(d: np.ndarray) -> tuple[int, float, float]:
    """(layer, s, t) that ``texture(samplerCube, d)`` reads."""
    x, y, z = (float(c) for c in d)
    ax, ay, az = abs(x), abs(y), abs(z)
    if ax >= ay and ax >= az:
        layer, ma, sc, tc = (0, ax, -z, -y) if x > 0 else (1, ax, z, -y)
    elif ay >= az:
        layer, ma, sc, tc = (2, ay, x, z) if y > 0 else (3, ay, x, -z)
    else:
        layer, ma, sc, tc = (4, az, x, -y) if z > 0 else (5, az, -x, -y)
    return layer, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0)


def texel_direction(layer: int, row: int, col: int, size: int) -> np.ndarray:
    """A unit direction that ``lookup`` maps to the centre of texel (row, col); found by
    solving the table for each face rather than trusting any code under test."""
    sc = 2.0 * (col + 0.5) / size - 1.0
    tc = 2.0 * (row + 0.5) / size - 1.0
    d = {
        0: (1.0, -tc, -sc),
        1: (-1.0, -tc, sc),
        2: (sc, 1.0, tc),
        3: (sc, -1.0, -tc),
        4: (sc, -tc, 1.0),
        5: (-sc, -tc, -1.0),
    }[layer]
    v = np.array(d) / np.linalg.norm(d)
    check = lookup(v)
    assert check[0] == layer and np.allclose(check[1:], ((col + 0.5) / size, (row + 0.5) / size))
    return v


def texel_directions(size: int) -> np.ndarray:
    """(6, size, size, 3) texel-centre directions."""
    return np.array(
        [[[texel_direction(f, r, c, size) for c in range(size)] for r in range(size)]
         for f in range(6)]
    )
