"""Light-sampling tables: the pdfs integrate to 1 and sampling follows them."""

from __future__ import annotations

import numpy as np

from himalaya.scene.environment import equirect_directions
from himalaya.scene.light_sampling import emitter_table, environment_table, luminance


def _env(h: int = 32, w: int = 64) -> np.ndarray:
    rng = np.random.default_rng(3)
    env = rng.uniform(0.0, 1.0, (h, w, 3)).astype(np.float32)
    env[5, 10] = 500.0  # a small bright sun
    return env


def test_environment_pdf_integrates_to_one():
    env = _env()
    table = environment_table(env)
    h, w = env.shape[:2]
    dirs = equirect_directions(w, h)
    theta = np.pi * (np.arange(h) + 0.5) / h
    solid = (2 * np.pi / w) * (np.pi / h) * np.sin(theta)[:, None]
    assert abs(float((table.pdf(dirs, env) * solid).sum()) - 1.0) < 1e-3


def test_environment_sampling_prefers_the_sun():
    env = _env()
    table = environment_table(env)
    xi = np.random.default_rng(5).uniform(size=(4000, 2))
    d = table.sample(xi)
    sun = equirect_directions(64, 32)[5, 10]
    share = np.mean(d @ sun > 0.999)
    f = luminance(env) * np.sin(np.pi * (np.arange(32) + 0.5) / 32)[:, None]
    expected = f[5, 10] / f.sum()
    assert abs(share - expected) < 0.03


def test_black_environment_has_zero_pdf():
    table = environment_table(np.zeros((8, 16, 3), np.float32))
    assert table.total == 0.0 and table.pdf_scale == 0.0
    assert np.isfinite(table.conditional_cdf).all()


def test_nan_and_inf_are_not_light():
    env = _env()
    env[0, 0] = np.nan
    env[1, 1] = np.inf
    table = environment_table(env)
    assert np.isfinite(table.marginal_cdf).all() and np.isfinite(table.pdf_scale)


def test_emitters_by_power():
    from himalaya.scene.procedural import box, plane
    from himalaya.scene.scene_data import Instance, Material, Mesh, SceneData

    scene = SceneData()
    scene.materials = [Material(emissive=(10.0, 10.0, 10.0)), Material()]
    scene.meshes = [Mesh("lamp", [plane(1.0, material=0)]), Mesh("box", [box(1.0, material=1)])]
    t = np.eye(4)
    t[:3, :3] *= 2.0
    scene.instances = [Instance(0, t), Instance(1, np.eye(4))]
    table = emitter_table(scene)
    assert table.count == 2  # the plane's two triangles; the box does not emit
    area = 4.0  # 1 m plane scaled by 2
    assert abs(table.total_power - 10.0 * area * np.pi) < 1e-3
    assert table.cdf[-1] == 1.0


def test_samples_keep_the_shape_of_their_inputs():
    rng = np.random.default_rng(5)
    env = rng.random((8, 16, 3)).astype(np.float32)
    table = environment_table(env)
    xi = rng.random((2, 3, 2))
    d = table.sample(xi)
    assert d.shape == (2, 3, 3)
    np.testing.assert_allclose(d.reshape(-1, 3), table.sample(xi.reshape(-1, 2)))
    assert table.sample(np.array([0.5, 0.5])).shape == (3,)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-12)
