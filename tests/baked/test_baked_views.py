"""The viewer's image picker offers a bake's images once the raster path reads them: the
lightmap pages and harmonics, and the probes' cubes (every face of every probe tiled),
each through the image_view pass the viewer inserts; the raster frame itself lights
the scene with the bake; and every shipped asset renders with a bake and without. A
bake written without baking keeps this fast."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.app.renderer import Renderer
from himalaya.app.viewer.compose import displayable_images
from tests.baked.fake_bake import small_scene, write_fake_bake
from tests.raster.test_raster_render import ASSET_MODELS
from tests.viewer.test_image_view import magenta, view_name, with_views

pytestmark = pytest.mark.gpu
RASTER = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
BAKED = ("baked_irradiance", "baked_sh_r", "baked_probes")
SIZE = (96, 64)


def test_the_picker_shows_the_lightmap_and_the_probes(vk_ctx, tmp_path):
    scene = small_scene()
    bake = write_fake_bake(tmp_path / "bake", scene)
    with Renderer(scene, RASTER, size=SIZE, env="sky", env_size=32, ctx=vk_ctx,
                  bake=bake) as r:
        assert [p.name for p in r.plan.passes if p.type.startswith("forward")] == [
            "forward_baked"]
        offered = displayable_images(r.plan)
        assert set(BAKED) <= set(offered)
        lit = r.render(1)
        views = tmp_path / "views.yaml"
        views.write_text(with_views(RASTER, r.plan, BAKED))
    assert lit[..., :3].std() > 2.0
    with Renderer(scene, views, size=SIZE, env="sky", env_size=32, ctx=vk_ctx,
                  bake=bake) as r:
        r.render(1)
        shown = {source: r.executor.readback(view_name(source)) for source in BAKED}
    for source, image in shown.items():
        assert image.shape == (SIZE[1], SIZE[0], 4)
        assert not magenta(image).any(), source
        # uniform texels (1 W/m², radiance 0.5): a view that is not black
        assert image[..., :3].max() > 0, source


@pytest.mark.parametrize("model", ASSET_MODELS)
def test_every_shipped_asset_renders_with_and_without_a_bake(vk_ctx, assets, tmp_path,
                                                             model):
    """A bake of uniform texels and one probe (what it holds is the other tests'
    business): the raster path shades every shipped asset with forward_baked, finite,
    and without the bake with forward."""
    from himalaya.scene.gltf import load_gltf

    scene = load_gltf(assets / "gltf" / model)
    bake = write_fake_bake(tmp_path / "bake", scene)
    for folder, shading in ((bake, "forward_baked"), ("none", "forward")):
        with Renderer(scene, RASTER, size=(48, 32), env="sky", env_size=32, ctx=vk_ctx,
                      bake=folder) as r:
            assert [p.name for p in r.plan.passes if p.type.startswith("forward")
                    and p.name != "transparent"] == [shading]
            hdr = r.render_hdr(1)
        assert np.isfinite(hdr).all() and (hdr[..., :3] >= 0.0).all(), (model, shading)
