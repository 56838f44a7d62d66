"""sampling.glsl: Hammersley points bit for bit, the orthonormal basis, and the cosine,
GGX half-vector and GGX visible-normal samplers against their densities.

Every sampler must return unit vectors (1e-6) in the upper hemisphere for any u in
[0, 1]^2, u = 1 included. Distributions are checked with a chi-square test on an 8 x 8
grid of equal-probability cells for the GGX half-vector density (for the cosine that is
alpha = 1), whose expected counts come from integrating each density over each cell
(reference.bin_probabilities). The threshold is z < 4.5 under the Wilson-Hilferty
approximation (p ~ 3e-6): generous, yet a wrong alpha, a missing Jacobian or a lobe
rounded to a few values of theta fails it by orders of magnitude. Samplers with a closed
form inverse CDF (cosine, Walter's GGX) are also compared point by point.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.numerics import reference as ref
from tests.numerics.checks import F32_EPS, assert_all_finite, assert_close, unit_rows
from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

OP_HAMMERSLEY, OP_BASIS, OP_TO_WORLD, OP_COSINE, OP_GGX_HALF, OP_VNDF, OP_VNDF_PDF = range(7)
MIN_ALPHA = np.float32(0.045) * np.float32(0.045)
ALPHAS = (float(MIN_ALPHA), 0.1, 0.5, 1.0)
VIEW_ANGLES = (0.0, 45.0, 80.0, 89.9)  # degrees from the normal
SAMPLES = 4096
CELLS = 8  # per axis
ONE_MINUS_EPS = np.float32(1.0) - np.float32(2.0**-24)
EDGE_U = np.array(
    [[u1, u2] for u1 in (0.0, 0.5, ONE_MINUS_EPS, 1.0) for u2 in (0.0, 0.25, ONE_MINUS_EPS, 1.0)],
    np.float32,
)


def _view(theta_deg: float) -> np.ndarray:
    t = np.radians(theta_deg)
    return np.array([np.sin(t), 0.0, np.cos(t)], np.float32)


def _random_u(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.random((n, 2), dtype=np.float32)  # [0, 1) in float32 itself


@pytest.fixture(scope="module")
def run(vk_ctx) -> dict[str, Case]:
    rng = np.random.default_rng(5)
    b = Batch("tests/numerics_sampling.comp")

    special = np.array(
        [0, 1, 2, 3, 2**23, 2**24 - 1, 2**24, 2**24 + 1, 2**25 - 1, 2**31, 2**32 - 2, 2**32 - 1],
        np.uint64,
    )
    i = np.r_[special, rng.integers(0, 2**32, 4000, dtype=np.uint64)]
    n = np.r_[
        np.full(len(special), 2**32 - 1, np.uint64),
        rng.integers(1, 2**32, 4000, dtype=np.uint64),
    ]
    i = np.minimum(i, n - 1)  # hammersley(i, n) is defined for i < n
    powers = np.uint64(1) << rng.integers(0, 32, 1000).astype(np.uint64)
    i = np.r_[i, rng.integers(0, 2**32, 1000, dtype=np.uint64) % powers, np.arange(1024)]
    n = np.r_[n, powers, np.full(1024, 1024, np.uint64)]
    b.add("hammersley", OP_HAMMERSLEY, len(i), ints=np.c_[i, n])

    v = rng.normal(size=(10000, 3))
    v = (v / np.linalg.norm(v, axis=1, keepdims=True)).astype(np.float32)
    axes = np.array(
        [[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [1, 0, -0.0]],
        np.float32,
    )
    near_minus_z = np.array(
        [[1e-4, 0, -1], [0, 1e-7, -1], [1e-20, -1e-20, -1], [3e-4, 4e-4, -1]], np.float64
    )
    near_minus_z = (near_minus_z / np.linalg.norm(near_minus_z, axis=1, keepdims=True)).astype(
        np.float32
    )
    basis_in = np.r_[axes, near_minus_z, -near_minus_z, v]
    b.add("basis", OP_BASIS, len(basis_in), a=basis_in)
    local = rng.normal(size=(len(basis_in), 3)).astype(np.float32)
    b.add("to_world", OP_TO_WORLD, len(basis_in), a=local, b=basis_in)

    b.add("cosine", OP_COSINE, SAMPLES, a=_random_u(rng, SAMPLES))
    b.add("cosine_edges", OP_COSINE, len(EDGE_U), a=EDGE_U)
    for alpha in (0.0, *ALPHAS):
        b.add(
            f"ggx {alpha}",
            OP_GGX_HALF,
            SAMPLES,
            a=np.c_[_random_u(rng, SAMPLES), [alpha] * SAMPLES],
        )
        b.add(
            f"ggx edges {alpha}", OP_GGX_HALF, len(EDGE_U), a=np.c_[EDGE_U, [alpha] * len(EDGE_U)]
        )
    views = [*(_view(t) for t in VIEW_ANGLES), np.array([1, 0, 0], np.float32)]
    views.append(np.array([0.6, 0.0, -0.8], np.float32))  # below the horizon: grazing
    for alpha in (0.0, *ALPHAS):
        for k, view in enumerate(views):
            m = SAMPLES if (alpha > 0 and k < len(VIEW_ANGLES)) else 256
            u = _random_u(rng, m)
            b.add(f"vndf {alpha} {k}", OP_VNDF, m, a=np.c_[u, [alpha] * m], b=view)
            e = len(EDGE_U)
            b.add(f"vndf edges {alpha} {k}", OP_VNDF, e, a=np.c_[EDGE_U, [alpha] * e], b=view)

    # the densities on a grid of (V, H), H over the whole sphere including below
    h = rng.normal(size=(3000, 3))
    h = (h / np.linalg.norm(h, axis=1, keepdims=True)).astype(np.float32)
    h[:1000, 2] = np.abs(h[:1000, 2])
    vv = rng.normal(size=(3000, 3))
    vv[:, 2] = np.abs(vv[:, 2])
    vv = (vv / np.linalg.norm(vv, axis=1, keepdims=True)).astype(np.float32)
    vv[:5] = [[0, 0, 1], [1, 0, 0], [0.6, 0, 0.8], [0, -1, 0], [0.6, 0, -0.8]]
    h[:5] = [[0, 0, 1], [0, 0, 1], [0, 0, 1], [0.6, 0.8, 0], [0, 0, -1]]
    alpha = rng.choice(np.array([0.0, *ALPHAS], np.float32), size=3000)
    cosines = np.c_[vv[:, 2], h[:, 2], np.sum(vv * h, axis=1)]
    b.add("vndf_pdf", OP_VNDF_PDF, 3000, a=np.c_[cosines, alpha], b=vv, c=h)

    # the shader's density integrated over the hemisphere must be 1
    nodes, _ = _quadrature()
    for alpha in ALPHAS:
        for k, theta in enumerate(VIEW_ANGLES[:3]):
            view = _view(theta)
            hq = ref.hemisphere_u_map(nodes[:, 0], nodes[:, 1], alpha).astype(np.float32)
            m = len(hq)
            c = np.c_[np.full(m, view[2]), hq[:, 2], hq @ view.astype(np.float64)]
            b.add(f"vndf_norm {alpha} {k}", OP_VNDF_PDF, m, a=np.c_[c, [alpha] * m], b=view, c=hq)
    return b.run(vk_ctx)


def _quadrature() -> tuple[np.ndarray, np.ndarray]:
    return ref.square_rule(8, 8)


def test_no_nan_or_inf_in_any_output(run):
    assert_all_finite(run)


def test_radical_inverse_is_bit_exact(run):
    case = run["hammersley"]
    i = case.ints()[:, 0].astype(np.uint64)
    want = ref.radical_inverse_f32(i)
    np.testing.assert_array_equal(case.raw()[:, 0], want.view(np.uint32))
    np.testing.assert_array_equal(case.raw()[:, 2], want.view(np.uint32))
    # exact: below 2^24 the float32 is the radical inverse itself, and never reaches 1
    small = i < 2**24
    np.testing.assert_array_equal(case.result()[small, 0], ref.radical_inverse(i[small]))
    assert np.all(case.result()[:, 0] < 1.0)
    # 2^25 - 1 reverses to 0xFFFFFF80, which float(bits) * 2^-32 rounded up to 1.0
    assert np.all(case.result()[i == 2**25 - 1, 0] == np.float32(1 - 2**-24))


def test_hammersley_first_coordinate(run):
    case = run["hammersley"]
    i, n = (case.ints()[:, k].astype(np.uint64) for k in (0, 1))
    got = case.result()[:, 1]
    assert np.all((got >= 0) & (got < 1))
    want = np.minimum(
        i.astype(np.float32) / n.astype(np.float32), np.float32(1.0) - np.float32(2.0**-24)
    )
    # bit exact where n is a power of two (the division is exact); Vulkan allows float
    # division 2.5 ulp elsewhere
    pow2 = (n & (n - np.uint64(1))) == 0
    np.testing.assert_array_equal(got[pow2], want[pow2])
    ulps = np.abs(case.raw("x")[:, 1].astype(np.int64) - want.view(np.uint32).astype(np.int64))
    assert np.all(ulps <= 2)
    np.testing.assert_array_equal(got[-1024:], np.arange(1024) / 1024)


def test_orthonormal_basis(run):
    case = run["basis"]
    n = case.arg("a", 3)
    t, b = case.result("x", 3), case.result("y", 3)
    for name, value in (
        ("|t| - 1", unit_rows(t) - 1),
        ("|b| - 1", unit_rows(b) - 1),
        ("t.b", ref.dot(t, b)),
        ("t.n", ref.dot(t, n)),
        ("b.n", ref.dot(b, n)),
        ("(t x b).n - 1", ref.dot(np.cross(t, b), n) - 1),
    ):
        worst = int(np.argmax(np.abs(value)))
        assert abs(value[worst]) < 1e-6, f"{name} = {value[worst]:.3g} for n = {n[worst]}"
    # the poles: exactly the axes
    np.testing.assert_array_equal(t[0], [1, 0, 0])
    np.testing.assert_array_equal(b[0], [0, 1, 0])
    np.testing.assert_array_equal(t[1], [1, 0, 0])
    np.testing.assert_array_equal(b[1], [0, -1, 0])


def test_to_world(run):
    case = run["to_world"]
    local, n = case.arg("a", 3), case.arg("b", 3)
    got = case.result("x", 3)
    np.testing.assert_allclose(unit_rows(got), unit_rows(local), rtol=2e-6)
    np.testing.assert_allclose(ref.dot(got, n), local[:, 2], atol=2e-6 * unit_rows(local).max())


def _assert_hemisphere(case: Case) -> None:
    h = case.result("x", 3)
    np.testing.assert_allclose(unit_rows(h), 1.0, atol=1e-6, err_msg=case.name)
    assert np.all(h[:, 2] >= 0), case.name


def _chi_square(samples: np.ndarray, pdf, alpha: float) -> tuple[float, float]:
    """(z, chi2) of the samples' counts over the equal-probability cells of GGX(alpha)."""
    edges = np.linspace(0.0, 1.0, CELLS + 1)
    u = ref.u_coordinates(samples, alpha)
    i = np.clip(np.searchsorted(edges, u[:, 0], side="right") - 1, 0, CELLS - 1)
    j = np.clip(np.searchsorted(edges, u[:, 1], side="right") - 1, 0, CELLS - 1)
    observed = np.zeros((CELLS, CELLS))
    np.add.at(observed, (i, j), 1)
    prob = ref.bin_probabilities(pdf, edges, edges, alpha)
    assert abs(prob.sum() - 1) < 1e-4, f"density integrates to {prob.sum()}"
    expected = prob.ravel() * len(samples)
    observed = observed.ravel()
    # cells expected to hold fewer than 5 samples are pooled into one
    rare = expected < 5
    if rare.any():
        expected = np.r_[expected[~rare], expected[rare].sum()]
        observed = np.r_[observed[~rare], observed[rare].sum()]
    chi2 = float(np.sum((observed - expected) ** 2 / expected))
    df = len(expected) - 1
    z = ((chi2 / df) ** (1 / 3) - (1 - 2 / (9 * df))) / np.sqrt(2 / (9 * df))
    return float(z), chi2


