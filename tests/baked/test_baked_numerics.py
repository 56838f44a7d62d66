"""Hard cases of the raster path's baked light: a black bake, the largest values a half
float holds, harmonics that vanish or point away from every normal, a damaged file's
NaN, probes of zero and of huge radiance, a zero-length vertex normal. Whatever the
bake holds, the frame is finite and not negative."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from himalaya.app.renderer import Renderer
from tests.baked.fake_bake import small_scene, write_fake_bake

pytestmark = pytest.mark.gpu
RASTER = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
HALF_MAX = 65504.0

CASES = {
    "black": ({"irradiance": 0.0, "sh_r": 0.0, "sh_g": 0.0, "sh_b": 0.0}, 0.0),
    "half_max": ({"irradiance": HALF_MAX, "sh_r": HALF_MAX, "sh_g": HALF_MAX,
                  "sh_b": HALF_MAX}, HALF_MAX),
    "past_half": ({"irradiance": 1e30}, 1e30),  # clipped on upload
    "negative_harmonics": ({"sh_r": -5.0, "sh_g": -5.0, "sh_b": -5.0}, 0.5),
    "nan": ({"irradiance": float("nan"), "sh_r": float("nan")}, float("nan")),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_whatever_the_bake_holds_the_frame_is_finite(vk_ctx, tmp_path, case):
    texels, radiance = CASES[case]
    scene = small_scene()
    bake = write_fake_bake(tmp_path / "bake", scene, texels=texels, radiance=radiance)
    with Renderer(scene, RASTER, size=(48, 32), env="sky", env_size=32, ctx=vk_ctx,
                  bake=bake) as r:
        assert r.baked is not None
        hdr = r.render_hdr(1)
    assert np.isfinite(hdr).all(), case
    assert (hdr[..., :3] >= 0.0).all(), case


def test_a_zero_length_vertex_normal_takes_the_shading_one(vk_ctx, tmp_path):
    scene = small_scene()
    floor = scene.meshes[0].primitives[0]
    zeroed = replace(floor, normals=np.zeros_like(floor.normals))
    broken = replace(scene, meshes=[replace(scene.meshes[0], primitives=[zeroed]),
                                    scene.meshes[1]])
    bake = write_fake_bake(tmp_path / "bake", broken)
    with Renderer(broken, RASTER, size=(48, 32), env="sky", env_size=32, ctx=vk_ctx,
                  bake=bake) as r:
        hdr = r.render_hdr(1)
    assert np.isfinite(hdr).all() and (hdr[..., :3] >= 0.0).all()
