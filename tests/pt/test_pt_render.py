"""The reference path tracer on lavapipe: furnaces, every asset, hard cases, convergence.

Every render checks that no sample was rejected (radiance alpha = samples per pixel) and
the guard fixture fails on any validation message."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from tests.raster.test_raster_render import ASSET_MODELS

pytestmark = pytest.mark.gpu
PT = Path(__file__).resolve().parents[2] / "pipelines" / "reference_pt.yaml"


def trace(ctx, scene, spp, size=(48, 32), env=None, **params):
    from himalaya.app.renderer import Renderer

    overrides = {"trace": params} if params else None
    with Renderer(scene, PT, ctx=ctx, size=size, env=env, env_size=16,
                  overrides=overrides) as r:
        assert "trace" in {p.name for p in r.plan.passes}
        radiance = r.render_hdr(spp)
    assert np.isfinite(radiance).all()
    rejected = spp * size[0] * size[1] - float(radiance[..., 3].sum())
    assert rejected == 0, f"{rejected} samples rejected"
    return radiance[..., :3]


def glossy_albedo(f0: float, roughness: float, diffuse: float, n: int = 200_000) -> float:
    """Directional albedo at N.V = 1 of the glTF BRDF (no multiple scattering), float64:
    integral over L of ((1 - F) diffuse / pi + D V F) cos(theta_l)."""
    r = max(roughness, 0.045)
    a2 = (r * r) ** 2
    # mu = 1 - s^6 crowds the samples where a sharp lobe lives (mu -> 1)
    s = (np.arange(n) + 0.5) / n
    mu = 1.0 - s**6
    dmu = 6.0 * s**5 / n
    h = np.sqrt((1.0 + mu) / 2.0)  # N.H = V.H when V = N
    d = a2 / (np.pi * ((h * h) * (a2 - 1.0) + 1.0) ** 2)
    vis = 0.5 / (mu * np.sqrt(1.0 * (1 - a2) + a2) + np.sqrt(mu * mu * (1 - a2) + a2))
    f = f0 + (1.0 - f0) * (1.0 - h) ** 5
    integrand = ((1.0 - f) * diffuse / np.pi + d * vis * f) * mu
    return float((integrand * dmu).sum() * 2.0 * np.pi)


def test_white_furnace(vk_ctx):
    """Mirror, rough metal and dielectric spheres in a uniform white environment. The
    tolerance covers the Monte Carlo error of 4x4 pixels x 64 samples (a few 1e-3 here)
    and the mirror's minimum roughness."""
    from tests.raster.test_ibl_furnace import ROUGHNESS, furnace_scene

    w, h = 120, 80
    env = np.ones((16, 32, 3), np.float32)
    radiance = trace(vk_ctx, furnace_scene(), 64, size=(w, h), env=env, max_bounces=4)
    for row, metallic in enumerate((1.0, 0.0)):
        for col, rough in enumerate(ROUGHNESS):
            px = int(((3.0 * col - 3.0) / 4.8 * 0.5 + 0.5) * w)
            py = int((0.5 - (1.5 - 3.0 * row) / 3.2 * 0.5) * h)
            got = float(radiance[py - 2:py + 2, px - 2:px + 2].mean())
            want = glossy_albedo(1.0 if metallic else 0.04, rough, 0.0 if metallic else 1.0)
            assert abs(got - want) <= 0.02 * want, (metallic, rough, got, want)


def test_mirror_returns_the_environment(vk_ctx):
    from himalaya.scene.procedural import uv_sphere
    from himalaya.scene.scene_data import Camera, Instance, Material, Mesh, SceneData

    scene = SceneData()
    scene.materials = [Material(base_color=(1, 1, 1, 1), metallic=1.0, roughness=0.0)]
    scene.meshes = [Mesh("s", [uv_sphere(1.0, 32, 64, material=0)])]
    scene.instances = [Instance(0, np.eye(4))]
    cam = np.eye(4)
    cam[2, 3] = 5.0
    scene.cameras = [Camera("o", "orthographic", cam, znear=0.1, zfar=10.0, xmag=1.5,
                            ymag=1.0)]
    radiance = trace(vk_ctx, scene, 16, size=(48, 32), env=np.full((16, 32, 3), 2.0,
                                                                    np.float32))
    centre = float(radiance[14:18, 22:26].mean())
    assert abs(centre - 2.0 * glossy_albedo(1.0, 0.0, 0.0)) < 0.01 * 2.0


@pytest.mark.parametrize("model", ASSET_MODELS)
def test_every_asset_traces(vk_ctx, assets, model):
    radiance = trace(vk_ctx, assets / "gltf" / model, 4, env="sky")
    assert radiance.max() > 0.0


