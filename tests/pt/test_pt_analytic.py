"""The path tracer against closed forms computed here in float64, not against itself.

A horizontal plane (base colour RHO, metallic 0, roughness 1) is seen straight down by an
orthographic camera, so V = N at every pixel, and lit by one light with a black
environment. With max_bounces 1 the estimate is direct light only: the plane cannot see
itself, and light the emitter's own surface reflects back is a second bounce.

The plane is the glTF BRDF, not a pure Lambertian: at roughness 1 (alpha 1) GGX is
D = 1/pi and the height-correlated Smith visibility is 1 / (2 (N.V + N.L)), so

    f(L) = (1 - F) RHO / pi + F / (2 pi (1 + N.L)),   F = 0.04 + 0.96 (1 - V.H)^5,

written from the glTF specification (Appendix B), not from the shaders. Its specular
part is 1.3 to 2 % of the total here, more than the tolerances, so it is not left out.

Jitter is off (every camera ray through its pixel centre) and Russian roulette starts
after the last bounce, which makes a delta light's estimate noise-free: one sample per
pixel is exact up to float32 rounding. The area light is noisy; its tolerance comes from
the one-sample spread the test measures itself. The tracer's samples are a fixed function
of pixel and sample index, so a run gives the same image every time."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.gpu
PT = Path(__file__).resolve().parents[2] / "pipelines" / "reference_pt.yaml"

RHO = 0.8
SIZE = 32  # pixels on a side
HALF = 1.5  # orthographic half extent of the view, metres
CAMERA_HEIGHT = 5.0
# delta lights: float32 rounding only (measured worst pixel 3e-5, at the point light's
# grazing corners)
DELTA_RTOL = 2e-4


def _brdf_cos(l_dir: np.ndarray) -> np.ndarray:
    """f(V = N = +Y, L) * N.L of the plane's material for unit directions (..., 3) that
    are above the plane; 0 below."""
    n_dot_l = l_dir[..., 1]
    h = l_dir + np.array([0.0, 1.0, 0.0])
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    v_dot_h = h[..., 1]
    fresnel = 0.04 + 0.96 * (1.0 - v_dot_h) ** 5
    f = (1.0 - fresnel) * RHO / np.pi + fresnel / (2.0 * np.pi * (1.0 + n_dot_l))
    return np.where(n_dot_l > 0.0, f * n_dot_l, 0.0)


def _pixel_points(scale: float = 1.0) -> np.ndarray:
    """World (x, z) of every pixel centre on the plane, (SIZE, SIZE, 2). The camera's
    image axes may run either way along X and Z: every scene here is symmetric under
    x -> -x and z -> -z, and square, so x <-> z does not matter either."""
    c = ((np.arange(SIZE) + 0.5) / SIZE * 2.0 - 1.0) * HALF * scale
    x, z = np.meshgrid(c, c)
    return np.stack([x, z], axis=-1)


def _scene(scale: float = 1.0) -> Any:
    """The plane and the camera looking straight down at its centre; no lights yet."""
    from himalaya.scene.procedural import plane
    from himalaya.scene.scene_data import Camera, Instance, Material, Mesh, SceneData

    scene = SceneData(name="analytic")
    scene.materials = [Material(base_color=(RHO, RHO, RHO, 1.0), metallic=0.0,
                                roughness=1.0)]
    # far wider than the view, so every BSDF-sampled ray from a visible point that misses
    # the light leaves into the black environment
    scene.meshes = [Mesh("floor", [plane(40.0 * scale, 1, material=0)])]
    scene.instances = [Instance(0, np.eye(4))]
    cam = np.eye(4)
    # columns: camera X = world X, camera Y = world -Z, camera Z = world +Y (it looks
    # down its -Z, so at the floor)
    cam[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    cam[1, 3] = CAMERA_HEIGHT * scale
    scene.cameras = [Camera("down", "orthographic", cam, znear=0.1 * scale,
                            zfar=2.0 * CAMERA_HEIGHT * scale, xmag=HALF * scale,
                            ymag=HALF * scale)]
    return scene


def _traced(ctx: Any, scene: Any, spp: int, *, first: bool = False
            ) -> tuple[np.ndarray, np.ndarray | None]:
    """Radiance (SIZE, SIZE) after ``spp`` samples (the scenes are grey), and with
    ``first`` also the image after the first sample alone."""
    from himalaya.app.renderer import Renderer

    params = {"max_bounces": 1, "clamp": 0.0, "jitter": False}
    with Renderer(scene, PT, ctx=ctx, size=(SIZE, SIZE), env=None,
                  overrides={"trace": params}) as r:
        one = r.render_hdr(1) if first else None
        radiance = r.render_hdr(spp - 1 if first else spp)
    assert np.isfinite(radiance).all()
    assert (radiance[..., 3] == spp).all(), "samples were rejected"
    # grey scene, grey light: the channels must agree before one of them stands for all
    np.testing.assert_allclose(radiance[..., 0], radiance[..., 2], rtol=1e-5, atol=1e-7)
    return radiance[..., 1].astype(np.float64), None if one is None else one[..., 1]


def _pointing(direction: np.ndarray, position: np.ndarray | None = None) -> np.ndarray:
    """A light's transform: its -Z along ``direction`` (where the light travels)."""
    z = -np.asarray(direction, np.float64)
    z /= np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    t = np.eye(4)
    t[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    if position is not None:
        t[:3, 3] = position
    return t


# --- 1. the sun -------------------------------------------------------------------------

SUN_LUX = 3.0


def _sun_travel(zenith: float) -> np.ndarray:
    """Where sunlight travels for a sun at ``zenith`` from straight up, over +X (past pi/2
    the sun is below the horizon)."""
    return np.array([-math.sin(zenith), -math.cos(zenith), 0.0])


@pytest.mark.parametrize("zenith_deg", [30.0, 65.0])
def test_sun_on_the_plane(vk_ctx: Any, zenith_deg: float) -> None:
    """L = E cos(theta) f: two angles, so that sin for cos, a missing cosine or a
    direction that is not the light's -Z all fail."""
    from himalaya.scene.scene_data import Light

    zenith = math.radians(zenith_deg)
    scene = _scene()
    scene.lights = [Light("directional", (1.0, 1.0, 1.0), SUN_LUX,
                          _pointing(_sun_travel(zenith)))]
    got, _ = _traced(vk_ctx, scene, 1)
    to_sun = -_sun_travel(zenith)
    want = SUN_LUX * float(_brdf_cos(to_sun))
    ratio = got / want
    print(f"sun at {zenith_deg} deg: renderer / expected {ratio.mean():.6f} "
          f"(min {ratio.min():.6f}, max {ratio.max():.6f})")
    np.testing.assert_allclose(got, want, rtol=DELTA_RTOL)


def test_sun_below_the_horizon_leaves_the_plane_black(vk_ctx: Any) -> None:
    """The same sun mirrored under the plane lights its back, which a single-sided plane
    does not have; a sun direction flipped in the tracer would light the front."""
    from himalaya.scene.scene_data import Light

    scene = _scene()
    travel = _sun_travel(math.radians(30.0)) * np.array([1.0, -1.0, 1.0])  # travels up
    scene.lights = [Light("directional", (1.0, 1.0, 1.0), SUN_LUX, _pointing(travel))]
    got, _ = _traced(vk_ctx, scene, 1)
    assert got.max() == 0.0, got.max()


# --- 2. a point light -------------------------------------------------------------------

CANDELA = 4.0
LAMP_HEIGHT = 1.0


def _point_scene(scale: float = 1.0, intensity: float = CANDELA) -> Any:
    from himalaya.scene.scene_data import Light

    scene = _scene(scale)
    t = np.eye(4)
    t[1, 3] = LAMP_HEIGHT * scale
    # no range: glTF's window would otherwise dim it with distance
    scene.lights = [Light("point", (1.0, 1.0, 1.0), intensity, t, range=None)]
    return scene


def _point_expected(scale: float = 1.0, intensity: float = CANDELA) -> np.ndarray:
    """I / d^2 on a surface facing the lamp, times f N.L: the cos^3(alpha) / h^2 falloff
    (N.L = cos alpha, d = h / cos alpha) with the BRDF's own dependence on alpha."""
    xz = _pixel_points(scale)
    to_lamp = np.concatenate([-xz[..., :1], np.full_like(xz[..., :1], LAMP_HEIGHT * scale),
                              -xz[..., 1:]], axis=-1)
    d2 = (to_lamp**2).sum(-1)
    return intensity / d2 * _brdf_cos(to_lamp / np.sqrt(d2)[..., None])


def test_point_light_over_the_plane(vk_ctx: Any) -> None:
    """Per pixel: the view's corners are 64 degrees off the lamp's foot, where cos^3 is
    0.08, so an inverse distance instead of its square, a missing cosine or a range
    window all fail."""
    got, _ = _traced(vk_ctx, _point_scene(), 1)
    want = _point_expected()
    ratio = got / want
    print(f"point light: renderer / expected {ratio.mean():.6f} "
          f"(min {ratio.min():.6f}, max {ratio.max():.6f})")
    np.testing.assert_allclose(got, want, rtol=DELTA_RTOL)


def test_point_light_ten_times_farther_and_a_hundred_times_brighter(vk_ctx: Any) -> None:
    """Every length x10 and I x100: the same irradiance everywhere, so the same image."""
    got, _ = _traced(vk_ctx, _point_scene(10.0, 100.0 * CANDELA), 1)
    np.testing.assert_allclose(got, _point_expected(), rtol=DELTA_RTOL)


# --- 3. an emissive quad: next-event estimation and BSDF hits under MIS -------------------

LE = 5.0  # emitted radiance, W/(sr m^2): emissive colour x strength
QUAD_SIDE = 2.0
QUAD_HEIGHT = 1.0
QUAD_SPP = 256


def _quad_scene(scale: float = 1.0, radiance: float = LE) -> Any:
    from himalaya.scene.procedural import plane
    from himalaya.scene.scene_data import Instance, Material, Mesh

    scene = _scene(scale)
    # black and metallic: nothing but its emission, should a path ever bounce off it
    scene.materials.append(Material(base_color=(0.0, 0.0, 0.0, 1.0), metallic=1.0,
                                    roughness=1.0, emissive=(radiance,) * 3))
    scene.meshes.append(Mesh("lamp", [plane(QUAD_SIDE, 1, material=1)]))
    t = np.eye(4)
    # turned over about X to face the floor; single-sided, so the camera above sees
    # through its back
    t[:3, :3] = np.diag([1.0, -1.0, -1.0]) * scale
    t[1, 3] = QUAD_HEIGHT * scale
    scene.instances.append(Instance(1, t))
    return scene


def _corner_irradiance(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Irradiance per unit radiance at a point under one corner of a rectangle of sides
    x and y (in units of its height) parallel to the receiver: pi times the view factor
    of a plane element to a parallel rectangle with the element's normal through a
    corner (Howell's catalogue of configuration factors), odd in x and in y."""
    ax, ay = np.sqrt(1.0 + x * x), np.sqrt(1.0 + y * y)
    return 0.5 * (x / ax * np.arctan(y / ax) + y / ay * np.arctan(x / ay))


def _quad_irradiance_closed_form(xz: np.ndarray) -> np.ndarray:
    """E / Le under the quad (side QUAD_SIDE, height QUAD_HEIGHT, centred over the origin)
    at points (..., 2): four corner rectangles, signed."""
    h, s = QUAD_HEIGHT, QUAD_SIDE / 2.0
    x0, x1 = (-s - xz[..., 0]) / h, (s - xz[..., 0]) / h
    z0, z1 = (-s - xz[..., 1]) / h, (s - xz[..., 1]) / h
    return (_corner_irradiance(x1, z1) - _corner_irradiance(x0, z1)
            - _corner_irradiance(x1, z0) + _corner_irradiance(x0, z0))


def _quad_expected(xz: np.ndarray, n: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """Le * integral over the quad of f N.L cos_e / r^2 dA at points (..., 2), by
    Gauss-Legendre quadrature in float64; also the same integral without f (E / Le), to
    check the quadrature against the closed form."""
    g, w = np.polynomial.legendre.leggauss(n)
    s = QUAD_SIDE / 2.0
    q = g * s
    wq = w * s
    qx, qz = np.meshgrid(q, q, indexing="ij")
    wa = np.outer(wq, wq)
    dx = qx - xz[..., 0, None, None]
    dz = qz - xz[..., 1, None, None]
    r2 = dx * dx + dz * dz + QUAD_HEIGHT**2
    r = np.sqrt(r2)
    cos_e = QUAD_HEIGHT / r  # the quad faces straight down, the receiver straight up
    l_dir = np.stack([dx / r, cos_e, dz / r], axis=-1)
    geometry = cos_e / r2 * wa  # cos_e dA / r^2: the solid angle element
    e = (geometry * cos_e).sum(axis=(-2, -1))
    radiance = (geometry * _brdf_cos(l_dir)).sum(axis=(-2, -1))
    return LE * radiance, e


def test_quadrature_matches_the_closed_form() -> None:
    """The float64 integrator the quad test relies on, against the rectangle formula."""
    xz = _pixel_points()
    _, e = _quad_expected(xz)
    np.testing.assert_allclose(e, _quad_irradiance_closed_form(xz), rtol=1e-9)
    # the formula itself, by symmetry: under the centre of a square of side 2h, four
    # unit corners give E / Le = 4 atan(1 / sqrt 2) / sqrt 2 = 1.741
    centre = _quad_irradiance_closed_form(np.zeros(2))
    assert abs(centre - 4.0 / math.sqrt(2.0) * math.atan(1.0 / math.sqrt(2.0))) < 1e-12
    # a quad covering the whole sky gives pi, the irradiance of a uniform hemisphere
    assert abs(_corner_irradiance(np.array(1e9), np.array(1e9)) * 4.0 - np.pi) < 1e-6


def _quad_tolerance(one: np.ndarray, want: np.ndarray, spp: int, pixels: int) -> float:
    """Four standard errors of a relative mean over ``pixels`` pixels of ``spp`` samples,
    with the spread of one sample measured from the first-sample image (every pixel's
    first sample is its own random rotation of the sequence). The low-discrepancy
    sequence converges faster than this, so it is an upper bound."""
    sigma = float(np.std(one / want))
    # measured 0.74: an estimator far noisier than that would widen its own tolerance
    assert sigma < 1.5, sigma
    return 4.0 * sigma / math.sqrt(spp * pixels)


def _blocks(size: int = 8) -> list[tuple[slice, slice]]:
    return [(slice(i, i + size), slice(j, j + size))
            for i in range(0, SIZE, size) for j in range(0, SIZE, size)]


def test_emissive_quad_over_the_plane(vk_ctx: Any) -> None:
    """Emitter sampling and BSDF hits meet under the power heuristic: an emitter pdf off
    by a factor biases the weighted sum. The quad is twice as wide as it is high above
    the floor, so both strategies carry weight. Checked over the centre (the emitter
    near and wide), the edge pixels (grazing) and the whole image, and per 8 x 8 block so
    that a bias confined to one part of the image does not average away."""
    got, one = _traced(vk_ctx, _quad_scene(), QUAD_SPP, first=True)
    assert one is not None
    want, _ = _quad_expected(_pixel_points())
    centre = (slice(SIZE // 2 - 4, SIZE // 2 + 4),) * 2
    edge = np.ones((SIZE, SIZE), bool)
    edge[4:-4, 4:-4] = False
    regions: list[tuple[str, Any]] = [("centre", centre), ("edge", edge),
                                      ("all", np.s_[:, :])]
    regions += [(f"block {b[0].start},{b[1].start}", b) for b in _blocks()]
    for name, region in regions:
        r = float(got[region].mean() / want[region].mean())
        tol = _quad_tolerance(one[region], want[region], QUAD_SPP, got[region].size)
        if not name.startswith("block"):
            print(f"quad {name}: renderer / expected {r:.5f} (tolerance {tol:.5f})")
        assert abs(r - 1.0) < tol, (name, r, tol)


# --- 4. scale invariance ----------------------------------------------------------------


def test_emissive_quad_ten_times_larger(vk_ctx: Any) -> None:
    """Every length x10 with the same radiance: the emitter's power grows x100 (Le x area
    x pi, what the emitter table samples by), but it fills the same solid angle from every
    point, so the image is the same. (Radiance x100 would make it x100 brighter; it is
    the point light's intensity that goes with the square of the distance.)"""
    base, one = _traced(vk_ctx, _quad_scene(), QUAD_SPP, first=True)
    big, _ = _traced(vk_ctx, _quad_scene(10.0), QUAD_SPP)
    assert one is not None
    want, _ = _quad_expected(_pixel_points())
    for region in [np.s_[:, :], *_blocks()]:
        r = float(big[region].mean() / base[region].mean())
        tol = _quad_tolerance(one[region], want[region], QUAD_SPP, big[region].size)
        assert abs(r - 1.0) < tol, (region, r, tol)
    # Pixel seeds and sequence dimensions do not depend on the scene, so each sample
    # lands at the same relative place in both: what differs is float rounding, far
    # below the noise. The median leaves room for the odd sample that rounds to the
    # other triangle of the quad or past its edge.
    rel = np.abs(big / base - 1.0)
    print(f"quad x10: scaled / base {big.mean() / base.mean():.6f}; per pixel median "
          f"{np.median(rel):.1e}, worst {rel.max():.1e}")
    assert np.median(rel) < 1e-3


def test_the_flat_normal_index_matches_the_bindless_table():
    import re
    from pathlib import Path

    from himalaya.rhi.bindless import FLAT_NORMAL

    text = (Path(__file__).resolve().parents[2] / "shaders" / "common" / "material.glsl")
    m = re.search(r"#define TEXTURE_FLAT_NORMAL (\d+)u", text.read_text())
    assert m is not None and int(m.group(1)) == FLAT_NORMAL
