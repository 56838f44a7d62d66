"""The viewer's image picker offers a bake's images once the raster path reads them: the
lightmap pages and harmonics, and the probes' cubes (every face of every probe tiled),
each through the image_view pass the viewer inserts; the raster frame itself lights
the scene with the bake. A bake written without baking keeps this fast."""

from __future__ import annotations

from pathlib import Path

import pytest

from himalaya.app.renderer import Renderer
from himalaya.app.viewer.compose import displayable_images
from tests.baked.fake_bake import small_scene, write_fake_bake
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
