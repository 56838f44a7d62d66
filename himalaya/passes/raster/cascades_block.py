"""The shadow cascades block (``shaders/common/shadow_cascades.glsl``, std140) that
csm_shadow writes on the host every frame and the passes that draw or read the shadow map
read: its numpy dtype, checked against the shader by a GPU test."""

from __future__ import annotations

import numpy as np

from himalaya.rhi.structs import struct_dtype

MAX_CASCADES = 4

SHADOW_CASCADES = struct_dtype([
    ("view_proj", ("<f4", (MAX_CASCADES, 4, 4)), 0),  # column-major: store M.T
    ("splits", ("<f4", MAX_CASCADES), 256),
    ("count", "<u4", 272),
    ("pcf_radius", "<i4", 276),
    ("blend_band", "<f4", 280),
    ("fade_start", "<f4", 284),
    ("constant_bias", "<f4", 288),
    ("normal_offset", "<f4", 292),
    ("map_size", "<f4", 296),
], 304)


def no_cascades() -> np.ndarray:
    """The block of a frame without shadows (no sun, no camera): count 0."""
    return np.zeros((), SHADOW_CASCADES)
