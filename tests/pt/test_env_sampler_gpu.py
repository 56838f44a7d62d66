"""The path tracer's GPU environment sampler (sample_env and env_pdf of
shaders/pt/pt_lights.glsl), run on lavapipe through shaders/tests/numerics_env_sampler.comp
with the table the path tracer uploads (EnvironmentSampling's packing of light_sampling's CDFs),
against float64 numpy written here from the math, sharing no code with the product.

The environment is W x H = 32 x 16 texels: a dim gradient, a black top row (a row the
sampler must never pick), a black texel, a bright warm spot and a blue patch (luminance
weights matter). With f_ij = L_ij sin(theta_i), theta_i the row centre's polar angle, the
sampler picks texel (i, j) with probability p_ij = f_ij / sum f and a point uniformly in
(u, v) inside it; its solid-angle pdf is p_ij over the texel's midpoint solid angle
dOmega_i = (2 pi / W)(pi / H) sin(theta_i), i.e. L_ij / sum_k (L_k dOmega_k).

Checks: env_pdf of given directions against that formula (float32 rounding only); the
pdf integrates to 1 over the sphere (to within the midpoint rule's own error, below);
sample_env's pdf is env_pdf of the direction it returns, and the pdf of that
direction's texel (or, within EDGE_SLACK of an edge, of the texel across it: env_pdf
finds the texel again through acos and atan, which lavapipe evaluates to ~1e-4 rad);
each sample is the inverse CDF of its u, point by point (the only check that sees u.x
and u.y swapped, which leaves the distribution as it is); and a histogram of 2^16
samples over the texels matches p_ij (chi-square, and 5-sigma bounds on the bright
texels).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

SHADER = "tests/numerics_env_sampler.comp"
OP_SAMPLE, OP_PDF = 0, 1
W, H = 32, 16
REC709 = np.array([0.2126, 0.7152, 0.0722])  # luminance of linear Rec.709 / sRGB
SAMPLES = 1 << 16
SUBCELLS = 8  # per texel and axis, for the integral over the sphere
# the midpoint rule's sin(theta) within a row misses the exact solid angle by
# 1 - (2H / pi) sin(pi / 2H) ~ (pi / H)^2 / 24 = 1.6e-3: the pdf integrates to that
MIDPOINT_DEFICIT = 1.0 - (2 * H / np.pi) * np.sin(np.pi / (2 * H))
EDGE_SLACK = 2e-3  # texels: how far float32 trigonometry may move a point across an edge
CDF_GUARD = 1e-6  # u this close to a CDF step may fall either side in float32
CHI2_Z = 4.5  # Wilson-Hilferty z, p ~ 3e-6 (as tests/numerics/test_sampling.py)


def _environment() -> np.ndarray:
    """(H, W, 3) float32 linear radiance."""
    v = (np.arange(H) + 0.5) / H
    u = (np.arange(W) + 0.5) / W
    env = np.zeros((H, W, 3))
    env[...] = (0.1 + 0.9 * u[None, :, None] * (1.0 - v[:, None, None])) * [1.0, 0.8, 0.6]
    env[0] = 0.0  # a black row: zero marginal probability
    env[8, 3] = 0.0  # a black texel in a lit row
    env[5, 20] = (60.0, 40.0, 15.0)  # the sun
    env[10:12, 6:8] = (0.2, 1.0, 9.0)  # a blue patch, luminance mostly from green
    return env.astype(np.float32)


def _luminance(env: np.ndarray) -> np.ndarray:
    return env.astype(np.float64) @ REC709


def _row_sin() -> np.ndarray:
    return np.sin(np.pi * (np.arange(H) + 0.5) / H)


def _texel_probability(env: np.ndarray) -> np.ndarray:
    f = _luminance(env) * _row_sin()[:, None]
    return f / f.sum()


def _pdf_reference(env: np.ndarray) -> np.ndarray:
    """(H, W) solid-angle pdf of each texel: L / sum(L dOmega_midpoint)."""
    lum = _luminance(env)
    solid = (2 * np.pi / W) * (np.pi / H) * _row_sin()
    return lum / (lum * solid[:, None]).sum()


def _direction(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The equirect convention (himalaya.scene.environment), spelled out again: u runs
    with phi = 2 pi (u - 1/2) from -Z towards +X, v with theta from +Y down."""
    phi, theta = 2 * np.pi * (u - 0.5), np.pi * v
    return np.stack([np.sin(theta) * np.sin(phi), np.cos(theta),
                     -np.sin(theta) * np.cos(phi)], -1)


