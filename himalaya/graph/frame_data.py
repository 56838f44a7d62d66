"""GlobalUBO: per-frame data every shader sees at set 0, binding 0 (std140).

The numpy dtype mirrors `shaders/common/frame.glsl`; a GPU test checks every offset.
Matrices are column-major as GLSL stores them: ``data["view"][i][j]`` is column i, row j,
so a matrix M in the usual row-by-column notation is stored as ``M.T``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from himalaya.rhi.structs import struct_dtype

_FIELDS: list[tuple[str, object, int]] = [
    ("view", ("<f4", (4, 4)), 0),
    ("proj", ("<f4", (4, 4)), 64),
    ("view_proj", ("<f4", (4, 4)), 128),
    ("inv_view", ("<f4", (4, 4)), 192),
    ("inv_proj", ("<f4", (4, 4)), 256),
    ("camera_position", ("<f4", 4), 320),
    ("viewport", ("<u4", 2), 336),
    ("frame", "<u4", 344),
    # frames accumulated since the last accumulation reset (camera move, parameter change)
    ("accumulated_frames", "<u4", 348),
    ("time", "<f4", 352),
    ("delta_time", "<f4", 356),
    ("camera_near", "<f4", 360),
    ("camera_far", "<f4", 364),  # 0: infinite reverse-Z projection
    # the sun: xyz the direction its light travels, w 1 when the scene has one
    ("sun_direction", ("<f4", 4), 368),
    ("sun_radiance", ("<f4", 4), 384),  # rgb: illuminance (lux) times colour
    ("light_count", "<u4", 400),
    ("env_cubemap", "<u4", 404),  # bindless cubemap indices; 0: black
    ("irradiance_cubemap", "<u4", 408),
    ("prefiltered_cubemap", "<u4", 412),
    ("brdf_lut", "<u4", 416),  # bindless 2D texture index
    ("prefiltered_mips", "<f4", 420),
    ("env_intensity", "<f4", 424),
    ("flags", "<u4", 428),
    # linear scale from scene radiance to the display's [0, 1]: 1 / (1.2 * 2^EV100)
    ("exposure", "<f4", 432),
    ("sun_light", "<u4", 436),  # index + 1 of the sun in the light buffer; 0: no sun
    # frames of valid history behind this one: 0 after a build, a resize or invalidation
    ("history_valid_frames", "<u4", 440),
    ("iteration", "<u4", 444),  # a job's iteration index (tile, probe, sample); 0 else
    ("prev_view_proj", ("<f4", (4, 4)), 448),  # last frame's view_proj, for reprojection
    # xy: this frame's sub-pixel offset in pixels (Halton 2, 3 in [-0.5, 0.5)), zw: the
    # same in NDC; zero unless the pipeline's settings ask for jitter
    ("jitter", ("<f4", 4), 512),
]

GLOBAL_UBO = struct_dtype(_FIELDS, 528)
JITTER_PERIOD = 16  # frames before the Halton sequence repeats


def halton(index: int, base: int) -> float:
    """The radical inverse of ``index`` in ``base`` (index >= 1), in (0, 1)."""
    f, r = 1.0, 0.0
    while index > 0:
        f /= base
        r += f * (index % base)
        index //= base
    return r


def jitter_offset(frame: int) -> tuple[float, float]:
    """Frame ``frame``'s sub-pixel offset in pixels: Halton (2, 3), centred on 0."""
    i = frame % JITTER_PERIOD + 1
    return (halton(i, 2) - 0.5, halton(i, 3) - 0.5)


def default_frame_data() -> np.ndarray:
    data = np.zeros((), GLOBAL_UBO)
    for m in ("view", "proj", "view_proj", "inv_view", "inv_proj", "prev_view_proj"):
        data[m] = np.eye(4, dtype=np.float32)
    data["env_intensity"] = 1.0
    data["exposure"] = 1.0
    return data


def write_camera(fd: np.ndarray, camera: Any) -> None:
    """A himalaya.scene.camera.View into a GlobalUBO record (GLSL wants the transposes)."""
    fd["view"] = camera.view.T
    fd["proj"] = camera.proj.T
    fd["view_proj"] = camera.view_proj.T
    fd["inv_view"] = camera.inv_view.T
    fd["inv_proj"] = camera.inv_proj.T
    fd["camera_position"] = (*camera.position, 1.0)
    fd["camera_near"] = camera.near
    fd["camera_far"] = camera.far or 0.0
