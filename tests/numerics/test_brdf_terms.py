"""The scalar terms of brdf.glsl (D, V, F, roughness and material mapping, energy
compensation) over grids of ordinary and extreme arguments, against reference.py.

Tolerances: relative 1e-4 wherever the term is well conditioned in float32. The one
looser bound is Schlick's scalar form with f90 < f0: near VoH = 0 it returns
f0 - (f0 - f90)(1 - VoH)^5, a difference of nearly equal numbers, and the float32
rounding of 1 - VoH alone (half an ulp of 1, times 5 from the fifth power) moves it by
up to ~3e-7 |f0 - f90|; that absolute floor is added there.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.numerics import reference as ref
from tests.numerics.checks import F32_EPS, assert_all_finite, assert_close
from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

SHADER = "tests/numerics_brdf.comp"
OP_D, OP_V, OP_F3, OP_F1, OP_ALPHA, OP_MATERIAL, OP_ENERGY = 0, 1, 2, 3, 4, 5, 6
OP_SATURATE, OP_G1_OVER_NOV, OP_DIFFUSE_FRESNEL = 10, 11, 12
MIN_ROUGHNESS = 0.045
ALPHAS = np.array([0.0, MIN_ROUGHNESS**2, 0.01, 0.05, 0.1, 0.25, 0.5, 0.75, 1.0], np.float32)
# cosines from 0 to 1, dense at both ends, with the last floats below 1
COSINES = np.unique(
    np.concatenate(
        [
            np.linspace(0.0, 1.0, 41),
            10.0 ** -np.arange(1, 8),
            1.0 - 10.0 ** -np.arange(1, 8),
            np.nextafter(np.float32(1.0), np.float32(0.0)) - np.arange(4) * F32_EPS / 2,
        ]
    ).astype(np.float32)
)
# out of [0, 1]: the functions must stay finite there (callers saturate or clamp)
OUTSIDE = np.array([-0.5, -1e-3, -1e-6, -1e-30, 1.0000001, 1.001, 2.0], np.float32)


def _grid(*axes: np.ndarray) -> list[np.ndarray]:
    return [g.ravel() for g in np.meshgrid(*axes, indexing="ij")]


@pytest.fixture(scope="module")
def run(vk_ctx) -> dict[str, Case]:
    b = Batch(SHADER)
    noh, alpha = _grid(COSINES, ALPHAS)
    b.add("d", OP_D, len(noh), a=np.c_[noh, alpha])
    noh, alpha = _grid(OUTSIDE, ALPHAS)
    b.add("d_outside", OP_D, len(noh), a=np.c_[noh, alpha])

    sparse = COSINES[:: max(1, len(COSINES) // 24)]
    nov, nol, alpha = _grid(np.r_[sparse, 1.0], np.r_[sparse, 1.0], ALPHAS)
    b.add("v", OP_V, len(nov), a=np.c_[nov, nol, alpha])
    nov, nol, alpha = _grid(np.r_[OUTSIDE, 0.0, 0.5], np.r_[OUTSIDE, 0.0, 0.5], ALPHAS)
    b.add("v_outside", OP_V, len(nov), a=np.c_[nov, nol, alpha])

    f0s = np.array([[0, 0, 0], [0.04, 0.04, 0.04], [1, 0.5, 0.02], [1, 1, 1]], np.float32)
    voh = np.r_[COSINES, OUTSIDE]
    k, c = _grid(np.arange(len(f0s)), voh)
    b.add("f3", OP_F3, len(k), a=np.c_[f0s[k], c])
    f0, f90, c = _grid(np.array([0, 0.04, 0.5, 1], np.float32), np.array([0, 0.5, 1]), voh)
    b.add("f1", OP_F1, len(f0), a=np.c_[f0, f90, c])

    rough = np.array(
        [-1, -1e-30, 0, 1e-6, 0.01, 0.0449, MIN_ROUGHNESS, 0.0451, 0.1, 0.5, 0.99, 1, 1.5, 1e30],
        np.float32,
    )
    b.add("alpha", OP_ALPHA, len(rough), a=rough)

    bases = np.array([[1, 1, 1], [0, 0, 0], [0.8, 0.2, 0.1], [0.04, 0.5, 1]], np.float32)
    metal = np.array([-0.5, 0, 0.25, 0.5, 1, 1.5], np.float32)
    k, m = _grid(np.arange(len(bases)), metal)
    b.add("material", OP_MATERIAL, len(k), a=np.c_[bases[k], m])

    albedo = np.array(
        [0, 1e-30, 1e-8, 1e-5, 9.99e-5, 1e-4, 1.01e-4, 1e-3, 0.01, 0.3, 0.7, 0.99, 1, 1.01, 2],
        np.float32,
    )
    split = np.array([0.0, 0.25, 0.5, 1.0], np.float32)  # share of the albedo in dfg.x
    f0e = np.array([[0, 0, 0], [0.04, 0.04, 0.04], [1, 0.5, 0.02], [1, 1, 1]], np.float32)
    e, s, k = _grid(albedo, split, np.arange(len(f0e)))
    b.add("energy", OP_ENERGY, len(e), a=f0e[k], b=np.c_[e * s, e * (1 - s)])

    nov, alpha = _grid(np.r_[COSINES, OUTSIDE], ALPHAS)
    b.add("g1", OP_G1_OVER_NOV, len(nov), a=np.c_[nov, alpha])

    x = np.array([-np.inf, -1, -1e-30, -0.0, 0, 1e-30, 0.5, 1, 1.0000001, 2, np.inf], np.float32)
    b.add("saturate", OP_SATURATE, len(x), a=x)

    k, nov = _grid(np.arange(len(f0s)), np.r_[COSINES, OUTSIDE])
    b.add("diffuse_fresnel", OP_DIFFUSE_FRESNEL, len(k), a=np.c_[f0s[k], nov])
    return b.run(vk_ctx)


def test_no_nan_or_inf_in_any_output(run):
    assert_all_finite(run)


def test_d_ggx_matches_walter(run):
    case = run["d"]
    noh, alpha = case.arg("a", 1)[:, 0], case.arg("a")[:, 1]
    got = case.result()[:, 0]
    lobe = alpha > 0
    assert_close(
        got[lobe],
        ref.ggx_d(noh[lobe], alpha[lobe]),
        rtol=1e-4,
        what="D_GGX",
        inputs={"NoH": noh[lobe], "alpha": alpha[lobe]},
    )
    # alpha = 0 is a delta at NoH = 1: zero everywhere else, finite there
    assert np.all(got[~lobe & (noh < 1)] == 0)


def test_d_ggx_peak_of_the_sharpest_lobe(run):
    """At the clamp roughness the peak 1 / (pi alpha^2) = 77624.7; the textbook form
    (NoH^2 (a2 - 1) + 1) lost 0.6% there and 0.6% one ulp below NoH = 1."""
    case = run["d"]
    noh, alpha = case.arg("a")[:, 0], case.arg("a")[:, 1]
    sharp = (alpha == np.float32(MIN_ROUGHNESS**2)) & (noh > 0.999999)
    assert np.count_nonzero(sharp) >= 4
    assert_close(case.result()[sharp, 0], ref.ggx_d(noh[sharp], alpha[sharp]), rtol=2e-6)


def test_d_ggx_outside_its_domain_is_finite_and_non_negative(run):
    assert np.all(run["d_outside"].result()[:, 0] >= 0)


def test_v_smith_correlated_matches_heitz(run):
    case = run["v"]
    nov, nol, alpha = (case.arg("a")[:, k] for k in range(3))
    got = case.result()[:, 0]
    want = ref.smith_visibility(nov, nol, alpha)
    # N.V = N.L = 0, or one of them 0 with alpha 0, is infinite: the shader's guard caps it
    finite = np.isfinite(want)
    assert_close(
        got[finite],
        want[finite],
        rtol=1e-4,
        what="V_SmithGGXCorrelated",
        inputs={"NoV": nov[finite], "NoL": nol[finite], "alpha": alpha[finite]},
    )
    assert np.all(got[~finite] >= 1e11)


def test_v_smith_is_symmetric_and_finite_outside_the_domain(run):
    case = run["v"]
    nov, nol, alpha = (case.arg("a")[:, k] for k in range(3))
    got = case.result()[:, 0]
    table = {(a, b, c): g for a, b, c, g in zip(nov, nol, alpha, got, strict=True)}
    # symmetric up to rounding: a compiler may contract the two products into FMAs in
    # different orders (NVIDIA's does), lavapipe's result is bit-symmetric
    for (a, b, c), g in table.items():
        mirror = table[(b, a, c)]
        assert abs(mirror - g) <= 4 * F32_EPS * max(abs(g), abs(mirror)), (a, b, c, g, mirror)
    assert np.all(run["v_outside"].result()[:, 0] >= 0)


def test_schlick_vec3_matches_schlick_1994(run):
    case = run["f3"]
    f0, voh = case.arg("a", 3), case.arg("a")[:, 3]
    assert_close(
        case.result("x", 3),
        ref.schlick(f0, 1.0, voh[:, None]),
        rtol=1e-4,
        what="F_Schlick(vec3)",
        inputs={"f0": f0, "VoH": voh},
    )


def test_schlick_scalar_matches_schlick_1994(run):
    case = run["f1"]
    f0, f90, voh = (case.arg("a")[:, k] for k in range(3))
    floor = 3.0 * F32_EPS * np.abs(f90 - f0) * (f90 < f0)  # see the module docstring
    assert_close(
        case.result()[:, 0],
        ref.schlick(f0, f90, voh),
        rtol=1e-4,
        atol=floor,
        what="F_Schlick(f0, f90)",
        inputs={"f0": f0, "f90": f90, "VoH": voh},
    )


def test_schlick_endpoints_are_exact(run):
    """F(VoH >= 1) = f0 and F(VoH <= 0) = f90, exactly: both clamp before the power."""
    case = run["f1"]
    f0, f90, voh = (case.arg("a")[:, k] for k in range(3))
    got = case.result()[:, 0]
    np.testing.assert_array_equal(got[voh >= 1], f0[voh >= 1].astype(np.float32))
    np.testing.assert_array_equal(got[voh <= 0], f90[voh <= 0].astype(np.float32))


def test_perceptual_roughness_is_clamped_then_squared(run):
    case = run["alpha"]
    rough = case.arg("a")[:, 0]
    got = case.result()[:, 0]
    assert_close(got, ref.perceptual_to_alpha(rough, MIN_ROUGHNESS), rtol=1e-6, what="alpha")
    # the clamp itself: everything at or below the minimum maps to the same float
    low = got[rough <= MIN_ROUGHNESS]
    assert np.all(low == np.float32(MIN_ROUGHNESS) * np.float32(MIN_ROUGHNESS))
    assert np.all(got[rough >= 1] == 1.0)
    assert np.all(np.diff(got[np.argsort(rough)]) >= 0)


def test_glTF_f0_and_diffuse_colour(run):
    case = run["material"]
    base, metal = case.arg("a", 3), case.arg("a")[:, 3]
    assert_close(case.result("x", 3), ref.specular_f0(base, metal), rtol=1e-6, atol=1e-8)
    assert_close(case.result("y", 3), ref.diffuse_color(base, metal), rtol=1e-6, atol=1e-8)


def test_energy_compensation(run):
    case = run["energy"]
    f0, dfg = case.arg("a", 3), case.arg("b", 2)
    got = case.result("x", 3)
    # the shader bounds the albedo to [1e-4, 1]: below it the factor would be unbounded,
    # above it (a LUT rounding up) the factor would take energy away
    albedo = np.clip(np.float32(dfg[:, 0]) + np.float32(dfg[:, 1]), 1e-4, 1.0)
    assert_close(got, ref.energy_compensation(f0, albedo), rtol=1e-5, what="energy_compensation")
    assert np.all(got >= 1.0)
    assert np.all(got <= 1.0 + f0 * (1e4 - 1) * (1 + 1e-5))


def _mean_diffuse_fresnel(f0: np.ndarray, nov: float, n: int = 256) -> np.ndarray:
    """The cosine-weighted hemispherical mean of eval_brdf's diffuse weight 1 - F(v.h),
    by a midpoint quadrature in (theta, phi) over directions of light."""
    theta = (np.arange(n) + 0.5) / n * np.pi / 2
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    light = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    view = np.array([np.sqrt(max(0.0, 1.0 - nov * nov)), 0.0, nov])
    half = light + view
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    fc = (1.0 - np.clip((half * view).sum(-1), 0.0, 1.0)) ** 5
    w = np.cos(t) * np.sin(t) * (np.pi / 2 / n) * (2 * np.pi / (2 * n)) / np.pi
    mean_fc = float((fc * w).sum() / w.sum())
    return (1.0 - f0) * (1.0 - mean_fc)


def test_diffuse_fresnel_weight_is_the_mean_of_one_minus_f(run):
    """Image-based and baked diffuse light are weighted as the path tracer weights its
    diffuse lobe per sample: within 1e-3 of the quadrature, for every f0 and N.V (out
    of [0, 1] saturated)."""
    case = run["diffuse_fresnel"]
    f0, nov = case.arg("a", 3), case.arg("a", 4)[:, 3]
    got = case.result("x", 3)
    want = np.array([_mean_diffuse_fresnel(f.astype(np.float64), float(np.clip(c, 0, 1)))
                     for f, c in zip(f0, nov, strict=True)])
    assert_close(got, want, atol=1e-3, rtol=0.0, what="diffuse_fresnel_weight")


def test_saturate(run):
    case = run["saturate"]
    np.testing.assert_array_equal(
        case.result()[:, 0], np.clip(case.arg("a")[:, 0], 0.0, 1.0).astype(np.float32)
    )


def test_smith_g1_over_nov(run):
    """G1(V) / N.V from Heitz's Lambda; N.V <= 0 is treated as 0, where the limit is
    2 / alpha (and the guard's 2e12 for alpha = 0)."""
    case = run["g1"]
    nov, alpha = case.arg("a")[:, 0], case.arg("a")[:, 1]
    got = case.result()[:, 0]
    inside = (nov > 0) & (nov <= 1)
    want = ref.smith_g1(nov[inside], alpha[inside]) / nov[inside]
    assert_close(got[inside], want, rtol=1e-4, what="G1/NoV")
    edge = (nov <= 0) & (alpha > 0)
    assert_close(got[edge], 2 / alpha[edge], rtol=1e-4, what="G1/NoV at N.V <= 0")
    assert np.all(got > 0)
