"""A bake made while the scene is on screen: `himalaya bake` in a process of its own
(himalaya.app.background_bake, the viewer's bake button), then Renderer.reload_bake,
which rebuilds the scene with the bake's layout and switches the raster path to it; and
back without it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.app.background_bake import BackgroundBake
from himalaya.app.renderer import Renderer
from tests.baked.fake_bake import small_scene, write_fake_bake

pytestmark = pytest.mark.gpu
RASTER = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
TINY = ("--spp", "1", "--texel-density", "1", "--page-size", "64", "--probe-size", "4",
        "--no-denoise")


def forward_of(r: Renderer) -> list[str]:
    return [p.name for p in r.plan.passes if p.type.startswith("forward")]


def test_reload_bake_switches_to_a_bake_and_back(vk_ctx, tmp_path):
    scene = small_scene()
    folder = tmp_path / "bake"
    with Renderer(scene, RASTER, size=(64, 48), env="sky", env_size=32, ctx=vk_ctx,
                  bake=folder) as r:
        assert r.baked is None and forward_of(r) == ["forward"]
        r.set("tonemap", exposure=0.5)  # a parameter change the reload keeps
        assert r.reload_bake(folder) is False  # nothing there yet: nothing changes
        write_fake_bake(folder, scene)
        assert r.reload_bake(folder) is True
        assert forward_of(r) == ["forward_baked"] and r.scene.lightmap is not None
        assert r.executor.params_of("tonemap")["exposure"] == 0.5
        lit = r.render(1)
        assert lit[..., :3].std() > 2.0
        assert r.reload_bake("none") is False
        assert forward_of(r) == ["forward"] and r.scene.lightmap is None
        assert np.isfinite(r.render_hdr(1)).all()


def test_switching_to_a_pipeline_that_reads_a_bake_finds_it(vk_ctx, tmp_path):
    """The viewer starts on the path tracer (no bake read) and switches to the raster
    path: the scene's bake is found then."""
    scene = small_scene()
    folder = write_fake_bake(tmp_path / "bake", scene)
    plain = Path(__file__).resolve().parents[2] / "pipelines" / "examples" / "triangle.yaml"
    with Renderer(scene, plain, size=(64, 48), env="sky", env_size=32, ctx=vk_ctx,
                  bake=folder) as r:
        assert r.baked is None
        r.set_pipeline(RASTER)
        assert r.baked is not None and forward_of(r) == ["forward_baked"]


def test_a_background_bake_writes_the_bake_and_can_be_cancelled(tmp_path):
    """The process inherits the test's cache folder and runs lavapipe on its own."""
    bake = BackgroundBake(None, "sky", tmp_path / "bake", TINY)
    assert bake.wait(300) == "done", bake.log_path.read_text()
    assert (tmp_path / "bake" / "manifest.json").exists()
    assert "wrote" in bake.log_path.read_text()
    stopped = BackgroundBake(None, "sky", tmp_path / "stopped", ("--spp", "100000",
                                                                  *TINY[2:]))
    stopped.cancel()
    assert stopped.wait(120) == "cancelled"
    assert not (tmp_path / "stopped" / "manifest.json").exists()
