"""Objects a scene marks dynamic (glTF node extras "dynamic": true): the bake leaves them
out (no lightmap texels, no shadow or bounce, and moving them keeps the bake), and the
raster path lights them with the probes' irradiance, nine harmonics per probe projected
from its capture."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from himalaya.scene.content_hash import scene_content_hash
from himalaya.scene.gltf import load_gltf
from himalaya.scene.gltf.errors import SceneError
from himalaya.scene.lightmap.layout import prepare_lightmap_uvs
from himalaya.scene.probes.irradiance import irradiance_sh9, sh9_basis
from himalaya.scene.probes.proxy import cube_texel_directions
from himalaya.scene.scene_data import Instance, Material
from tests.baked.fake_bake import PARAMS, small_scene, write_fake_bake
from tests.scene.gltf_builder import GltfBuilder

RASTER = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
BAKE = Path(__file__).resolve().parents[2] / "pipelines" / "bake.yaml"
SKY = np.ones((16, 32, 3), np.float32)  # uniform radiance 1


def moving_box(scene, dynamic: bool = True, dx: float = 0.0):
    box = scene.instances[1]
    t = np.array(box.transform)
    t[0, 3] += dx
    return replace(scene, instances=[scene.instances[0], Instance(1, t, dynamic=dynamic)])


def test_node_extras_mark_a_subtree_dynamic(tmp_path):
    b = GltfBuilder()
    quad = b.quad_mesh()
    child = b.node(root=False, mesh=quad, name="child")
    b.node(mesh=quad, name="parent", children=[child], extras={"dynamic": True})
    b.node(mesh=quad, name="still", extras={"dynamic": 0})
    scene = load_gltf(b.write(tmp_path / "s.gltf"))
    assert {i.name: i.dynamic for i in scene.instances} == {
        "parent": True, "child": True, "still": False}
    bad = GltfBuilder()
    bad.node(mesh=bad.quad_mesh(), name="odd", extras={"dynamic": "yes"})
    with pytest.raises(SceneError, match=r"extras\.dynamic is 'yes'"):
        load_gltf(bad.write(tmp_path / "bad.gltf"))


def test_a_dynamic_object_is_not_the_bakes_content():
    scene = small_scene()
    fixed = scene_content_hash(moving_box(scene, dynamic=False))
    assert scene_content_hash(moving_box(scene, dynamic=False, dx=0.5)) != fixed
    dynamic = scene_content_hash(moving_box(scene))
    assert dynamic != fixed  # being dynamic is content; where it is, not
    assert scene_content_hash(moving_box(scene, dx=0.5)) == dynamic
    layout = prepare_lightmap_uvs(moving_box(scene), PARAMS).scene.lightmap
    assert layout.placements[0] is not None and layout.placements[1] is None


def test_the_irradiance_harmonics_of_a_cube():
    """Radiance 1 + d.y (a band-1 function, which nine harmonics hold exactly) gives
    E(n) = pi + (2 pi / 3) n.y; a uniform one pi L everywhere."""
    d = cube_texel_directions(32)
    cube = np.repeat((1.0 + d[..., 1])[..., None], 3, axis=-1)
    c = irradiance_sh9(cube)
    normals = np.array([[0, 1, 0], [0, -1, 0], [1, 0, 0], [0.6, 0.0, 0.8]], np.float64)
    got = sh9_basis(normals) @ c
    want = np.pi + (2.0 * np.pi / 3.0) * normals[:, 1]
    np.testing.assert_allclose(got, np.repeat(want[:, None], 3, axis=1), rtol=2e-3,
                               atol=2e-3)
    uniform = irradiance_sh9(np.full((6, 8, 8, 4), 0.25))
    np.testing.assert_allclose(sh9_basis(normals) @ uniform, np.pi * 0.25, rtol=1e-6)


@pytest.mark.gpu
def test_the_raster_path_lights_a_dynamic_object_with_the_probes(vk_ctx, tmp_path):
    """Without an environment, a dynamic box's light is the probe's alone: four times
    the probe's radiance, four times the box's pixels; the lightmapped floor's diffuse
    light does not follow the probe."""
    from himalaya.app.renderer import Renderer

    scene = moving_box(small_scene())
    frames = {}
    for radiance in (0.5, 2.0):
        bake = write_fake_bake(tmp_path / f"bake{radiance}", scene, env="none",
                               radiance=radiance)
        with Renderer(scene, RASTER, size=(64, 48), env=None, ctx=vk_ctx, bake=bake) as r:
            assert r.baked is not None
            frames[radiance] = r.render_hdr(1)[..., :3].astype(np.float64)
    a, b = frames[0.5], frames[2.0]
    lit = a.mean(-1) > 1e-4
    ratio = b.mean(-1)[lit] / a.mean(-1)[lit]
    assert np.isfinite(b).all() and lit.mean() > 0.1
    assert (np.abs(ratio - 4.0) < 0.02).mean() > 0.1  # the box
    assert (ratio < 2.0).mean() > 0.3  # the floor: its lightmap's light


@pytest.mark.gpu
def test_the_bake_does_not_see_a_dynamic_object(vk_ctx, tmp_path):
    """The floor under a box: darker with a static box, and baked as if the box were not
    there with a dynamic one (its texels are the empty scene's, sample for sample)."""
    from himalaya.app.renderer import Renderer

    def floor_texels(scene):
        prepared = prepare_lightmap_uvs(scene, PARAMS).scene
        with Renderer(prepared, BAKE, size=(16, 16), env=SKY, env_size=16, ctx=vk_ctx,
                      settings={"aliasing": False, "probe_max": 1, "probe_face_size": 4}
                      ) as r:
            r.executor.render(4)
            e = r.executor.readback("lm_irradiance")
        p = prepared.lightmap.placements[0]
        return e[p.y:p.y + p.height, p.x:p.x + p.width, :3].astype(np.float64)

    base = small_scene()  # a dark box: it shadows more than it bounces
    base.materials.append(Material(base_color=(0.05, 0.05, 0.05, 1.0), metallic=0.0))
    box = base.meshes[1]
    base.meshes[1] = replace(box, primitives=[replace(box.primitives[0], material=1)])
    empty = replace(base, instances=[base.instances[0]])
    static, dynamic, none = (floor_texels(s) for s in (moving_box(base, dynamic=False),
                                                       moving_box(base), empty))
    assert static.sum() < 0.97 * none.sum()  # the static box shadows the floor
    np.testing.assert_allclose(dynamic, none, rtol=1e-6, atol=1e-6)
