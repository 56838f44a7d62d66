"""safe_normalize and perturb_normal on ordinary, tiny, huge, zero, denormal, NaN and Inf
vectors, and normal mapping with degenerate tangents (zero, parallel to N, NaN, w = 0).

Unit vectors are compared componentwise with an absolute 1e-6 (a few float32 ulps of
1), except where the reference direction is itself ill conditioned: a tangent within
~0.05 rad of N leaves Gram-Schmidt a short residual whose direction float32 knows to
~1e-7 / sin(angle). There the shading normal is checked through what does not depend
on the tangent's direction: its angle to N, which glTF fixes as n.z / |n|.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.numerics import reference as ref
from tests.numerics.checks import assert_all_finite, assert_close, unit_rows
from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

OP_PERTURB, OP_SAFE_NORMALIZE = 8, 9
NAN, INF = np.float32(np.nan), np.float32(np.inf)
FLT_MAX = np.finfo(np.float32).max
FLT_MIN = np.finfo(np.float32).tiny  # smallest normal
FALLBACK = np.array([0.0, 1.0, 0.0], np.float32)


def _unit(n: int, rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return (v / np.linalg.norm(v, axis=1, keepdims=True)).astype(np.float32)


def _special_vectors() -> tuple[np.ndarray, np.ndarray]:
    """(vectors, kind): 0 direction expected, 1 fallback expected, 2 either (denormal)."""
    direction = [
        [1, 0, 0],
        [0, -1, 0],
        [0, 0, 1],
        [3, -4, 12],
        [1e-18, 0, 0],
        [1e-20, 2e-20, -2e-20],
        [FLT_MIN, 0, 0],
        [FLT_MIN, FLT_MIN, FLT_MIN],
        [1e15, 0, 0],
        [1e20, -1e20, 5e19],
        [FLT_MAX, 0, 0],
        [FLT_MAX, FLT_MAX, -FLT_MAX],
        [FLT_MAX, 1e-30, 0],
        [1, 1e-30, -1e-30],
    ]
    fallback = [
        [0, 0, 0],
        [-0.0, -0.0, -0.0],
        [NAN, 0, 0],
        [NAN, NAN, NAN],
        [1, NAN, 0],
        [INF, 0, 0],
        [-INF, 1, 0],
        [INF, INF, INF],
        [INF, NAN, 1],
        [FLT_MAX, INF, 0],
    ]
    denormal = [[1e-40, 0, 0], [1e-45, -1e-45, 0], [FLT_MIN / 2, FLT_MIN / 4, 0]]
    vectors = np.array(direction + fallback + denormal, np.float32)
    kind = np.repeat([0, 1, 2], [len(direction), len(fallback), len(denormal)])
    return vectors, kind


@pytest.fixture(scope="module")
def run(vk_ctx) -> dict[str, Case]:
    rng = np.random.default_rng(7)
    b = Batch("tests/numerics_brdf.comp")
    vectors, _ = _special_vectors()
    b.add("sn_special", OP_SAFE_NORMALIZE, len(vectors), a=vectors, b=FALLBACK)
    scales = 10.0 ** rng.uniform(-18, 18, size=(2000, 1))
    b.add("sn_random", OP_SAFE_NORMALIZE, 2000, a=rng.normal(size=(2000, 3)) * scales, b=FALLBACK)

    # ordinary normal mapping: random frames, tangents well away from N
    n = 2000
    normals = _unit(n, rng)
    tangents = rng.normal(size=(n, 3)).astype(np.float32)
    w = rng.choice(np.array([-1.0, 1.0], np.float32), size=n)
    n_ts = np.c_[rng.uniform(-1, 1, size=(n, 2)), rng.uniform(0.05, 1, size=n)]
    scale = rng.choice(np.array([0.0, 0.5, 1.0, 2.0], np.float32), size=n)
    lengths = 10.0 ** rng.uniform(-3, 3, size=(n, 1))  # vertex data need not be unit
    b.add(
        "pn",
        OP_PERTURB,
        n,
        a=normals * lengths,
        b=np.c_[tangents, w],
        c=np.c_[n_ts, scale],
    )

    # degenerate tangents: zero, parallel or antiparallel to N, nearly parallel, NaN and
    # Inf, all with every handedness value including w = 0, -0, NaN and Inf
    m = 600
    normals = _unit(m, rng)
    kind = np.arange(m) % 6
    tilt = rng.normal(size=(m, 3)).astype(np.float32)
    t = np.select(
        [kind[:, None] == k for k in range(6)],
        [
            np.zeros_like(normals),
            normals * 3.0,
            -normals,
            normals + 1e-5 * tilt,
            np.full_like(normals, NAN),
            np.c_[np.full(m, INF), normals[:, 1:]],
        ],
    ).astype(np.float32)
    w = np.array([1.0, -1.0, 0.0, -0.0, NAN, INF, -INF], np.float32)[np.arange(m) % 7]
    n_ts = np.c_[rng.uniform(-1, 1, size=(m, 2)), rng.uniform(0.05, 1, size=m)]
    b.add("pn_degenerate", OP_PERTURB, m, a=normals, b=np.c_[t, w], c=np.c_[n_ts, np.ones(m)])

    # degenerate normals, tangents and normal-map samples: zero, NaN, denormal, huge
    bad_n = np.array(
        [[0, 0, 0], [NAN, 0, 1], [0, 0, 1], [0, 1, 0], [1e-40, 0, 0], [0, 0, 1e30]], np.float32
    )
    bad_t = np.array([[1, 0, 0, 1], [1e-40, 0, 0, 1], [0, 1e-41, 1e-41, -1], [1e30, 1e30, 0, 0]])
    bad_ts = np.array([[0, 0, 0], [0.3, 0.2, 0.9], [NAN, 0, 1], [0, 0, -1]], np.float32)
    grid = np.meshgrid(np.arange(6), np.arange(4), np.arange(4), indexing="ij")
    i, k, j = (g.ravel() for g in grid)
    b.add(
        "pn_bad_inputs",
        OP_PERTURB,
        len(i),
        a=bad_n[i],
        b=bad_t[k].astype(np.float32),
        c=np.c_[bad_ts[j], np.ones(len(i))],
    )
    return b.run(vk_ctx)


def test_no_nan_or_inf_in_any_output(run):
    assert_all_finite(run)


def test_safe_normalize_special_vectors(run):
    case = run["sn_special"]
    _, kind = _special_vectors()
    v = case.rows["a"][:, :3].astype(np.float64)
    for field, fallback in (("x", [0.0, 0.0, 1.0]), ("y", FALLBACK)):
        got = case.result(field, 3)
        np.testing.assert_allclose(unit_rows(got), 1.0, atol=1e-6)
        d = kind == 0
        scaled = v[d] / np.max(np.abs(v[d]), axis=1, keepdims=True)  # no overflow in float64
        np.testing.assert_allclose(got[d], ref.normalize(scaled), atol=1e-6, err_msg=field)
        np.testing.assert_array_equal(got[kind == 1], np.tile(fallback, (np.sum(kind == 1), 1)))
        # only denormal components: the direction, or the fallback where the GPU flushes
        e = kind == 2
        direction = ref.normalize(v[e] * 2.0**140)
        ok = np.all(np.abs(got[e] - direction) < 1e-6, axis=1) | np.all(got[e] == fallback, axis=1)
        assert np.all(ok), got[e]


def test_safe_normalize_keeps_direction_over_36_decades(run):
    case = run["sn_random"]
    v = case.arg("a", 3)
    for field in ("x", "y"):
        assert_close(case.result(field, 3), ref.normalize(v), rtol=0, atol=1e-6, what=field)


def _glTF_normal(n: np.ndarray, t: np.ndarray, n_ts: np.ndarray, scale: np.ndarray):
    """glTF 2.0: normalize(T x + B y + N z), T orthogonalized against N, B = N x T * w."""
    n = ref.normalize(n)
    t4 = t
    t = ref.normalize(t4[:, :3] - n * ref.dot(n, t4[:, :3])[:, None])
    w = np.where(t4[:, 3] < 0, -1.0, 1.0)[:, None]
    b = np.cross(n, t) * w
    m = np.c_[n_ts[:, :2] * scale[:, None], n_ts[:, 2]]
    return ref.normalize(t * m[:, :1] + b * m[:, 1:2] + n * m[:, 2:3])


def _tangent_space_cosine(n_ts: np.ndarray, scale: np.ndarray) -> np.ndarray:
    m = np.c_[n_ts[:, :2] * scale[:, None], n_ts[:, 2]]
    return m[:, 2] / np.linalg.norm(m, axis=1)


def test_perturb_normal_matches_glTF(run):
    case = run["pn"]
    n, t, c = case.arg("a", 3), case.arg("b"), case.arg("c")
    sin_tn = np.linalg.norm(np.cross(ref.normalize(n), ref.normalize(t[:, :3])), axis=1)
    good = sin_tn > 0.05
    assert np.count_nonzero(good) > 1900
    want = _glTF_normal(n, t, c[:, :3], c[:, 3])
    assert_close(case.result("x", 3)[good], want[good], rtol=0, atol=1e-6, what="perturb_normal")
    cosine = ref.dot(case.result("x", 3), ref.normalize(n))
    np.testing.assert_allclose(cosine, _tangent_space_cosine(c[:, :3], c[:, 3]), atol=1e-6)


def test_perturb_normal_with_degenerate_tangents(run):
    """Any frame around N will do, but the normal keeps its angle to N: the old code
    normalized rounding noise along N into a 'tangent' and flipped normals backwards."""
    case = run["pn_degenerate"]
    n, c = case.arg("a", 3), case.arg("c")
    got = case.result("x", 3)
    np.testing.assert_allclose(unit_rows(got), 1.0, atol=1e-6)
    cosine = ref.dot(got, ref.normalize(n))
    want = _tangent_space_cosine(c[:, :3], c[:, 3])
    bad = np.abs(cosine - want) > 1e-5
    assert not np.any(bad), (
        f"{np.count_nonzero(bad)} normals off their angle to N, e.g. tangent "
        f"{case.rows['b'][bad][0]} gave cos {cosine[bad][0]:.6f}, want {want[bad][0]:.6f}"
    )


def test_perturb_normal_with_degenerate_normals_and_samples(run):
    case = run["pn_bad_inputs"]
    got = case.result("x", 3)
    np.testing.assert_allclose(unit_rows(got), 1.0, atol=1e-6)
    n = case.rows["a"][:, :3].astype(np.float64)
    n_ts = case.rows["c"][:, :3]
    # a zero or NaN sample leaves the (safe-normalized) vertex normal; a normal that is
    # zero, NaN or denormal (which the GPU may flush) leaves +Z or its direction
    finite = np.all(np.isfinite(n), axis=1)
    largest = np.max(np.abs(np.where(finite[:, None], n, 0)), axis=1)
    usable = finite & (largest > 1e-37)
    denormal = finite & (largest > 0) & ~usable
    safe_n = np.tile([0.0, 0.0, 1.0], (len(n), 1))
    safe_n[usable] = ref.normalize(n[usable])
    flat = np.all(n_ts == 0, axis=1) | np.any(np.isnan(n_ts), axis=1)
    for i in np.flatnonzero(flat & ~denormal):
        np.testing.assert_allclose(got[i], safe_n[i], atol=1e-6)
    # otherwise the tangent-space z fixes the angle to the normal that was used
    for i in np.flatnonzero(~flat & ~denormal):
        m = n_ts[i].astype(np.float64)
        assert np.dot(got[i], safe_n[i]) == pytest.approx(m[2] / np.linalg.norm(m), abs=1e-6)
