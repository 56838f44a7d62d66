"""The references checked against what the literature says of them, without a GPU:
normalizations, closed forms, known values and identities. A reference that is wrong
here would make every GPU comparison meaningless."""

from __future__ import annotations

import numpy as np
import pytest

from tests.numerics import reference as ref

ALPHAS = (0.045**2, 0.01, 0.1, 0.5, 1.0)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_ggx_projected_area_is_one(alpha):
    """int D(h) cos(theta_h) dw = 1 (Walter 2007 eq. 4), in theta = atan(alpha s)."""
    x, w = ref.gauss_legendre_01(400, 8)
    s, ds = x / (1 - x), w / (1 - x) ** 2  # s over [0, inf)
    theta = np.arctan(alpha * s)
    dtheta = alpha / (1 + (alpha * s) ** 2) * ds
    c = np.cos(theta)
    total = np.sum(ref.ggx_d(c, alpha) * c * np.sin(theta) * dtheta) * 2 * np.pi
    assert total == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_smith_identities(alpha):
    c = np.linspace(0.01, 1, 100)
    nov, nol = np.meshgrid(c, c, indexing="ij")
    g1v, g1l = ref.smith_g1(nov, alpha), ref.smith_g1(nol, alpha)
    g2 = ref.smith_g2_correlated(nov, nol, alpha)
    # height correlation: more shadowing than one direction alone, less than independent
    assert np.all(g2 <= np.minimum(g1v, g1l) + 1e-15)
    assert np.all(g2 >= g1v * g1l - 1e-15)
    # the rearranged form the shaders use (Filament, Heitz 2014 eq. 99 multiplied out)
    a2 = alpha * alpha
    closed = 0.5 / (
        nol * np.sqrt(nov * nov * (1 - a2) + a2) + nov * np.sqrt(nol * nol * (1 - a2) + a2)
    )
    np.testing.assert_allclose(ref.smith_visibility(nov, nol, alpha), closed, rtol=1e-12)


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("theta", (0.0, 45.0, 80.0, 89.9))
def test_vndf_normalization_and_heitz_sampler(alpha, theta):
    """D_V integrates to 1 over the cells the GPU tests use, and Heitz's construction
    (the furnace's quadrature map) produces it: a 50k-sample chi-square in numpy."""
    v = np.array([np.sin(np.radians(theta)), 0.0, np.cos(np.radians(theta))])
    edges = np.linspace(0, 1, 9)
    prob = ref.bin_probabilities(lambda h: ref.ggx_vndf_pdf(v, h, alpha), edges, edges, alpha)
    assert prob.sum() == pytest.approx(1.0, abs=1e-5)
    rng = np.random.default_rng(1)
    h = ref.ggx_vndf_sample(v, rng.random((50_000, 2)), alpha)
    u = ref.u_coordinates(h, alpha)
    counts, _, _ = np.histogram2d(u[:, 0], u[:, 1], bins=[edges, edges])
    expected = prob * len(h)
    keep = expected > 5
    chi2 = np.sum((counts[keep] - expected[keep]) ** 2 / expected[keep])
    assert chi2 < 64 + 6 * np.sqrt(2 * 64), chi2


def test_cells_of_the_ggx_half_density_are_equal():
    edges = np.linspace(0, 1, 9)
    for alpha in (1.0, 0.1, 0.045**2):
        prob = ref.bin_probabilities(lambda h, a=alpha: ref.ggx_half_pdf(h, a), edges, edges, alpha)
        np.testing.assert_allclose(prob, 1 / 64, rtol=1e-9)
    # alpha = 1 is the cosine distribution
    prob = ref.bin_probabilities(ref.cosine_pdf, edges, edges, 1.0)
    np.testing.assert_allclose(prob, 1 / 64, rtol=1e-9)


