"""color.glsl: sRGB encoding, Hill's ACES fit, sanitize and luminance, over ordinary
colours, the sRGB threshold, huge radiance (1e6, the half-float limit and beyond, up to
FLT_MAX and Inf), negative values, and for sanitize NaN.

Display encodings are compared with an absolute 1e-5 (a 16-bit display code is 1.5e-5),
luminance with a relative 1e-6, sanitize exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.numerics import reference as ref
from tests.numerics.checks import assert_all_finite, assert_close
from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

OP_SRGB, OP_ACES, OP_SANITIZE, OP_LUMINANCE = 0, 1, 2, 3
NAN, INF = np.float32(np.nan), np.float32(np.inf)
FLT_MAX = np.finfo(np.float32).max
HALF_MAX = np.float32(65504.0)
HUGE = np.array(
    [1e3, 1e4, HALF_MAX, np.nextafter(HALF_MAX, INF), 65505, 1e5, 1e6, 1e10, 1e19, 2e19,
     1e20, 1e30, FLT_MAX, INF],
    np.float32,
)  # fmt: skip


def _ramp() -> np.ndarray:
    """[0, 1] with dense points around the sRGB threshold 0.0031308."""
    around = 0.0031308 + np.linspace(-1e-5, 1e-5, 201)
    return np.unique(np.r_[np.linspace(0, 1, 4097), around, 1e-10, 1e-30]).astype(np.float32)


def _colours(rng: np.random.Generator) -> np.ndarray:
    ordinary = rng.uniform(0, 1, (1000, 3))
    bright = rng.uniform(0, 1, (500, 3)) * 10.0 ** rng.uniform(0, 6, (500, 1))
    huge = np.stack(np.meshgrid(HUGE, [0.0, 0.5, 1e6], [0.0, 1.0], indexing="ij"), -1)
    negative = np.c_[rng.uniform(-1, 0, (100, 1)), rng.uniform(0, 2, (100, 2))]
    return np.r_[
        ordinary, bright, huge.reshape(-1, 3), negative, -huge[..., [0, 0, 0]].reshape(-1, 3)[:14]
    ].astype(np.float32)


@pytest.fixture(scope="module")
def run(vk_ctx) -> dict[str, Case]:
    rng = np.random.default_rng(2)
    b = Batch("tests/numerics_color.comp")
    ramp = _ramp()
    gray = np.repeat(ramp[:, None], 3, axis=1)
    b.add("srgb_ramp", OP_SRGB, len(ramp), a=gray)
    out_of_range = np.array([-INF, -1e6, -1, -1e-30, -0.0, 1.0000001, 1.5, 1e6, INF], np.float32)
    b.add("srgb_outside", OP_SRGB, len(out_of_range), a=np.repeat(out_of_range[:, None], 3, 1))
    colours = _colours(rng)
    b.add("aces", OP_ACES, len(colours), a=colours)
    exposure = np.r_[0.0, np.geomspace(1e-6, 1e8, 2000), HUGE].astype(np.float32)
    b.add("aces_gray", OP_ACES, len(exposure), a=np.repeat(exposure[:, None], 3, axis=1))

    specials = np.array(
        [NAN, -NAN, INF, -INF, -0.0, 0.0, -1e-45, 1e-45, -1, 1, 65503, HALF_MAX, 65505, 1e6,
         FLT_MAX, -FLT_MAX, 0.5],
        np.float32,
    )  # fmt: skip
    triples = np.stack(np.meshgrid(specials, specials, [NAN, 1.0], indexing="ij"), -1)
    b.add("sanitize", OP_SANITIZE, triples.size // 3, a=triples.reshape(-1, 3))
    # luminance is a weighted sum: Inf in is Inf out; it is used on sanitized colours
    finite = colours[np.all(np.abs(colours) <= 1e30, axis=1)]
    b.add("luminance", OP_LUMINANCE, len(finite), a=finite)
    return b.run(vk_ctx)


def test_no_nan_or_inf_in_any_output(run):
    assert_all_finite(run)


def test_srgb_matches_iec_61966_2_1(run):
    case = run["srgb_ramp"]
    assert_close(case.result("x", 3), ref.srgb_encode(case.arg("a", 3)), rtol=0, atol=1e-5)
    got = case.result()[:, 0]
    assert got[0] == 0.0 and abs(got[-1] - 1.0) <= 1e-6


def test_srgb_is_monotonic(run):
    """Non-decreasing over [0, 1], across the switch from the linear segment to the power
    law included (the standard's two pieces meet to within 1e-7)."""
    case = run["srgb_ramp"]
    order = np.argsort(case.arg("a")[:, 0])
    assert np.all(np.diff(case.result()[order, 0]) >= 0)


def test_srgb_clamps_its_input(run):
    case = run["srgb_outside"]
    got = case.result("x", 3)
    assert_close(got, ref.srgb_encode(case.arg("a", 3)), rtol=0, atol=1e-5)
    assert np.all((got >= 0) & (got <= 1))


def test_aces_matches_hill(run):
    case = run["aces"]
    c = case.arg("a", 3)
    # float64 cannot overflow at FLT_MAX^2, but Inf in is Inf / Inf out: the shader's
    # answer there is the limit of the curve, the same as at FLT_MAX
    want = ref.aces_fitted(np.where(np.isinf(c), np.sign(c) * FLT_MAX, c))
    assert_close(case.result("x", 3), want, rtol=0, atol=1e-5, what="aces_fitted")


def test_aces_of_huge_radiance_is_white(run):
    """The shader clamps before squaring: 2e19 and up used to overflow v * v to Inf,
    Inf / Inf gave NaN, and the final clamp turned the brightest pixels black."""
    case = run["aces_gray"]
    x = case.arg("a")[:, 0]
    got = case.result("x", 3)
    assert np.all(got[x >= 1e3] > 0.999)
    np.testing.assert_array_equal(got[x >= 1e6], 1.0)


def test_aces_is_monotonic(run):
    case = run["aces_gray"]
    order = np.argsort(case.arg("a")[:, 0])
    out = case.result("x", 3)[order]
    assert np.all(np.diff(out, axis=0) >= 0)
    want = ref.aces_fitted(np.minimum(case.arg("a", 3), FLT_MAX))
    assert_close(case.result("x", 3), want, rtol=0, atol=1e-5)


def test_sanitize(run):
    case = run["sanitize"]
    got = case.result("x", 3)
    want = ref.sanitize(case.arg("a", 3)).astype(np.float32)
    # Vulkan lets a device flush denormals to zero (NVIDIA does): exact otherwise
    tiny = np.abs(want) < np.finfo(np.float32).tiny
    want[tiny & (got == 0)] = 0.0
    np.testing.assert_array_equal(got, want)
    assert np.all((got >= 0) & (got <= HALF_MAX))


def test_luminance_rec709(run):
    case = run["luminance"]
    c = case.arg("a", 3)
    # negative channels can cancel: an absolute floor of a few ulps of the terms' sum
    floor = 4e-7 * ref.luminance(np.abs(c))
    assert_close(case.result()[:, 0], ref.luminance(c), rtol=1e-6, atol=floor, what="luminance")
