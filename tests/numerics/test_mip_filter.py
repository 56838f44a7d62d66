"""mip_filter.glsl's guards: hdr_sanitize on all four channels and the Karis weight, over
NaN, signed infinities, negative values, denormals and radiance past the half-float range.
Whatever a source image holds, a downsample or upsample sums only finite values in
[0, 65504], and the Karis weights stay positive, so no division by zero."""

from __future__ import annotations

import numpy as np
import pytest

from tests.numerics.checks import assert_all_finite
from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

SANITIZE, KARIS = 0, 1
HALF_MAX = 65504.0
SPECIAL = np.array(
    [np.nan, np.inf, -np.inf, -1.0, -0.0, 0.0, 1e-45, 1e-38, 0.5, 1.0, 65504.0, 65505.0,
     1e6, 1e30, np.finfo(np.float32).max], np.float32)  # fmt: skip


def _values() -> np.ndarray:
    """Every special value in every channel, with the others ordinary."""
    rng = np.random.default_rng(3)
    rows = [rng.uniform(0, 4, (400, 4)).astype(np.float32)]
    for ch in range(4):
        block = np.tile(np.float32([0.25, 0.5, 1.0, 1.0]), (len(SPECIAL), 1))
        block[:, ch] = SPECIAL
        rows.append(block)
    rows.append(np.repeat(SPECIAL[:, None], 4, axis=1))
    return np.concatenate(rows)


def reference_sanitize(c: np.ndarray) -> np.ndarray:
    c = np.where(np.isnan(c), 0.0, c.astype(np.float64))
    return np.clip(c, 0.0, HALF_MAX)


@pytest.fixture(scope="module")
def run(vk_ctx) -> dict[str, Case]:
    b = Batch("tests/numerics_mip_filter.comp")
    values = _values()
    b.add("sanitize", SANITIZE, len(values), a=values)
    b.add("karis", KARIS, len(values), a=values)
    return b.run(vk_ctx)


def test_no_nan_or_inf_in_any_output(run):
    assert_all_finite(run)


def test_sanitize_is_exact(run):
    case = run["sanitize"]
    got, want = case.result(), reference_sanitize(case.rows["a"])
    # Vulkan lets a device flush denormals to zero (NVIDIA does): exact otherwise
    want[(np.abs(want) < np.finfo(np.float32).tiny) & (got == 0)] = 0.0
    np.testing.assert_array_equal(got, want)


def test_karis_weight_is_positive_and_at_most_one(run):
    case = run["karis"]
    w = case.result()[:, 0]
    rgb = reference_sanitize(case.rows["a"])[:, :3]
    expected = 1.0 / (1.0 + rgb @ np.array([0.2126, 0.7152, 0.0722]))
    np.testing.assert_allclose(w, expected, rtol=1e-6)
    assert (w > 0).all() and (w <= 1).all()
    assert w.min() >= 1.0 / (1.0 + HALF_MAX) * (1 - 1e-6)