def test_walter_sampler_inverts_the_cell_map():
    rng = np.random.default_rng(0)
    u = rng.random((1000, 2))
    for alpha in ALPHAS:
        np.testing.assert_allclose(
            ref.u_coordinates(ref.ggx_half_sample(u, alpha), alpha), u, atol=1e-9
        )


def test_single_scattering_albedo_at_alpha_one():
    """With F = 1, alpha = 1 and V = N the GGX albedo is 1 - ln 2 in closed form
    (D = 1 / pi, G2 = 2 N.L / (1 + N.L)); the furnace quadrature must find it."""
    u, weights = ref.square_rule(16, 4)
    n, v = np.array([0, 0, 1.0]), np.array([0, 0, 1.0])
    dirs = ref.albedo_directions(v, 1.0, u)
    _, spec = ref.gltf_brdf(n, v, dirs["specular"], np.ones(3), 1.0, 1.0)
    nol = np.maximum(dirs["specular"][:, 2], 0)
    albedo = np.sum(weights * spec[:, 0] * nol * dirs["specular_inv_pdf"])
    assert albedo == pytest.approx(1 - np.log(2), abs=3e-4)


def test_lambert_albedo_is_the_diffuse_colour():
    u, weights = ref.square_rule(16, 4)
    dirs = ref.albedo_directions(np.array([0.6, 0, 0.8]), 0.25, u)
    total = np.sum(weights * (1 / np.pi) * dirs["diffuse"][:, 2] * dirs["diffuse_inv_pdf"])
    assert total == pytest.approx(1.0, abs=1e-12)


def test_schlick_endpoints_and_glTF_material():
    assert ref.schlick(0.04, 1.0, 1.0) == 0.04
    assert ref.schlick(0.04, 1.0, 0.0) == 1.0
    base = np.array([[0.5, 0.25, 1.0]])
    np.testing.assert_allclose(ref.specular_f0(base, np.array([0.0])), [[0.04] * 3])
    np.testing.assert_allclose(ref.specular_f0(base, np.array([1.0])), base)
    np.testing.assert_allclose(ref.diffuse_color(base, np.array([1.0])), 0)


def test_radical_inverse_known_values():
    i = np.array([0, 1, 2, 3, 4, 5, 6, 7, 2**31])
    np.testing.assert_array_equal(
        ref.radical_inverse(i), [0, 0.5, 0.25, 0.75, 0.125, 0.625, 0.375, 0.875, 2**-32]
    )
    assert ref.radical_inverse_f32(np.array([2**32 - 1]))[0] == np.float32(1 - 2**-24)


def test_srgb_known_values():
    np.testing.assert_allclose(
        ref.srgb_encode(np.array([0.0, 0.0031308, 0.18, 0.5, 1.0])),
        [0.0, 0.040449936, 0.461356129, 0.735356983, 1.0],
        atol=1e-8,
    )
    # the two pieces of IEC 61966-2-1 meet at the threshold to within 1e-7
    t = 0.0031308
    assert abs(12.92 * t - (1.055 * t ** (1 / 2.4) - 0.055)) < 1e-7


def test_aces_matrices_preserve_white():
    np.testing.assert_allclose(ref.ACES_INPUT.sum(axis=1), 1.0, atol=1e-5)
    np.testing.assert_allclose(ref.ACES_OUTPUT.sum(axis=1), 1.0, atol=1e-5)
    out = ref.aces_fitted(np.array([[0.0, 0.0, 0.0], [1e9, 1e9, 1e9]]))
    np.testing.assert_allclose(out[0], 0.0, atol=1e-3)
    np.testing.assert_array_equal(out[1], 1.0)


def test_sanitize_and_luminance():
    np.testing.assert_array_equal(
        ref.sanitize(np.array([np.nan, -np.inf, np.inf, -1.0, 1e6, 3.0])),
        [0, 0, 65504, 0, 65504, 3],
    )
    assert ref.luminance(np.array([1.0, 1.0, 1.0])) == pytest.approx(1.0)
