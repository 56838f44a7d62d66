"""Scene math that mutation testing (tools/mutate_python.sh) found unchecked: reverse-Z
projections with a finite far plane, look_at's inputs and degenerate up vectors,
glTF cameras of both kinds, framing a scene, cascades of small scenes away from the
origin, the metered exposure and what a scene's lighting writes into the GlobalUBO.
Every expected value is worked out here from the documented conventions."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from himalaya.scene.camera import View, framing_view, look_at, orthographic, perspective, scene_view
from himalaya.scene.cascades import fit_cascades
from himalaya.scene.exposure import ev100_for_illuminance, exposure_scale
from himalaya.scene.frame_lighting import write_scene_lighting
from himalaya.scene.procedural import box
from himalaya.scene.scene_data import Camera, Instance, Mesh, SceneData


def _ndc(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    clip = m @ np.r_[p, 1.0]
    return clip[:3] / clip[3]


def _assert_view_is_orthonormal(v: np.ndarray) -> None:
    assert np.isfinite(v).all()
    np.testing.assert_allclose(v[:3, :3] @ v[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(v[:3, :3]) == pytest.approx(1.0)


# ---- projections


def test_a_finite_perspective_maps_near_to_one_and_far_to_zero():
    near, far, yfov, aspect = 0.5, 40.0, 0.9, 1.5
    p = perspective(yfov, aspect, near, far)
    assert _ndc(p, np.array([0.0, 0.0, -near]))[2] == pytest.approx(1.0)
    assert _ndc(p, np.array([0.0, 0.0, -far]))[2] == pytest.approx(0.0, abs=1e-12)
    # in between, depth is near / z scaled to reach 0 at far: d = near (far - z) / (z (far - near))
    z = 3.0
    assert _ndc(p, np.array([0.0, 0.0, -z]))[2] == pytest.approx(
        near * (far - z) / (z * (far - near)))
    # the top of the field of view is y = -1 in Vulkan's clip space
    top = np.array([0.0, z * math.tan(yfov / 2), -z])
    assert _ndc(p, top)[1] == pytest.approx(-1.0)


def test_an_orthographic_box_maps_to_the_clip_cube_with_y_down():
    p = orthographic(2.0, 3.0, 1.0, 11.0)
    np.testing.assert_allclose(_ndc(p, np.array([2.0, 3.0, -1.0])), [1.0, -1.0, 1.0])
    np.testing.assert_allclose(_ndc(p, np.array([-2.0, -3.0, -11.0])), [-1.0, 1.0, 0.0],
                               atol=1e-12)


# ---- look_at


def test_look_at_takes_integer_points_and_a_target_closer_than_one():
    v = look_at([0, 0, 5], [0, 0, 0])
    _assert_view_is_orthonormal(v)
    np.testing.assert_allclose(v @ [0, 0, 0, 1.0], [0, 0, -5, 1])
    near = look_at(np.array([0.0, 0.0, 0.3]), np.zeros(3))
    _assert_view_is_orthonormal(near)
    np.testing.assert_allclose(near @ [0, 0, 0, 1.0], [0, 0, -0.3, 1], atol=1e-12)


def test_look_at_uses_the_up_it_is_given():
    v = look_at(np.array([-5.0, 0.0, 0.0]), np.zeros(3), up=[0, 0, 1])
    _assert_view_is_orthonormal(v)
    # looking along +x with +z up: the view's y axis is world +z
    np.testing.assert_allclose(v[1, :3], [0.0, 0.0, 1.0], atol=1e-12)


@pytest.mark.parametrize("axis", [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
def test_look_at_along_its_up_vector_still_gives_a_frame(axis):
    axis = np.array(axis)
    v = look_at(np.zeros(3), axis, up=axis)
    _assert_view_is_orthonormal(v)
    np.testing.assert_allclose(v[2, :3], -axis, atol=1e-12)


# ---- glTF cameras


def test_an_orthographic_gltf_camera_becomes_an_orthographic_view():
    transform = np.eye(4)
    transform[:3, 3] = (1.0, 2.0, 3.0)
    cam = Camera("o", "orthographic", transform, znear=0.5, zfar=20.0, xmag=4.0, ymag=2.0)
    v = scene_view(cam, 1.0)
    assert v.orthographic and (v.near, v.far, v.yfov) == (0.5, 20.0, 0.0)
    np.testing.assert_allclose(v.view, np.linalg.inv(transform))
    # the box |x| <= 4, |y| <= 2, -z in [0.5, 20] in front of the camera
    np.testing.assert_allclose(_ndc(v.view_proj, np.array([5.0, 4.0, 2.5])), [1.0, -1.0, 1.0])
    np.testing.assert_allclose(_ndc(v.view_proj, np.array([-3.0, 2.0, -17.0])),
                               [-1.0, 0.0, 0.0], atol=1e-12)
    # without zfar: 1000
    assert scene_view(Camera("o", "orthographic", transform), 1.0).far == 1000.0


def test_a_perspective_gltf_camera_keeps_its_planes_and_aspect():
    cam = Camera("p", "perspective", np.eye(4), yfov=0.7, aspect=2.0, znear=0.2, zfar=50.0)
    v = scene_view(cam, 1.0)  # the camera's own aspect wins over the viewport's
    assert not v.orthographic and (v.near, v.far, v.yfov) == (0.2, 50.0, 0.7)
    assert _ndc(v.proj, np.array([0.0, 0.0, -0.2]))[2] == pytest.approx(1.0)
    assert _ndc(v.proj, np.array([0.0, 0.0, -50.0]))[2] == pytest.approx(0.0, abs=1e-12)
    right = np.array([2.0 * math.tan(0.35), 0.0, -1.0])
    assert _ndc(v.proj, right)[0] == pytest.approx(1.0)
    free = scene_view(Camera("p", "perspective", np.eye(4), yfov=0.7), 3.0)
    assert _ndc(free.proj, np.array([3.0 * math.tan(0.35), 0.0, -1.0]))[0] == pytest.approx(1.0)


# ---- framing a scene


def _scene(size: float, at: tuple[float, float, float]) -> SceneData:
    t = np.eye(4)
    t[:3, 3] = at
    return SceneData(meshes=[Mesh("b", [box(size)])], instances=[Instance(0, t)])


@pytest.mark.parametrize(("size", "at", "aspect", "fov"), [
    (2.0, (10.0, -3.0, 4.0), 1.5, 45.0), (0.1, (0.0, 0.0, 0.0), 1.0, 45.0),
    (4.0, (-5.0, 2.0, 0.0), 0.5, 45.0), (1.0, (0.0, 1.0, 0.0), 1.0, 120.0),
])
def test_framing_touches_the_bounding_sphere_from_the_front_and_above(size, at, aspect, fov):
    scene = _scene(size, at)
    lo, hi = scene.bounds()
    centre = (lo + hi) / 2.0
    radius = max(np.linalg.norm(hi - lo) / 2.0, 1e-3)
    yfov = math.radians(fov)
    v = framing_view(scene, aspect, yfov)
    # the centre is straight ahead
    ndc = _ndc(v.view_proj, centre)
    np.testing.assert_allclose(ndc[:2], 0.0, atol=1e-9)
    # the sphere is tangent to the narrower pair of frustum planes
    half = min(yfov / 2.0, math.atan(math.tan(yfov / 2.0) * aspect))
    eye = v.position
    dist = np.linalg.norm(eye - centre)
    assert math.asin(radius / dist) == pytest.approx(half)
    # from the front (+z) and a little above, not from the side
    to_eye = (eye - centre) / dist
    assert to_eye[0] == pytest.approx(0.0, abs=1e-12) and to_eye[2] > 0.0
    assert 0.0 < math.degrees(math.asin(to_eye[1])) < 30.0
    # the near plane stays in front of the whole scene
    assert 0.0 < v.near <= dist - radius
    assert v.far is None and _ndc(v.proj, np.array([0.0, 0.0, -v.near]))[2] == pytest.approx(1.0)


# ---- cascades of a small scene away from the origin


SMALL_SCENES = {
    "+x+z": (np.array([8.0, 0.0, 8.0]), np.array([8.6, 0.2, 8.4])),
    "-x-z": (np.array([-8.6, 0.0, -8.4]), np.array([-8.0, 0.2, -8.0])),
}


@pytest.mark.parametrize("where", list(SMALL_SCENES))
@pytest.mark.parametrize("sun", [(1.0, 0.0, 0.0), (0.3, -0.8, 0.2), (0, -3, 0),
                                 (0.1, -0.2, 0.05)])
def test_every_caster_of_a_small_offset_scene_is_inside_every_cascade(where, sun):
    lo, hi = SMALL_SCENES[where]
    camera = View(look_at(lo - 2.0, (lo + hi) / 2), perspective(0.9, 1.0, 0.1), 0.1, None, 0.9)
    c = fit_cascades(camera, 1.0, sun, (lo, hi), count=3, distance=10.0,
                     split_blend=0.5, resolution=256)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    unit = np.array(sun, float) / np.linalg.norm(sun)
    for m in c.view_proj:
        depth = np.array([_ndc(m, p)[2] for p in corners])
        assert depth.min() >= 0.0 and depth.max() <= 1.0
        # the depth range starts at the caster nearest the sun (1e-3 of margin), not at
        # the light's eye: reverse-Z gives that caster a depth of nearly 1
        span = float(np.ptp(corners @ unit))
        assert depth.max() > 1.0 - 4e-3 / span
        # reverse-Z: toward the sun is nearer
        assert _ndc(m, corners[0] - unit)[2] > _ndc(m, corners[0])[2]


def test_a_light_direction_of_any_length_gives_the_same_cascades():
    camera = View(look_at(np.array([0.0, 2.0, 6.0]), np.zeros(3)),
                  perspective(0.9, 1.0, 0.1), 0.1, None, 0.9)
    bounds = (np.array([-3.0, 0.0, -3.0]), np.array([3.0, 1.0, 3.0]))

    def fit(d: np.ndarray):
        return fit_cascades(camera, 1.0, d, bounds, count=2, distance=20.0, split_blend=0.5,
                            resolution=512)

    d = np.array([0.2, -0.9, 0.3])
    for scale in (0.25, 4.0):
        np.testing.assert_allclose(fit(d * scale).view_proj, fit(d).view_proj, atol=1e-9)


def test_a_shadow_distance_inside_the_near_plane_still_gives_ordered_splits():
    camera = View(look_at(np.array([0.0, 2.0, 6.0]), np.zeros(3)),
                  perspective(0.9, 1.0, 0.5), 0.5, None, 0.9)
    c = fit_cascades(camera, 1.0, np.array([0.0, -1.0, 0.0]),
                     (np.array([-1.0, 0.0, -1.0]), np.array([1.0, 1.0, 1.0])),
                     count=2, distance=0.1, split_blend=0.5, resolution=256)
    assert np.all(c.splits > 0.5) and np.all(np.diff(c.splits) > 0)


# ---- exposure


@pytest.mark.parametrize("lux", [1e-3, 1.0, 100.0, 1e5])
def test_exposure_is_the_saturation_based_scale_of_the_reflected_light_meter(lux):
    # grey card luminance L = 0.18 E / pi; EV100 = log2(L * 100 / 12.5); scale 1 / (1.2 2^EV)
    luminance = 0.18 * lux / math.pi
    assert ev100_for_illuminance(lux) == pytest.approx(math.log2(luminance * 8.0))
    assert exposure_scale(lux) == pytest.approx(12.5 * math.pi / (1.2 * 0.18 * 100.0 * lux))


def test_exposure_without_light_is_one_and_tiny_light_is_capped():
    assert exposure_scale(0.0) == 1.0 and exposure_scale(-5.0) == 1.0
    assert ev100_for_illuminance(0.0) == pytest.approx(math.log2(0.18 * 1e-6 / math.pi * 8.0))


# ---- what the scene's lighting writes into the GlobalUBO


FRAME = np.dtype([
    ("light_count", "u4"), ("sun_light", "u4"), ("sun_direction", "f4", 4),
    ("sun_radiance", "f4", 4), ("env_cubemap", "u4"), ("irradiance_cubemap", "u4"),
    ("prefiltered_cubemap", "u4"), ("brdf_lut", "u4"), ("prefiltered_mips", "u4"),
    ("exposure", "f4"),
])


def _light(kind: str) -> SimpleNamespace:
    return SimpleNamespace(type=kind)


def test_scene_lighting_fills_the_sun_the_ibl_and_the_exposure():
    fd = np.zeros((), FRAME)
    lights = [_light("point"), _light("directional"), _light("spot")]
    sun = SimpleNamespace(direction=(0.0, -0.6, -0.8), color=(1.0, 0.5, 0.25), intensity=4.0)
    ibl = SimpleNamespace(environment_index=7, irradiance_index=8, prefiltered_index=9,
                          brdf_lut_index=10, prefiltered_mips=6)
    write_scene_lighting(fd, lights, sun, ibl, env_mean=2.0)
    assert (int(fd["light_count"]), int(fd["sun_light"])) == (3, 2)  # index + 1
    np.testing.assert_allclose(fd["sun_direction"], [0.0, -0.6, -0.8, 1.0], rtol=1e-6)
    np.testing.assert_allclose(fd["sun_radiance"], [4.0, 2.0, 1.0, 0.0])
    got = [int(fd[k]) for k in ("env_cubemap", "irradiance_cubemap", "prefiltered_cubemap",
                                "brdf_lut", "prefiltered_mips")]
    assert got == [7, 8, 9, 10, 5]  # the last mip's index
    # metered on the sun's illuminance plus the environment's pi * L on a horizontal surface
    lux = 4.0 + math.pi * 2.0
    assert float(fd["exposure"]) == pytest.approx(12.5 * math.pi / (21.6 * lux), rel=1e-6)


def test_scene_lighting_without_sun_or_environment():
    fd = np.zeros((), FRAME)
    write_scene_lighting(fd, [_light("point")], None, None, env_mean=5.0)
    assert (int(fd["light_count"]), int(fd["sun_light"]), int(fd["env_cubemap"])) == (1, 0, 0)
    assert float(fd["exposure"]) == 1.0  # no light: the environment's mean alone does not count
