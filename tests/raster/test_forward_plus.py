"""Forward+ tiles change nothing but the cost: a scene of many short-range point lights
renders the same with the light grid as when every pixel loops over every light."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.gpu
RASTER = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"


def lit_floor(lights: int = 24):
    from himalaya.scene.procedural import plane
    from himalaya.scene.scene_data import Instance, Light, Material, Mesh, SceneData

    rng = np.random.default_rng(7)
    scene = SceneData(name="lights")
    scene.materials.append(Material(base_color=(0.8, 0.8, 0.8, 1.0), metallic=0.0,
                                    roughness=0.6))
    scene.meshes.append(Mesh("floor", [plane(12.0, 4, material=0)]))
    scene.instances.append(Instance(0, np.eye(4)))
    for _ in range(lights):
        t = np.eye(4)
        t[:3, 3] = (rng.uniform(-5, 5), 0.4, rng.uniform(-5, 5))
        scene.lights.append(Light("point", tuple(rng.uniform(0.2, 1.0, 3)), 20.0, t,
                                  range=1.5))
    return scene


def render(ctx, pipeline, tmp_path=None):
    from himalaya.app.renderer import Renderer

    with Renderer(lit_floor(), pipeline, ctx=ctx, size=(96, 64), env=None) as r:
        names = {p.name for p in r.plan.passes}
        return r.render_hdr(1), names


def test_light_grid_matches_all_lights(vk_ctx, tmp_path):
    tiled, names = render(vk_ctx, RASTER)
    assert "lights" in names
    flat_yaml = tmp_path / "raster_no_tiles.yaml"
    flat_yaml.write_text(RASTER.read_text().replace(
        "cascades: cascades, light_grid: light_grid, ao: ao,", "cascades: cascades, ao: ao,"))
    flat, names = render(vk_ctx, flat_yaml)
    assert "lights" not in names  # culled: nothing reads the grid any more
    assert tiled[..., :3].max() > 0.0
    np.testing.assert_allclose(tiled[..., :3], flat[..., :3], rtol=1e-3, atol=1e-4)
