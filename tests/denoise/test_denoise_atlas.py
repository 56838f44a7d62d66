"""OIDN on a lightmap page: a noisy constant chart comes back closer to the constant,
its mean kept, the gutters (filled by dilation) and the sample counts as they were."""

from __future__ import annotations

import numpy as np

from himalaya.scene.lightmap.denoise_atlas import denoise_page


def test_a_noisy_chart_comes_back_flatter_with_its_mean():
    rng = np.random.default_rng(3)
    size = 64
    covered = np.zeros((size, size), bool)
    covered[8:40, 8:56] = True  # one chart, gutters round it
    truth = np.pi * 1000.0  # W/m2: irradiance pi L under a uniform sky of 1000
    e = np.zeros((size, size, 4), np.float32)
    noise = rng.gamma(4.0, 0.25, (size, size)).astype(np.float32)  # mean 1, 50 % spread
    e[covered, :3] = truth * noise[covered, None]
    e[covered, 3] = 4.0
    gutter = np.zeros_like(covered)
    gutter[6:42, 6:58] = True
    gutter &= ~covered
    e[gutter, :3] = truth  # as the dilation fills it
    normal = np.zeros((size, size, 4), np.float32)
    normal[covered, 1] = 1.0
    out = denoise_page(e, normal, covered)
    before = np.abs(e[covered, 0] - truth).mean() / truth
    after = np.abs(out[covered, 0] - truth).mean() / truth
    assert after < 0.5 * before
    assert abs(out[covered, 0].mean() / truth - 1.0) < 0.03
    np.testing.assert_array_equal(out[..., 3], e[..., 3])
    np.testing.assert_array_equal(out[gutter], e[gutter])
    assert np.isfinite(out).all()
