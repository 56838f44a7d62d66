"""IBL furnace: white spheres in a uniform white environment reflect what the BRDF's
directional albedo predicts (split sum with multiple-scattering compensation).

At N = V the raster path returns (1 - E) * diffuse + E * (1 + f0 (1/E1 - 1)), where E
is the specular lobe's directional albedo for the material's f0 and E1 that for f0 = 1.
The reference integrates the same GGX / height-correlated Smith / Schlick lobe in
float64; a white metal must come out as 1 whatever its roughness.
"""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.gpu
ROUGHNESS = (0.2, 0.5, 1.0)
# Cube and LUT resolution, fp16 storage and the split-sum's N = V = R assumption for the
# prefiltered lobe: a few percent at most for a uniform environment.
TOLERANCE = 0.03


def specular_albedo(f0: float, perceptual_roughness: float, n: int = 2048) -> float:
    """E(N.V = 1) = integral of D V F (N.L) over the hemisphere, float64."""
    r = max(perceptual_roughness, 0.045)
    a2 = (r * r) ** 2
    mu = (np.arange(n) + 0.5) / n  # cos(theta_l), V = N
    h = np.sqrt((1.0 + mu) / 2.0)  # N.H = V.H for V = N
    d = a2 / (np.pi * ((h * h) * (a2 - 1.0) + 1.0) ** 2)
    vis = 0.5 / (mu * np.sqrt(1.0 * (1 - a2) + a2) + 1.0 * np.sqrt(mu * mu * (1 - a2) + a2))
    f = f0 + (1.0 - f0) * (1.0 - h) ** 5
    # d(omega) = 2 pi sin(theta) d(theta) = 2 pi d(mu)
    return float(np.sum(d * vis * f * mu) * 2.0 * np.pi / n)


def expected(metallic: float, roughness: float) -> float:
    f0 = 1.0 if metallic else 0.04
    e, e1 = specular_albedo(f0, roughness), specular_albedo(1.0, roughness)
    diffuse = 0.0 if metallic else 1.0
    return (1.0 - e) * diffuse + e * (1.0 + f0 * (1.0 / e1 - 1.0))


def furnace_scene():
    from himalaya.scene.procedural import uv_sphere
    from himalaya.scene.scene_data import Camera, Instance, Material, Mesh, SceneData

    scene = SceneData(name="furnace")
    for row, metallic in enumerate((1.0, 0.0)):
        for col, rough in enumerate(ROUGHNESS):
            scene.materials.append(Material(base_color=(1, 1, 1, 1), metallic=metallic,
                                            roughness=rough))
            index = len(scene.materials) - 1
            scene.meshes.append(Mesh(f"s{index}", [uv_sphere(1.0, 32, 64, material=index)]))
            t = np.eye(4)
            t[0, 3], t[1, 3] = 3.0 * col - 3.0, 1.5 - 3.0 * row
            scene.instances.append(Instance(index, t))
    cam = np.eye(4)
    cam[2, 3] = 10.0
    scene.cameras.append(Camera("ortho", "orthographic", cam, znear=0.1, zfar=20.0,
                                xmag=4.8, ymag=3.2))
    return scene


def test_white_spheres_in_a_white_furnace(vk_ctx):
    from himalaya.app.renderer import Renderer

    w, h = 120, 80
    env = np.ones((32, 64, 3), np.float32)
    with Renderer(furnace_scene(), ctx=vk_ctx, size=(w, h), env=env, env_size=32,
                  settings={"msaa": 1}) as r:
        hdr = r.render_hdr(2)
    for row, metallic in enumerate((1.0, 0.0)):
        for col, rough in enumerate(ROUGHNESS):
            # sphere centre: x = 3 col - 3 of [-4.8, 4.8], y = 1.5 - 3 row of [-3.2, 3.2]
            px = int(((3.0 * col - 3.0) / 4.8 * 0.5 + 0.5) * w)
            py = int((0.5 - (1.5 - 3.0 * row) / 3.2 * 0.5) * h)
            got = float(hdr[py - 1:py + 1, px - 1:px + 1, :3].mean())
            want = expected(metallic, rough)
            assert abs(got - want) <= TOLERANCE * want, (metallic, rough, got, want)
