"""What the path tracer's output says about itself, on the CPU."""

from __future__ import annotations

import numpy as np

from himalaya.app.pt_output import rejected_samples


def test_rejected_samples_are_exact_at_high_sample_counts():
    # alpha counts each pixel's accepted samples; 720p at 1024 spp is ~9.4e8 in all,
    # where a float32 sum steps by 64
    radiance = np.zeros((720, 1280, 4), np.float32)
    radiance[..., 3] = 1024.0
    radiance[5, 7:44, 3] = 1023.0  # 37 samples rejected
    assert rejected_samples(radiance, 1024) == 37
    radiance[..., 3] = 1024.0
    assert rejected_samples(radiance, 1024) == 0