def _lamp_scene(offset: float = 0.0, radiance: float = 20.0, lamp: float = 1.0,
                scale: float = 1.0):
    from himalaya.scene.camera import look_at
    from himalaya.scene.procedural import plane, uv_sphere
    from himalaya.scene.scene_data import Camera, Instance, Material, Mesh, SceneData

    scene = SceneData()
    scene.materials = [Material(base_color=(0.8, 0.8, 0.8, 1), metallic=0.0, roughness=0.7),
                       Material(emissive=(radiance,) * 3, metallic=0.0, roughness=1.0)]
    scene.meshes = [Mesh("floor", [plane(8.0, 2, material=0)]),
                    Mesh("ball", [uv_sphere(0.5, 16, 32, material=0)]),
                    Mesh("lamp", [plane(lamp, 1, material=1)])]
    o = np.array([offset, 0.0, offset])

    def at(p, rx=0.0):
        t = np.eye(4)
        c, s = np.cos(rx), np.sin(rx)
        t[:3, :3] = np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) * scale
        t[:3, 3] = o + np.asarray(p) * scale
        return t

    scene.instances = [Instance(0, at([0, 0, 0])), Instance(1, at([0, 0.5, 0])),
                       Instance(2, at([0, 2.5, 0], np.pi))]  # facing down
    eye = o + np.array([0.0, 2.0, 4.0]) * scale
    scene.cameras = [Camera("c", "perspective", np.linalg.inv(look_at(eye, o)), yfov=0.9,
                            znear=0.05, zfar=None)]
    return scene


def test_emitters_alone_light_the_scene(vk_ctx):
    radiance = trace(vk_ctx, _lamp_scene(), 8, env=None)
    floor = radiance[24:30, 4:12].mean()
    assert floor > 0.05


def test_far_from_the_origin_there_is_no_acne(vk_ctx):
    """10^5 m from the origin a float32 position is good to 8 mm, so the scene is built
    in tens of metres there; self-intersection would darken it with speckles."""
    near = trace(vk_ctx, _lamp_scene(0.0, radiance=2000.0, lamp=1.0, scale=10.0), 16,
                 env=None)
    far = trace(vk_ctx, _lamp_scene(1e5, radiance=2000.0, lamp=1.0, scale=10.0), 16,
                env=None)
    assert abs(far.mean() - near.mean()) < 0.03 * near.mean()
    lit = near > 0.05
    assert np.mean(np.abs(far[lit] - near[lit]) / near[lit]) < 0.1


def test_black_environment_and_a_very_bright_small_emitter(vk_ctx):
    black = trace(vk_ctx, _lamp_scene(radiance=0.0), 4, env=np.zeros((8, 16, 3),
                                                                     np.float32))
    assert black.max() == 0.0
    bright = trace(vk_ctx, _lamp_scene(radiance=1e6, lamp=0.01), 8, env=None)
    assert bright.max() > 0.0


def test_error_falls_as_one_over_sqrt_n(vk_ctx):
    size = (24, 16)
    reference = trace(vk_ctx, _lamp_scene(), 512, size=size, env=None, max_bounces=2)
    errors = []
    for spp in (4, 16, 64):
        img = trace(vk_ctx, _lamp_scene(), spp, size=size, env=None, max_bounces=2)
        errors.append(float(np.sqrt(np.mean((img - reference) ** 2))))
    # x4 samples: error / 2 in expectation; allow the statistics some slack
    for a, b in itertools.pairwise(errors):
        assert 1.4 < a / b < 3.0, errors


def test_alpha_masked_geometry_casts_correct_shadows(vk_ctx):
    """A masked plane between the lamp and the floor: cut out (alpha under the cutoff) it
    lets the light through, kept it casts a shadow."""
    from himalaya.scene.procedural import plane
    from himalaya.scene.scene_data import Instance, Material, Mesh

    def with_screen(alpha: float):
        scene = _lamp_scene()
        scene.materials.append(Material(base_color=(1, 1, 1, alpha), alpha_mode="MASK",
                                        alpha_cutoff=0.5, double_sided=True))
        scene.meshes.append(Mesh("screen", [plane(3.0, 1, material=2)]))
        t = np.eye(4)
        t[1, 3] = 1.5
        scene.instances.append(Instance(3, t))
        return scene

    bare = trace(vk_ctx, _lamp_scene(), 8, env=None)
    cut = trace(vk_ctx, with_screen(0.2), 8, env=None)
    kept = trace(vk_ctx, with_screen(0.9), 8, env=None)
    floor = (slice(22, 32), slice(8, 40))
    assert abs(cut[floor].mean() - bare[floor].mean()) < 0.05 * bare[floor].mean()
    assert kept[floor].mean() < 0.5 * bare[floor].mean()


def test_accumulation_stops_at_the_target_sample_count(vk_ctx):
    from himalaya.app.renderer import Renderer

    with Renderer(_lamp_scene(), PT, ctx=vk_ctx, size=(16, 16), env=None, env_size=16,
                  overrides={"trace": {"target_samples": 3}}) as r:
        r.render_hdr(3)
        at_target = r.executor.readback("radiance")
        after = r.render_hdr(4)
        assert (at_target[..., 3] == 3).all()
        np.testing.assert_array_equal(after, at_target)
        r.set("trace", max_bounces=2)  # a change restarts the accumulation
        restarted = r.render_hdr(1)
        assert (restarted[..., 3] == 1).all()