def _texel(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(row, col) of the texel holding directions (..., 3)."""
    d = np.asarray(d, np.float64)
    u = (0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2 * np.pi)) % 1.0
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    return (np.minimum((v * H).astype(int), H - 1), np.minimum((u * W).astype(int), W - 1))


def _cdfs(env: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """float64 marginal (H + 1) and conditional (H, W + 1) CDFs of f = L sin(theta)."""
    f = _luminance(env) * _row_sin()[:, None]
    rows = f.sum(axis=1)
    marginal = np.r_[0.0, np.cumsum(rows)] / rows.sum()
    with np.errstate(invalid="ignore", divide="ignore"):
        conditional = np.c_[np.zeros(H), np.cumsum(f, axis=1)] / rows[:, None]
    return marginal, conditional


def _uniforms(rng: np.random.Generator) -> np.ndarray:
    edges = np.array([[0.0, 0.0], [0.0, 0.5], [0.5, 0.0], [1.0 - 2.0**-24, 0.3],
                      [0.3, 1.0 - 2.0**-24], [1.0, 1.0]], np.float32)
    return np.r_[edges, rng.random((SAMPLES, 2), dtype=np.float32)]


def _query_directions(rng: np.random.Generator) -> np.ndarray:
    """Texel centres and points well inside texels (clear of float32 boundary rounding)."""
    j, i = np.meshgrid(np.arange(W), np.arange(H))
    centres = _direction((j + 0.5) / W, (i + 0.5) / H).reshape(-1, 3)
    offsets = rng.uniform(0.1, 0.9, (2, H, W))
    inside = _direction((j + offsets[0]) / W, (i + offsets[1]) / H).reshape(-1, 3)
    return np.r_[centres, inside]


def _sphere_grid() -> tuple[np.ndarray, np.ndarray]:
    """Directions at the centres of SUBCELLS^2 cells per texel and each cell's exact
    solid angle (2 pi / n_u)(cos theta_0 - cos theta_1)."""
    nu, nv = W * SUBCELLS, H * SUBCELLS
    u = (np.arange(nu) + 0.5) / nu
    v = (np.arange(nv) + 0.5) / nv
    vv, uu = np.meshgrid(v, u, indexing="ij")
    edges = np.cos(np.pi * np.arange(nv + 1) / nv)
    solid = np.repeat(((2 * np.pi / nu) * (edges[:-1] - edges[1:]))[:, None], nu, axis=1)
    return _direction(uu, vv).reshape(-1, 3), solid.reshape(-1)


@pytest.fixture(scope="module")
def env() -> np.ndarray:
    return _environment()


@pytest.fixture(scope="module")
def run(vk_ctx: Any, env: np.ndarray) -> Iterator[dict[str, Case]]:
    rng = np.random.default_rng(19)
    batch = Batch(SHADER)
    batch.add("sample", OP_SAMPLE, SAMPLES + 6, a=_uniforms(rng))
    queries = _query_directions(rng)
    batch.add("pdf", OP_PDF, len(queries), a=queries)
    grid, _ = _sphere_grid()
    batch.add("sphere", OP_PDF, len(grid), a=grid)
    from himalaya.scene.gpu.pt_scene import EnvironmentSampling

    # the path tracer's own packing of the table: what is under test is its upload
    uploaded = EnvironmentSampling(vk_ctx, env)
    try:
        yield batch.run(vk_ctx, standard_sets=True)
    finally:
        uploaded.destroy()


def test_pdf_of_given_directions(run: dict[str, Case], env: np.ndarray) -> None:
    case = run["pdf"]
    row, col = _texel(case.arg("a", 3))
    want = _pdf_reference(env)[row, col]
    got = case.result("x", 1)[:, 0]
    np.testing.assert_allclose(got, want, rtol=2e-6, atol=0.0)
    assert (got[want == 0.0] == 0.0).all()


def test_pdf_integrates_to_one(run: dict[str, Case]) -> None:
    _, solid = _sphere_grid()
    integral = float((run["sphere"].result("x", 1)[:, 0] * solid).sum())
    # the pdf is constant per texel, so SUBCELLS only resolves the texel edges; the
    # remaining deficit is the midpoint rule's, which the table accepts by design
    assert abs(integral - (1.0 - MIDPOINT_DEFICIT)) < 1e-5, integral
    assert abs(integral - 1.0) < 2 * MIDPOINT_DEFICIT, integral


def test_sample_pdf_is_env_pdf_of_its_direction(run: dict[str, Case], env: np.ndarray) -> None:
    case = run["sample"]
    d = case.result("x", 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-6)
    pdf, pdf_again = case.result("x")[:, 3], case.result("y", 1)[:, 0]
    np.testing.assert_array_equal(pdf, pdf_again)
    # env_pdf finds the texel again from the direction: lavapipe's acos put points up to
    # 6.4e-4 texel (1.3e-4 rad) inside a row into the row before (measured), so a sample
    # that close to an edge may carry either texel's pdf
    candidates = _pdf_reference(env)[_texels_near(d, EDGE_SLACK)]
    match = np.any(np.abs(candidates - pdf[:, None]) <= 2e-6 * candidates, axis=1)
    worst = int(np.argmin(match))
    assert match.all(), (f"{np.count_nonzero(~match)} samples, e.g. {worst}: direction "
                         f"{d[worst]} has pdf {pdf[worst]}, texels around it {candidates[worst]}")
    inside = (candidates == candidates[:, :1]).all(axis=1)
    assert (pdf[inside] > 0.0).all(), "a sample landed inside a texel whose pdf is 0"
    assert inside.mean() > 0.98


def _texels_near(d: np.ndarray, slack: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols), each (n, 9): the texels of d and of d moved by +-slack texel in u
    and in v (u wraps around, v stops at the poles)."""
    d = np.asarray(d, np.float64)
    u = (0.5 + np.arctan2(d[:, 0], -d[:, 2]) / (2 * np.pi)) % 1.0
    v = np.arccos(np.clip(d[:, 1], -1.0, 1.0)) / np.pi
    step = np.array([-slack, 0.0, slack])
    du, dv = (a.ravel() for a in np.meshgrid(step / W, step / H))
    col = np.floor((u[:, None] + du) * W).astype(int) % W
    row = np.clip(np.floor((v[:, None] + dv) * H).astype(int), 0, H - 1)
    return row, col


def _inverse_cdf(env: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(expected directions, usable) for uniforms u (n, 2): rows by u.x, columns by
    u.y, uniform in (u, v) inside the texel; samples within CDF_GUARD of a step are not
    usable (float32 CDFs may put them in the neighbouring texel)."""
    marginal, conditional = _cdfs(env)
    row = np.clip(np.searchsorted(marginal, u[:, 0], side="right") - 1, 0, H - 1)
    cond = conditional[row]
    col = np.clip(np.array([np.searchsorted(c, x, side="right") - 1
                            for c, x in zip(cond, u[:, 1], strict=True)]), 0, W - 1)
    r0, r1 = marginal[row], marginal[row + 1]
    c0, c1 = cond[np.arange(len(u)), col], cond[np.arange(len(u)), col + 1]
    fu = np.clip((u[:, 0] - r0) / (r1 - r0), 0.0, 1.0)
    fv = np.clip((u[:, 1] - c0) / (c1 - c0), 0.0, 1.0)
    near_row = np.min(np.abs(u[:, 0, None] - marginal[None, :]), axis=1) < CDF_GUARD
    near_col = np.min(np.abs(u[:, 1, None] - cond), axis=1) < CDF_GUARD
    return _direction((col + fv) / W, (row + fu) / H), ~(near_row | near_col)


def test_samples_are_the_inverse_cdf_of_u(run: dict[str, Case], env: np.ndarray) -> None:
    case = run["sample"]
    u = case.arg("a", 2)
    want, usable = _inverse_cdf(env, u)
    assert usable.mean() > 0.99
    got = case.result("x", 3)
    # float32: the CDFs (2^-24 near 1, over a step as small as a dim texel's), the
    # (u, v) -> direction trigonometry (~1e-6)
    err = np.linalg.norm(got - want, axis=1)
    worst = int(np.argmax(np.where(usable, err, 0.0)))
    assert err[usable].max() < 2e-4, (
        f"sample {worst}: u {u[worst]} gave {got[worst]}, expected {want[worst]}")


def _counts(d: np.ndarray) -> np.ndarray:
    row, col = _texel(d)
    counts = np.zeros((H, W))
    np.add.at(counts, (row, col), 1)
    return counts


def test_histogram_matches_the_pdf(run: dict[str, Case], env: np.ndarray) -> None:
    d = run["sample"].result("x", 3)[6:]  # the random part only
    observed = _counts(d).ravel()
    prob = _texel_probability(env).ravel()
    assert observed[prob == 0.0].sum() == 0, "samples in black texels"
    expected = prob * len(d)
    z, chi2, df = _chi_square(observed[prob > 0], expected[prob > 0])
    assert z < CHI2_Z, f"chi2 {chi2:.1f} over {df} degrees of freedom (z {z:.2f})"
    # the brightest texels one by one: binomial 5-sigma bounds
    bright = np.argsort(prob)[-8:]
    sigma = np.sqrt(len(d) * prob[bright] * (1 - prob[bright]))
    np.testing.assert_array_less(np.abs(observed[bright] - expected[bright]), 5 * sigma)


def _chi_square(observed: np.ndarray, expected: np.ndarray) -> tuple[float, float, int]:
    """(z, chi2, degrees of freedom), cells expected to hold fewer than 5 pooled."""
    rare = expected < 5
    expected = np.r_[expected[~rare], expected[rare].sum()]
    observed = np.r_[observed[~rare], observed[rare].sum()]
    chi2 = float(np.sum((observed - expected) ** 2 / expected))
    df = len(expected) - 1
    z = ((chi2 / df) ** (1 / 3) - (1 - 2 / (9 * df))) / np.sqrt(2 / (9 * df))
    return float(z), chi2, df
