"""What the path tracer's images mean for the CLI: rejected-sample counts. (The CPU
display transform for denoised images is the display pass's own: Pass.display_transform.)"""

from __future__ import annotations

import numpy as np


def rejected_samples(radiance: np.ndarray, samples: int) -> int:
    """The radiance image's alpha counts the accepted samples of each pixel."""
    h, w = radiance.shape[:2]
    # summed in float64: a float32 sum over a 720p frame at 1024 spp steps by 64
    return round(samples * w * h - float(radiance[..., 3].sum(dtype=np.float64)))
