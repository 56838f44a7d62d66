"""A probe's irradiance as nine spherical-harmonic coefficients, for what the raster path
lights without lightmap texels (objects marked dynamic): projected from the probe's
captured radiance (its cube's mip 0) and convolved with the cosine lobe (Ramamoorthi and
Hanrahan 2001), so that E(n) = sum_k c_k Y_k(n) with the real basis of ``sh9_basis``.
Pure numpy."""

from __future__ import annotations

import numpy as np

from himalaya.scene.probes.proxy import cube_texel_directions

# the cosine lobe's factors per band: pi, 2 pi / 3, pi / 4
_BANDS = np.array([np.pi] + [2.0 * np.pi / 3.0] * 3 + [np.pi / 4.0] * 5)


def sh9_basis(d: np.ndarray) -> np.ndarray:
    """(..., 9) real spherical harmonics of unit directions (..., 3), bands 0-2 in the
    order Y00, Y1-1 (y), Y10 (z), Y11 (x), Y2-2 (xy), Y2-1 (yz), Y20, Y21 (xz), Y22."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([
        np.full_like(x, 0.28209479177), 0.48860251190 * y, 0.48860251190 * z, 0.48860251190 * x,
        1.09254843059 * x * y, 1.09254843059 * y * z, 0.31539156525 * (3.0 * z * z - 1.0),
        1.09254843059 * x * z, 0.54627421530 * (x * x - y * y)], axis=-1)


def cube_solid_angles(size: int) -> np.ndarray:
    """(6, size, size): each cube texel's solid angle (they sum to 4 pi)."""
    c = 2.0 * (np.arange(size) + 0.5) / size - 1.0
    t, s = np.meshgrid(c, c, indexing="ij")
    one = (2.0 / size) ** 2 / (1.0 + s * s + t * t) ** 1.5
    return np.broadcast_to(one, (6, size, size))


def irradiance_sh9(cube: np.ndarray) -> np.ndarray:
    """(9, 3) coefficients of the irradiance E(n) of a cube of radiance (6, n, n, 3|4)
    in W/(sr·m²), faces in Vulkan order."""
    n = cube.shape[1]
    d = cube_texel_directions(n)
    w = cube_solid_angles(n)
    radiance = np.asarray(cube[..., :3], np.float64)
    # the solid angles sum to 4 pi only up to the texel grid's error: normalized so that
    # a uniform radiance L gives exactly pi L
    w = w * (4.0 * np.pi / w.sum())
    coefficients = np.einsum("fijk,fijc,fij->kc", sh9_basis(d), radiance, w)
    return coefficients * _BANDS[:, None]
