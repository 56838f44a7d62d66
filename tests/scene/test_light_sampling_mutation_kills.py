"""The path tracer's light tables at their edges, where mutation testing
(tools/mutate_python.sh) found them unchecked: the seams of the equirect (u = 1, the
poles), samples at xi = 0 and xi = 1, black rows and columns, dim environments (a total
below 1), non-finite and negative texels, RGBA input, the CDFs' documented form
(float32, 0 ... 1) and the emitter table's world-space triangles. Expected values come
from environment.py's documented equirect convention, written out here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from himalaya.scene.light_sampling import emitter_table, environment_table
from himalaya.scene.procedural import plane
from himalaya.scene.scene_data import Instance, Material, Mesh, SceneData, TextureRef

LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709, the renderer's luminance
TOP = 1.0 - 2.0**-24  # the largest float32 below 1, as a GPU's uniform sample can be


def _direction(u: float, v: float) -> np.ndarray:
    """environment.py's convention: u = 0.5 + atan2(x, -z) / 2 pi, v = acos(y) / pi."""
    phi, theta = 2.0 * math.pi * (u - 0.5), math.pi * v
    return np.array([math.sin(theta) * math.sin(phi), math.cos(theta),
                     -math.sin(theta) * math.cos(phi)])


def _expected_pdf(env: np.ndarray, i: int, j: int) -> float:
    """L_ij W H / (2 pi^2 sum f), f = luminance x sin(theta) of the texel centres."""
    h, w = env.shape[:2]
    lum = np.clip(np.nan_to_num(env[..., :3] @ LUMA, nan=0, posinf=0, neginf=0), 0, None)
    f = lum * np.sin(math.pi * (np.arange(h) + 0.5) / h)[:, None]
    return float(lum[i, j] * w * h / (2.0 * math.pi**2 * f.sum()))


def _ramp(h: int = 4, w: int = 8) -> np.ndarray:
    """Every texel a different grey: a wrong texel lookup shows."""
    return np.repeat((1.0 + np.arange(h * w, dtype=np.float32)).reshape(h, w, 1), 3, axis=2)


@pytest.mark.parametrize(("i", "j"), [(0, 0), (1, 2), (2, 5), (3, 7)])
def test_the_pdf_reads_the_texel_a_direction_falls_in(i, j):
    env = _ramp()
    table = environment_table(env)
    d = _direction((j + 0.5) / 8, (i + 0.5) / 4)
    assert float(table.pdf(d, env)) == pytest.approx(_expected_pdf(env, i, j))


def _off_axis(u: float, y: float) -> np.ndarray:
    """A direction of azimuth u whose y a rounding pushed past +-1."""
    phi = 2.0 * math.pi * (u - 0.5)
    return np.array([1e-9 * math.sin(phi), y, -1e-9 * math.cos(phi)])


def test_the_seam_and_the_poles():
    env = _ramp()
    table = environment_table(env)
    # +z is u = 1 (atan2(0, -1) = pi), which wraps to u = 0: the first column
    assert float(table.pdf(np.array([0.0, 0.0, 1.0]), env)) == pytest.approx(
        _expected_pdf(env, 2, 0))
    # y a hair past +-1 is still the pole row (arccos of a clipped y)
    u = 4.5 / 8
    assert float(table.pdf(_off_axis(u, 1.0 + 1e-12), env)) == pytest.approx(
        _expected_pdf(env, 0, 4))
    assert float(table.pdf(_off_axis(u, -1.0 - 1e-12), env)) == pytest.approx(
        _expected_pdf(env, 3, 4))


def test_the_pdf_takes_integer_directions():
    env = _ramp()
    table = environment_table(env)
    assert float(table.pdf(np.array([0, 0, -1]), env)) == pytest.approx(_expected_pdf(env, 2, 4))


def _texel_of(d: np.ndarray, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    u = (0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * math.pi)) % 1.0
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / math.pi
    return (np.minimum((v * h).astype(int), h - 1), np.minimum((u * w).astype(int), w - 1))


def test_samples_at_the_ends_of_the_unit_square_stay_on_lit_texels():
    env = np.zeros((4, 8, 3), np.float32)
    env[1:3, 2:6] = 1.0  # black first and last rows and columns
    table = environment_table(env)
    xi = np.array([[0.0, 0.0], [0.0, TOP], [TOP, 0.0], [TOP, TOP]])
    i, j = _texel_of(table.sample(xi), 4, 8)
    # the row follows xi[0], the column xi[1]
    np.testing.assert_array_equal(i, [1, 1, 2, 2])
    np.testing.assert_array_equal(j, [2, 5, 2, 5])


def test_samples_at_the_ends_reach_the_first_and_last_texels():
    env = _ramp()
    table = environment_table(env)
    i, j = _texel_of(table.sample(np.array([[0.0, 0.0], [1.0, 1.0], [TOP, TOP]])), 4, 8)
    np.testing.assert_array_equal(i, [0, 3, 3])
    np.testing.assert_array_equal(j, [0, 7, 7])


def test_one_sample_gives_one_direction():
    table = environment_table(_ramp())
    xi = np.random.default_rng(2).uniform(size=(5, 2))
    many = table.sample(xi)
    for k in range(5):
        one = table.sample(xi[k])
        assert one.shape == (3,)
        np.testing.assert_allclose(one, many[k])


