"""Edge cases that GLSL mutation testing (tools/mutate_glsl.py) found unchecked in
shaders/common: the spot cone's ramp when inner == outer, the handedness of to_world,
GGX visible-normal densities on the horizon, and perturb_normal's documented fallbacks
(a bitangent sign of 0 counts as +1, tangents within 1e-4 rad of N, a normal along
(1, 1, 0)). References are float64 numpy written from the functions' contracts."""

from __future__ import annotations

import numpy as np
import pytest

from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

SPOT = 2
OP_TO_WORLD, OP_VNDF_PDF = 2, 6
OP_PERTURB = 8
CONE = 0.4  # rad, inner == outer: the sharpest cone a file can give
RAMP = 1e-4  # the width in cos(angle) the shader gives such a cone (punctual.glsl)
RAMP_POINTS = (0.25, 0.5, 0.75)  # where in that ramp the targets sit


def _spot_targets() -> np.ndarray:
    cos_edge = float(np.float32(np.cos(CONE)))
    angles = np.arccos(cos_edge + RAMP * np.array(RAMP_POINTS))
    return np.c_[2.0 * np.tan(angles), np.zeros((len(angles), 2))]


def _tilted(n: np.ndarray, angle: float) -> np.ndarray:
    """A unit vector at ``angle`` rad from unit ``n``, rotated about a perpendicular."""
    side = np.cross(n, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    return np.cos(angle) * n + np.sin(angle) * side


# normals along which a wrong fallback axis would be parallel to N
DIAGONALS = np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 1.0]]) / np.sqrt(2.0)
N_TILTED = np.array([0.3, 0.4, np.sqrt(1 - 0.25)])
N_TS = np.array([0.6, -0.3, 0.74])  # a tangent-space normal that leans: the frame shows


@pytest.fixture(scope="module")
def runs(vk_ctx) -> dict[str, Case]:
    punctual = Batch("tests/numerics_punctual.comp")
    targets = _spot_targets()
    c = float(np.cos(CONE))
    k = len(targets)

    def rows(*v: float) -> np.ndarray:  # one value per row would be read as a column
        return np.tile(v, (k, 1))

    punctual.add("spot_ramp", SPOT, k, ints=SPOT, a=rows(0.0, 2.0, 0.0, 0.0),
                 b=rows(0.0, -1.0, 0.0), c=rows(c, c, 5.0), d=targets)

    sampling = Batch("tests/numerics_sampling.comp")
    rng = np.random.default_rng(11)
    n = rng.normal(size=(64, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for k, axis in enumerate(np.eye(3)):
        sampling.add(f"to_world {k}", OP_TO_WORLD, len(n), a=axis, b=n)
    # N.H = 0 (H on the horizon) with V.H > 0, and V.H = 0 with H above the surface
    V = np.array([[0.6, 0.0, 0.8]])
    H_horizon = np.array([[1.0, 0.0, 0.0]])
    # V.H just below 0, H.z > 0: exactly 0 is not portable (a GPU that fuses the dot
    # product's multiply-adds lands on either side of it), just below is
    H_grazing_v = np.array([[-0.8, 0.0, 0.5995]])
    sampling.add("pdf horizon", OP_VNDF_PDF, 1, a=[0.8, 0.0, 0.6, 0.25], b=V, c=H_horizon)
    sampling.add("pdf v.h = 0", OP_VNDF_PDF, 1, a=[0.8, 0.6, 0.0, 0.25], b=V, c=H_grazing_v)

    brdf = Batch("tests/numerics_brdf.comp")
    T = np.r_[_tilted(N_TILTED, 0.7), 0.0]
    brdf.add("sign 0", OP_PERTURB, 1, a=N_TILTED, b=T, c=np.r_[N_TS, 1.0])
    brdf.add("sign +1", OP_PERTURB, 1, a=N_TILTED, b=np.r_[T[:3], 1.0], c=np.r_[N_TS, 1.0])
    # 9e-5 rad from N: inside the documented 1e-4 rad, so the same frame as no tangent
    near = np.r_[_tilted(N_TILTED, 9e-5), 1.0]
    brdf.add("near N", OP_PERTURB, 1, a=N_TILTED, b=near, c=np.r_[N_TS, 1.0])
    brdf.add("no tangent", OP_PERTURB, 1, a=N_TILTED, b=[0.0, 0.0, 0.0, 1.0],
             c=np.r_[N_TS, 1.0])
    brdf.add("diagonal N", OP_PERTURB, len(DIAGONALS), a=DIAGONALS,
             b=np.tile([0.0, 0.0, 0.0, 1.0], (len(DIAGONALS), 1)),
             c=np.tile(np.r_[N_TS, 1.0], (len(DIAGONALS), 1)))
    return {**punctual.run(vk_ctx), **sampling.run(vk_ctx), **brdf.run(vk_ctx)}


def test_a_sharp_spot_ramps_smoothly_over_its_guard_band(runs):
    case = runs["spot_ramp"]
    light, p = case.arg("a", 3), case.arg("d", 3)
    to = light - p
    d = np.linalg.norm(to, axis=1)
    cos_angle = np.sum(-(to / d[:, None]) * [0.0, -1.0, 0.0], axis=1)
    outer = case.arg("c")[:, 1]
    t = np.clip((cos_angle - outer) / RAMP, 0.0, 1.0)
    want = 5.0 / d**2 * t * t * (3.0 - 2.0 * t)
    got = case.result("x")[:, 0]
    # float32 cosines carry ~1e-7 of the 1e-4 ramp: a few per cent at most
    np.testing.assert_allclose(got, want, rtol=0.03)
    assert np.all((got * d**2 / 5.0 > 0.05) & (got * d**2 / 5.0 < 0.95))


def test_to_world_is_a_rotation_not_a_reflection(runs):
    x, y, z = (runs[f"to_world {k}"].result("x", 3) for k in range(3))
    n = runs["to_world 0"].arg("b", 3)
    np.testing.assert_allclose(z, n, atol=2e-6)
    # right-handed: x' cross y' is z', as it is for the local frame
    np.testing.assert_allclose(np.cross(x, y), z, atol=1e-5)


@pytest.mark.parametrize("name", ["pdf horizon", "pdf v.h = 0"])
def test_vndf_densities_vanish_on_the_horizon(runs, name):
    got = runs[name].result("x")[0]
    if name == "pdf horizon":
        # D_V(H) = G1(V) max(0, V.H) D(H) chi+(N.H) / N.V: no density where N.H = 0
        assert got[0] == 0.0 and got[1] == 0.0 and got[2] == 0.0
    else:
        # the reflected density D_V(H) / (4 V.H) keeps chi+(V.H): none where V.H <= 0
        assert got[2] == 0.0


def test_a_bitangent_sign_of_zero_counts_as_plus_one(runs):
    np.testing.assert_array_equal(runs["sign 0"].result("x", 3), runs["sign +1"].result("x", 3))
    flipped = runs["sign +1"].result("x", 3)
    assert np.isfinite(flipped).all()


def test_a_tangent_within_1e4_rad_of_the_normal_takes_the_fallback_frame(runs):
    near, none = runs["near N"].result("x", 3), runs["no tangent"].result("x", 3)
    np.testing.assert_allclose(near, none, atol=1e-6)


def test_the_fallback_frame_of_a_diagonal_normal_is_finite_and_unit(runs):
    got = runs["diagonal N"].result("x", 3)
    assert np.isfinite(got).all()
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=1e-6)
    # a tilted tangent-space normal leans the result away from N
    assert np.all(np.sum(got * DIAGONALS, axis=1) < 0.9)