def test_cosine_hemisphere(run):
    _assert_hemisphere(run["cosine"])
    _assert_hemisphere(run["cosine_edges"])
    case = run["cosine"]
    u = case.arg("a", 2)
    # Malley's method: the unit disk lifted to the hemisphere
    r, phi = np.sqrt(u[:, 0]), 2 * np.pi * u[:, 1]
    want = np.c_[r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u[:, 0])]
    assert_close(case.result("x", 3), want, rtol=0, atol=1e-6, what="cosine sample")
    z, chi2 = _chi_square(case.result("x", 3), ref.cosine_pdf, 1.0)
    assert z < 4.5, f"chi2 {chi2:.1f} (z {z:.2f})"


@pytest.mark.parametrize("alpha", (0.0, *ALPHAS))
def test_ggx_half_vectors(run, alpha):
    case = run[f"ggx {alpha}"]
    _assert_hemisphere(case)
    _assert_hemisphere(run[f"ggx edges {alpha}"])
    h = case.result("x", 3)
    if alpha == 0.0:
        np.testing.assert_allclose(h, np.tile([0, 0, 1], (len(h), 1)), atol=1e-7)
        return
    want = ref.ggx_half_sample(case.arg("a", 2), case.arg("a")[0, 2])
    # sin(theta) to 1e-4 relative: the old cos-based form rounded a sharp lobe's theta to
    # multiples of ~3.5e-4, a sixth of alpha = 0.002
    sin_got = np.hypot(h[:, 0], h[:, 1])
    sin_want = np.hypot(want[:, 0], want[:, 1])
    assert_close(sin_got, sin_want, rtol=1e-4, atol=1e-7, what=f"sin(theta_h) alpha {alpha}")
    assert_close(h, want, rtol=0, atol=1e-6, what=f"H alpha {alpha}")
    z, chi2 = _chi_square(h, lambda w: ref.ggx_half_pdf(w, alpha), alpha)
    assert z < 4.5, f"chi2 {chi2:.1f} (z {z:.2f})"


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("view", range(len(VIEW_ANGLES)))
def test_ggx_visible_normals(run, alpha, view):
    case = run[f"vndf {alpha} {view}"]
    v = _view(VIEW_ANGLES[view]).astype(np.float64)
    h = case.result("x", 3)
    _assert_hemisphere(case)
    # visible: never facing away from V
    assert np.all(h @ v >= -1e-6)
    z, chi2 = _chi_square(h, lambda w: ref.ggx_vndf_pdf(v, w, alpha), alpha)
    assert z < 4.5, f"chi2 {chi2:.1f} (z {z:.2f})"
    # the shader's densities at its own samples: vector, scalar and reflected forms
    want = ref.ggx_vndf_pdf(v, h, alpha)
    pdf, reflected, scalar = (case.result("y")[:, k] for k in range(3))
    assert_close(pdf, want, rtol=1e-4, what="pdf_ggx_vndf(V, H)")
    assert_close(reflected, want / (4 * (h @ v)), rtol=1e-4, what="pdf_ggx_vndf_reflected")
    # the scalar form only sees N.H = H.z, and 1 - H.z^2 is 1 - NoH^2 only to the float32
    # rounding of H.z and of |H| (a few eps), against the GGX denominator
    # f = alpha^2 NoH^2 + 1 - NoH^2; D goes as f^-2
    f = alpha * alpha * h[:, 2] ** 2 + np.hypot(h[:, 0], h[:, 1]) ** 2
    slack = 1e-4 + 2 * (np.abs(unit_rows(h) ** 2 - 1) + 2 * F32_EPS) / f
    assert_close(scalar, want, rtol=slack, what="pdf_ggx_vndf(NoV, NoH, VoH)")