def _cdf_form(cdf: np.ndarray) -> None:
    assert cdf.dtype == np.float32
    assert cdf[..., 0].max() == 0.0 and np.all(cdf[..., -1] == 1.0)
    assert np.all(np.diff(cdf, axis=-1) >= 0.0)


def test_a_dim_environment_samples_as_a_bright_one():
    bright = _ramp()
    dim = bright * np.float32(1e-4)  # a total below 1
    a, b = environment_table(bright), environment_table(dim)
    assert b.total < 1.0
    np.testing.assert_allclose(b.marginal_cdf, a.marginal_cdf, rtol=1e-5)
    np.testing.assert_allclose(b.conditional_cdf, a.conditional_cdf, rtol=1e-5)
    d = _direction(0.3, 0.6)
    assert float(b.pdf(d, dim)) == pytest.approx(float(a.pdf(d, bright)), rel=1e-5)


def test_tables_have_the_documented_form_and_black_rows_a_uniform_cdf():
    env = _ramp()
    env[1] = 0.0
    table = environment_table(env)
    _cdf_form(table.marginal_cdf)
    _cdf_form(table.conditional_cdf)
    np.testing.assert_allclose(table.conditional_cdf[1], np.arange(9) / 8)
    black = environment_table(np.zeros((4, 8, 3), np.float32))
    _cdf_form(black.conditional_cdf)
    assert np.isfinite(black.marginal_cdf).all() and black.total == 0.0
    assert np.isfinite(black.sample(np.array([[0.3, 0.7]]))).all()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, -3.0])
def test_non_finite_and_negative_texels_are_no_light(bad):
    env = _ramp()
    clean = environment_table(env)
    env[2, 3] = bad
    table = environment_table(env)
    expected = env.copy()
    expected[2, 3] = 0.0
    want = environment_table(expected)
    assert table.total == pytest.approx(want.total) and table.total < clean.total
    np.testing.assert_allclose(table.marginal_cdf, want.marginal_cdf)
    np.testing.assert_allclose(table.conditional_cdf, want.conditional_cdf)


def test_rgba_environments_use_rgb_only():
    rgb = _ramp()
    rgba = np.concatenate([rgb, np.full((*rgb.shape[:2], 1), 100.0, np.float32)], axis=2)
    assert environment_table(rgba).total == pytest.approx(environment_table(rgb).total)


# ---- emitters


def _lamp_scene(emissive: tuple[float, float, float], *, textured: bool = False,
                offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> SceneData:
    lamp = Material(emissive=emissive)
    if textured:
        lamp.textures["emissive"] = TextureRef(0)
    t = np.eye(4)
    t[:3, 3] = offset
    # an unassigned and a dark primitive come first: they must not hide the lamp after them
    prims = [plane(1.0, material=-1), plane(1.0, material=1), plane(2.0, material=0)]
    return SceneData(materials=[lamp, Material()], meshes=[Mesh("m", prims)],
                     instances=[Instance(0, t)])


def test_emitters_are_found_after_unassigned_primitives_and_placed_in_the_world():
    table = emitter_table(_lamp_scene((0.5, 0.5, 0.5), offset=(3.0, 1.0, -2.0)))
    assert table.count == 2  # the 2 x 2 plane's two triangles, emission below 1 included
    np.testing.assert_allclose(table.vertices.reshape(-1, 3).mean(axis=0), [3.0, 1.0, -2.0],
                               atol=1e-6)
    # power = luminance x area x pi: 0.5 x 4 m^2 x pi in all
    assert table.total_power == pytest.approx(0.5 * 4.0 * math.pi, rel=1e-6)
    _cdf_form(table.cdf)
    np.testing.assert_allclose(table.cdf, [0.0, 0.5, 1.0], atol=1e-7)
    assert table.vertices.dtype == table.radiance.dtype == np.float32
    np.testing.assert_allclose(table.radiance, [[0.5] * 3] * 2)


def test_a_dim_lamp_still_has_a_cdf():
    table = emitter_table(_lamp_scene((0.01, 0.01, 0.01)))
    assert table.total_power < 1.0
    np.testing.assert_allclose(table.cdf, [0.0, 0.5, 1.0], atol=1e-6)


def test_textured_emission_is_left_to_bsdf_sampling():
    assert emitter_table(_lamp_scene((1.0, 1.0, 1.0), textured=True)).count == 0


def test_a_scene_without_emitters_has_an_empty_table():
    table = emitter_table(SceneData())
    assert table.vertices.shape == (0, 3, 3) and table.radiance.shape == (0, 3)
    assert table.vertices.dtype == table.radiance.dtype == table.cdf.dtype == np.float32
    np.testing.assert_array_equal(table.cdf, [0.0])
    assert table.total_power == 0.0 and table.count == 0


def test_a_lamp_of_no_area_has_no_power_and_a_finite_cdf():
    scene = SceneData(materials=[Material(emissive=(1.0, 1.0, 1.0))],
                      meshes=[Mesh("m", [plane(0.0, material=0)])],
                      instances=[Instance(0, np.eye(4))])
    table = emitter_table(scene)
    assert table.total_power == 0.0
    assert np.isfinite(table.cdf).all()
