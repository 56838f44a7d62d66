"""What the bake measures around each probe: whether it sits inside geometry, and the
box its lookups correct parallax with.

The probe pass traces, besides the radiance, one ray per sample without face culling and
keeps per cube texel (``hits``): r the mean distance to the nearest surface over the rays
that hit one, g the share of rays that hit, b the share whose nearest surface is the back
of a single-sided one, a the rays drawn. A probe whose rays see back faces more often
than ``backface_threshold`` is inside geometry (or under a one-sided floor) and is left
out. The box of the others is, along each axis direction, the median of where the rays
through the middle of that cube face (within ``_CENTRE`` of its centre in face
coordinates, about 14 degrees of the axis) hit, measured along the axis: the walls of a
room, with the odd ray that meets a table ignored; the face's outer rays would meet the
floor and ceiling of a room longer than it is high. A face whose middle rays mostly
escape gets the scene's bounds there instead and counts as open: what is seen through
it (the sky) is far, and a lookup projects no parallax there. A box given by the probe's
file is kept as it is, closed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from himalaya.scene.probes.probe import ReflectionProbe

# Vulkan layer order +X, -X, +Y, -Y, +Z, -Z: (axis, sign) of each face's outward direction
FACE_AXES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0), (2, -1.0))
_HIT = 0.5  # a texel counts as hitting when most of its rays hit
_CENTRE = 0.25  # the middle of a face: |s|, |t| below this in [-1, 1] face coordinates


@dataclass(frozen=True)
class MeasuredProbe:
    probe: ReflectionProbe  # with its box (measured unless the file gave one)
    backface_share: float  # of all its rays
    valid: bool  # not inside geometry: the bake keeps it


def cube_texel_directions(size: int) -> np.ndarray:
    """(6, size, size, 3) unit directions through the texel centres, [face, row, column],
    as shaders/ibl/cube.glsl's cube_texel_direction gives them."""
    c = 2.0 * (np.arange(size) + 0.5) / size - 1.0
    t, s = np.meshgrid(c, c, indexing="ij")  # t down the rows, s along a row
    one = np.ones_like(s)
    faces = [(one, -t, -s), (-one, -t, s), (s, one, t), (s, -one, -t), (s, -t, one),
             (-s, -t, -one)]
    d = np.stack([np.stack(f, axis=-1) for f in faces])
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def measure_probes(probes: tuple[ReflectionProbe, ...], hits: np.ndarray,
                   bounds: tuple[np.ndarray, np.ndarray],
                   backface_threshold: float) -> list[MeasuredProbe]:
    """``hits`` (probes, 6, n, n, 4) as read back; ``bounds`` the scene's (lo, hi)."""
    lo, hi = (np.asarray(b, np.float64) for b in bounds)
    margin = 1e-3 * max(float((hi - lo).max()), 1e-6)
    dirs = cube_texel_directions(hits.shape[2])
    out = []
    for probe, h in zip(probes, hits.astype(np.float64), strict=True):
        drawn = h[..., 3]
        total = float(drawn.sum())
        back = float((h[..., 2] * drawn).sum() / total) if total > 0 else 0.0
        box, open_faces = (probe.box, (False,) * 6) if probe.box is not None else \
            _measured_box(np.asarray(probe.position, np.float64), h, dirs, lo, hi, margin)
        measured = ReflectionProbe(probe.position, box, probe.origin, open_faces)
        out.append(MeasuredProbe(measured, back, total > 0 and back <= backface_threshold))
    return out


def _measured_box(p: np.ndarray, h: np.ndarray, dirs: np.ndarray, lo: np.ndarray,
                  hi: np.ndarray, margin: float) -> tuple[Any, tuple[bool, ...]]:
    """((lo, hi), open faces)."""
    box_lo, box_hi = lo.copy(), hi.copy()
    open_faces = [True] * 6
    n = h.shape[1]
    c = np.abs(2.0 * (np.arange(n) + 0.5) / n - 1.0)
    # at least the texels nearest the centre, whatever the face size
    middle = np.maximum.outer(c, c) <= max(_CENTRE, float(c.min()))
    for face, (axis, sign) in enumerate(FACE_AXES):
        hit = (h[face, ..., 1] >= _HIT) & middle
        if hit.sum() >= _HIT * middle.sum():
            open_faces[face] = False
            reach = p[axis] + h[face, ..., 0][hit] * dirs[face, ..., axis][hit]
            if sign > 0:
                box_hi[axis] = float(np.median(reach))
            else:
                box_lo[axis] = float(np.median(reach))
    # a lookup projects onto the box from inside: the probe must be in it
    box_lo = np.minimum(box_lo, p - margin)
    box_hi = np.maximum(box_hi, p + margin)
    box = (tuple(float(v) for v in box_lo), tuple(float(v) for v in box_hi))
    return box, tuple(open_faces)