def test_ggx_visible_normals_at_the_edges(run):
    for name, case in run.items():
        if name.startswith("vndf") and not name.startswith(("vndf_pdf", "vndf_norm")):
            _assert_hemisphere(case)
            if " 0.0 " in name:  # alpha 0: the normal itself, whatever V and u
                np.testing.assert_allclose(case.result("x", 3)[:, 2], 1.0, atol=1e-7)


def test_vndf_density_matches_heitz(run):
    case = run["vndf_pdf"]
    v, h, alpha = case.arg("b", 3), case.arg("c", 3), case.arg("a")[:, 3]
    got_scalar, got_vector, got_reflected = (case.result()[:, k] for k in range(3))
    lobe = (alpha > 0) & (v[:, 2] > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        want = ref.ggx_vndf_pdf(v[lobe], h[lobe], alpha[lobe])
    inputs = {"V": v[lobe], "H": h[lobe], "alpha": alpha[lobe]}
    assert_close(got_vector[lobe], want, rtol=1e-4, what="vector pdf", inputs=inputs)
    assert_close(got_scalar[lobe], want, rtol=1e-4, atol=1e-6, what="scalar", inputs=inputs)
    vh = ref.dot(v[lobe], h[lobe])
    facing = vh > 0
    assert_close(
        got_reflected[lobe][facing],
        want[facing] / (4 * vh[facing]),
        rtol=1e-4,
        what="reflected pdf",
    )
    assert np.all(got_reflected[lobe][~facing] == 0)
    # H below the horizon or facing away from V has no density
    away = lobe & ((h[:, 2] < 0) | (ref.dot(v, h) < 0))
    assert np.all(got_vector[away & (ref.dot(v, h) < 0)] == 0)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_vndf_density_integrates_to_one(run, alpha):
    _, weights = _quadrature()
    for k in range(3):
        case = run[f"vndf_norm {alpha} {k}"]
        h = case.arg("c", 3)
        # the quadrature's own map: du1 du2 = p_half(H) dw
        inv = 1.0 / ref.ggx_half_pdf(h, alpha)
        for column in (0, 1):
            total = float(np.sum(weights * case.result()[:, column] * inv))
            assert total == pytest.approx(1.0, abs=2e-3), (k, column, total)
