"""GlobalUBO: per-frame data every shader sees at set 0, binding 0 (std140).

The numpy dtype mirrors `shaders/common/frame.glsl`; a GPU test checks every offset.
Matrices are column-major as GLSL stores them: ``data["view"][i][j]`` is column i, row j,
so a matrix M in the usual row-by-column notation is stored as ``M.T``.
"""

from __future__ import annotations

import numpy as np

GLOBAL_UBO = np.dtype(
    {
        "names": [
            "view", "proj", "view_proj", "inv_view", "inv_proj", "camera_position",
            "viewport", "frame", "history_frames", "time", "delta_time",
        ],
        "formats": [
            ("<f4", (4, 4)), ("<f4", (4, 4)), ("<f4", (4, 4)), ("<f4", (4, 4)),
            ("<f4", (4, 4)), ("<f4", 4), ("<u4", 2), "<u4", "<u4", "<f4", "<f4",
        ],
        "offsets": [0, 64, 128, 192, 256, 320, 336, 344, 348, 352, 356],
        "itemsize": 368,
    }
)


def default_frame_data() -> np.ndarray:
    data = np.zeros((), GLOBAL_UBO)
    for m in ("view", "proj", "view_proj", "inv_view", "inv_proj"):
        data[m] = np.eye(4, dtype=np.float32)
    return data
