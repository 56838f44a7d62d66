"""punctual.glsl, the light falloff both paths share: KHR_lights_punctual's windowed
inverse square and the spot cone, against float64, at ordinary and extreme distances
(the light at the shading point, 1e-6 m, exactly at and past its range, 1e6 m), cones
narrow to nothing, and directional lights."""

from __future__ import annotations

import numpy as np
import pytest

from tests.numerics.checks import assert_all_finite, assert_close
from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

DIRECTIONAL, POINT, SPOT = 0, 1, 2
MIN_DISTANCE = 1e-4  # PUNCTUAL_MIN_DISTANCE


def reference(case: Case) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(E, distance, L) in float64 from the float32 inputs sent."""
    kind = case.ints()[:, 0]
    a, b, c, d = (case.arg(k) for k in "abcd")
    position, rng, direction, p = a[:, :3], a[:, 3], b[:, :3], d[:, :3]
    to = position - p
    dist = np.maximum(np.linalg.norm(to, axis=1), MIN_DISTANCE)
    L = to / dist[:, None]  # only its direction is compared (and only for directional)
    window = np.where(rng > 0, np.clip(1 - (dist / np.where(rng > 0, rng, 1)) ** 4, 0, 1) ** 2,
                      1.0)
    E = c[:, 2] * window / dist**2
    inner, outer = c[:, 0], c[:, 1]
    edge1 = np.maximum(inner, outer + 1e-4)
    t = np.clip((np.sum(-L * direction, axis=1) - outer) / (edge1 - outer), 0, 1)
    cone = t * t * (3 - 2 * t)
    E = np.where(kind == SPOT, E * cone, E)
    sun = kind == DIRECTIONAL
    E = np.where(sun, c[:, 2], E)
    L = np.where(sun[:, None], -direction, L)
    dist = np.where(sun, 1e30, dist)
    return E, dist, L


@pytest.fixture(scope="module")
def run(vk_ctx) -> dict[str, Case]:
    rng = np.random.default_rng(7)
    b = Batch("tests/numerics_punctual.comp")
    n = 2000
    p = rng.uniform(-5, 5, (n, 3))
    light = p + rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-3, 2, (n, 1))
    ranges = np.where(rng.uniform(size=n) < 0.3, 0.0, rng.uniform(0.5, 50, n))
    b.add("point", POINT, n, ints=POINT, a=np.c_[light, ranges], c=[0.0, 0.0, 100.0], d=p)
    # distances from the light at the point itself to a million metres, range or none
    dist = np.r_[0.0, 1e-9, 1e-6, 1e-5, 1e-4, 2e-4, 1e-2, 1.0, 9.99, 10.0, 10.01, 1e3, 1e6]
    grid = np.stack(np.meshgrid(dist, [0.0, 10.0], indexing="ij"), -1).reshape(-1, 2)
    m = len(grid)
    b.add("distances", POINT, m, ints=POINT, a=np.c_[grid[:, 0], np.zeros((m, 2)), grid[:, 1]],
          c=[0.0, 0.0, 1.0], d=np.zeros((m, 3)))
    # spots pointing down -Y from (0, 2, 0), cones from 0.5 rad down to none at all
    angles = np.linspace(0, 1.2, 241)
    targets = np.c_[2 * np.tan(angles), np.zeros_like(angles), np.zeros_like(angles)]
    for name, inner, outer in (("spot", 0.3, 0.6), ("spot_sharp", 0.4, 0.4),
                               ("spot_closed", 0.0, 0.0)):
        k = len(angles)
        b.add(name, SPOT, k, ints=SPOT, a=[0.0, 2.0, 0.0, 0.0],
              b=[0.0, -1.0, 0.0], c=[np.cos(inner), np.cos(outer), 5.0], d=targets)
    sun = rng.normal(size=(64, 3))
    sun /= np.linalg.norm(sun, axis=1, keepdims=True)
    b.add("directional", DIRECTIONAL, 64, ints=DIRECTIONAL, b=sun, c=[0.0, 0.0, 1e5],
          d=rng.uniform(-1e5, 1e5, (64, 3)))
    return b.run(vk_ctx)


def test_no_nan_or_inf_in_any_output(run):
    assert_all_finite(run)


@pytest.mark.parametrize("name", ["point", "distances", "spot", "spot_sharp", "spot_closed",
                                  "directional"])
def test_matches_float64(run, name):
    case = run[name]
    E, dist, L = reference(case)
    got = case.result("x")
    # 1 - r^4 cancels near the range and the cone's ramp near its edges: there the error
    # is absolute, a few float32 steps of the unwindowed irradiance
    unwindowed = case.arg("c")[:, 2] / np.minimum(dist, 1e15) ** 2
    assert_close(got[:, :3], np.repeat(E[:, None], 3, 1), rtol=2e-5,
                 atol=np.repeat(4e-6 * unwindowed[:, None], 3, 1), what=f"{name} irradiance")
    assert_close(got[:, 3], dist, rtol=1e-6, what=f"{name} distance")
    length = np.linalg.norm(case.arg("a", 3) - case.arg("d", 3), axis=1)
    known = (case.ints()[:, 0] == DIRECTIONAL) | (length > 1e-30)  # else any unit vector
    want = np.where((case.ints()[:, 0] == DIRECTIONAL)[:, None], L,
                    (case.arg("a", 3) - case.arg("d", 3)) / np.maximum(length, 1e-300)[:, None])
    assert_close(case.result("y", 3)[known], want[known], rtol=0, atol=2e-6, what=f"{name} L")
    np.testing.assert_allclose(np.linalg.norm(case.result("y", 3), axis=1), 1.0, atol=1e-5)


def test_falloff_ends_at_the_range_and_is_capped_at_the_light(run):
    case = run["distances"]
    d, rng = case.arg("a")[:, 0], case.arg("a")[:, 3]
    E = case.result("x")[:, 0]
    assert np.all(E[(rng > 0) & (d >= rng)] == 0.0)
    assert np.all(E[(rng > 0) & (d < rng)] > 0.0)
    assert E.max() <= 1.0 / MIN_DISTANCE**2 * (1 + 1e-6)


def test_spot_cones_are_monotonic_and_dark_outside(run):
    for name in ("spot", "spot_sharp", "spot_closed"):
        case = run[name]
        E = case.result("x")[:, 0] * np.linalg.norm(case.arg("d", 3) - [0, 2, 0], axis=1) ** 2
        assert np.all(np.diff(E) <= 1e-6 * E.max()), name  # float32 steps of 1 / d² · d²
        outer = np.arccos(case.arg("c")[0, 1])
        angles = np.arctan2(case.arg("d")[:, 0], 2.0)
        assert np.all(E[angles > outer + 1e-3] == 0.0), name
