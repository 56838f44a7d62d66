"""The viewer's free camera: pure math, no window or GPU."""

from __future__ import annotations

import math

import numpy as np
import pytest

from himalaya.app.viewer.free_camera import (
    MAX_DT,
    PITCH_LIMIT,
    SPEED_RANGE,
    FreeCamera,
    InputState,
    base_speed,
)
from himalaya.scene.camera import View, framing_view, look_at, perspective, scene_view
from himalaya.scene.default_scene import default_scene
from himalaya.scene.procedural import box
from himalaya.scene.scene_data import Camera, Instance, Mesh, SceneData

ASPECT = 16.0 / 9.0


def held(*keys: str) -> InputState:
    return InputState(keys=frozenset(keys))


def press(*actions: str) -> InputState:
    return InputState(actions=frozenset(actions))


def look(dx: float, dy: float) -> InputState:
    return InputState(mouse_delta=(dx, dy), look=True)


def camera_to_world(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.linalg.inv(look_at(eye, target))


def scene_with_cameras(count: int = 2, size: float = 1.0) -> SceneData:
    scene = SceneData(name="two cameras")
    scene.meshes.append(Mesh("ball", [box(size)]))
    scene.instances.append(Instance(mesh=0, transform=np.eye(4)))
    for i in range(count):
        eye = np.array([3.0 * (i + 1), 1.0 + i, 2.0])
        scene.cameras.append(Camera(f"cam{i}", "perspective",
                                    camera_to_world(eye, np.zeros(3)), yfov=0.5 + 0.1 * i))
    return scene


def fixed_camera(**kw: float) -> FreeCamera:
    return FreeCamera(None, speed=4.0, **kw)  # 1 m per 0.25 s step


# -- moving --------------------------------------------------------------------------------


@pytest.mark.parametrize(("key", "expected"), [
    ("forward", [0, 0, -1]), ("back", [0, 0, 1]), ("left", [-1, 0, 0]),
    ("right", [1, 0, 0]), ("up", [0, 1, 0]), ("down", [0, -1, 0]),
])
def test_keys_move_along_the_view_axes(key: str, expected: list[float]) -> None:
    cam = fixed_camera()
    assert cam.update(0.25, held(key))
    np.testing.assert_allclose(cam.position, expected, atol=1e-12)


def test_forward_is_minus_z_in_view_space_after_turning() -> None:
    cam = fixed_camera(yaw=0.7, pitch=0.3)
    cam.update(0.25, held("forward"))
    in_view = cam.view_matrix() @ np.array([0.0, 0.0, 0.0, 1.0])
    # The origin, where the camera started, is now straight behind it.
    np.testing.assert_allclose(in_view[:3], [0.0, 0.0, 1.0], atol=1e-12)
    cam.update(0.25, held("right"))
    start = cam.view_matrix() @ np.array([0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(start[:3], [-1.0, 0.0, 1.0], atol=1e-12)


def test_diagonals_are_not_faster() -> None:
    cam = fixed_camera()
    cam.update(0.25, held("forward", "right"))
    assert np.linalg.norm(cam.position) == pytest.approx(1.0)


def test_modifiers_scale_speed() -> None:
    fast, slow = fixed_camera(), fixed_camera()
    fast.update(0.25, held("forward", "fast"))
    slow.update(0.25, held("forward", "slow"))
    assert np.linalg.norm(fast.position) == pytest.approx(4.0)
    assert np.linalg.norm(slow.position) == pytest.approx(0.25)


def test_a_stall_is_not_a_leap() -> None:
    cam = fixed_camera()
    cam.update(5.0, held("forward"))  # a breakpoint, a shader compile
    assert np.linalg.norm(cam.position) == pytest.approx(4.0 * MAX_DT)


def test_frame_rate_independent() -> None:
    a, b = fixed_camera(yaw=0.3, pitch=-0.2), fixed_camera(yaw=0.3, pitch=-0.2)
    keys = held("forward", "left", "up")
    a.update(1.0 / 30.0, keys)
    b.update(1.0 / 60.0, keys)
    b.update(1.0 / 60.0, keys)
    np.testing.assert_allclose(a.position, b.position, atol=1e-12)
    assert np.linalg.norm(a.position) > 0.0


def test_mouse_look_is_per_pixel() -> None:
    a, b = fixed_camera(), fixed_camera()
    a.update(1.0 / 30.0, look(40.0, -10.0))
    b.update(1.0 / 144.0, look(20.0, -5.0))
    b.update(1.0 / 144.0, look(20.0, -5.0))
    assert (a.yaw, a.pitch) == pytest.approx((b.yaw, b.pitch))
    assert a.yaw < 0.0 < a.pitch  # mouse right turns right, mouse up looks up


def test_mouse_moves_nothing_without_the_button() -> None:
    cam = fixed_camera()
    assert not cam.update(0.1, InputState(mouse_delta=(50.0, 50.0), look=False))
    assert (cam.yaw, cam.pitch) == (0.0, 0.0)


def test_pitch_is_clamped() -> None:
    cam = fixed_camera()
    cam.update(0.01, look(0.0, -1e6))
    assert cam.pitch == pytest.approx(PITCH_LIMIT)
    assert math.pi / 2 > PITCH_LIMIT
    cam.update(0.01, look(0.0, 1e6))
    assert cam.pitch == pytest.approx(-PITCH_LIMIT)
    assert FreeCamera(pitch=3.0).pitch == PITCH_LIMIT


def test_straight_up_has_no_nan() -> None:
    cam = fixed_camera()
    cam.update(0.01, look(0.0, -1e6))
    cam.update(0.5, held("forward", "right", "up"))
    v = cam.view(ASPECT)
    assert np.isfinite(v.view).all() and np.isfinite(v.view_proj).all()
    np.testing.assert_allclose(v.view[:3, :3] @ v.view[:3, :3].T, np.eye(3), atol=1e-12)


# -- speed ---------------------------------------------------------------------------------


def test_scroll_changes_speed_within_a_range() -> None:
    cam = fixed_camera()
    assert not cam.update(0.0, InputState(scroll=1.0))  # speed is not the view
    assert cam.speed > 4.0
    cam.update(0.0, InputState(scroll=1000.0))
    assert cam.speed == pytest.approx(4.0 * SPEED_RANGE)
    cam.update(0.0, InputState(scroll=-1e4))
    assert cam.speed == pytest.approx(4.0 / SPEED_RANGE)


def test_speed_follows_scene_size() -> None:
    helmet = scene_with_cameras(0, size=1.0)
    big = scene_with_cameras(0, size=50.0)
    assert base_speed(big) == pytest.approx(50.0 * base_speed(helmet), rel=0.05)
    assert FreeCamera(helmet).speed == base_speed(helmet)
    # A quarter of the diagonal per second.
    lo, hi = big.bounds()
    assert base_speed(big) == pytest.approx(np.linalg.norm(hi - lo) / 4.0)
    assert base_speed(SceneData()) > 0.0


# -- views and identity --------------------------------------------------------------------


def test_view_is_cached_until_something_changes() -> None:
    cam = fixed_camera()
    v = cam.view(ASPECT)
    assert cam.view(ASPECT) is v
    assert not cam.update(0.016, InputState())
    assert cam.view(ASPECT) is v
    cam.update(0.0, InputState(scroll=2.0))
    assert cam.view(ASPECT) is v
    other = cam.view(1.0)
    assert other is not v and cam.view(1.0) is other
    cam.update(0.016, held("forward"))
    assert cam.view(1.0) is not other


def test_view_projection_is_reverse_z_perspective() -> None:
    cam = fixed_camera(near=0.1)
    v = cam.view(ASPECT)
    np.testing.assert_allclose(v.proj, perspective(cam.yfov, ASPECT, 0.1))
    assert v.far is None and v.near == 0.1 and not v.orthographic


@pytest.mark.parametrize(("eye", "target"), [
    ([1.0, 2.0, 3.0], [0.0, 0.0, 0.0]),
    ([-4.0, 0.5, -2.0], [3.0, 1.0, 5.0]),
    ([0.0, 1.0, 0.0], [5.0, -3.0, 0.1]),
    ([2.0, 0.0, 0.0], [2.0, 0.0, -1.0]),
])
def test_from_view_round_trips(eye: list[float], target: list[float]) -> None:
    view = View(look_at(np.array(eye), np.array(target)), perspective(0.6, ASPECT, 0.05),
                0.05, None, 0.6)
    cam = FreeCamera()
    cam.from_view(view)
    np.testing.assert_allclose(cam.view_matrix(), view.view, atol=1e-9)
    assert cam.view(ASPECT) is view  # the very first frame is the given View
    assert cam.yfov == 0.6 and cam.near == 0.05


def test_from_view_straight_down_keeps_heading() -> None:
    # look_at picks +Z as "up" when looking along Y: the heading lives in the right axis.
    view = View(look_at(np.array([0.0, 5.0, 0.0]), np.zeros(3)), perspective(0.8, 1.0, 0.1),
                0.1, None, 0.8)
    cam = FreeCamera()
    cam.from_view(view)
    assert np.isfinite([cam.yaw, cam.pitch]).all()
    assert cam.pitch == pytest.approx(-PITCH_LIMIT)
    np.testing.assert_allclose(cam.right, view.view[0, :3], atol=1e-12)
    cam.update(0.1, held("forward"))
    assert np.isfinite(cam.view(1.0).view).all()


def test_for_scene_starts_like_the_headless_renderer() -> None:
    scene = default_scene()
    cam = FreeCamera.for_scene(scene, ASPECT)
    expected = scene_view(scene.cameras[0], ASPECT)
    v = cam.view(ASPECT)
    np.testing.assert_allclose(v.view, expected.view, atol=1e-12)
    np.testing.assert_allclose(v.proj, expected.proj, atol=1e-12)
    np.testing.assert_allclose(cam.view_matrix(), expected.view, atol=1e-9)
    assert cam.camera_index == 0

    no_cameras = scene_with_cameras(0)
    cam = FreeCamera.for_scene(no_cameras, ASPECT)
    np.testing.assert_allclose(cam.view(ASPECT).view, framing_view(no_cameras, ASPECT).view)
    np.testing.assert_allclose(cam.view_matrix(), framing_view(no_cameras, ASPECT).view,
                               atol=1e-9)
    assert cam.camera_index is None
    with pytest.raises(IndexError):
        FreeCamera.for_scene(scene, ASPECT, camera=5)


# -- framing and cameras -------------------------------------------------------------------


def corners(scene: SceneData) -> np.ndarray:
    lo, hi = scene.bounds()
    grid = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T
    return np.hstack([grid, np.ones((8, 1))])


def assert_inside_clip(view: View, points: np.ndarray) -> None:
    clip = points @ view.view_proj.T
    w = clip[:, 3]
    assert (w > 0).all()
    ndc = clip[:, :3] / w[:, None]
    assert (np.abs(ndc[:, :2]) <= 1.0).all(), ndc
    assert ((ndc[:, 2] > 0.0) & (ndc[:, 2] <= 1.0)).all(), ndc  # reverse-Z: near = 1


@pytest.mark.parametrize("aspect", [ASPECT, 0.5, 1.0])
def test_frame_fits_the_bounds(aspect: float) -> None:
    scene = default_scene()
    cam = FreeCamera(scene, position=(100.0, -3.0, 40.0), yaw=2.0, pitch=0.4)
    cam.view(aspect)
    yaw, pitch = cam.yaw, cam.pitch
    assert cam.update(0.016, press("frame"))
    v = cam.view(aspect)
    assert_inside_clip(v, corners(scene))
    assert (cam.yaw, cam.pitch) == (yaw, pitch)  # framed along the current direction
    lo, hi = scene.bounds()
    centre_in_view = v.view @ np.append((lo + hi) / 2.0, 1.0)
    np.testing.assert_allclose(centre_in_view[:2], 0.0, atol=1e-9)


def test_frame_zero_size_bounds() -> None:
    cam = FreeCamera(SceneData())
    assert cam.update(0.016, press("frame"))
    v = cam.view(ASPECT)
    assert np.isfinite(v.view).all() and np.isfinite(v.proj).all() and v.near > 0.0
    assert_inside_clip(v, np.array([[0.0, 0.0, 0.0, 1.0]]))
    assert cam.update(0.016, held("forward"))
    assert np.isfinite(cam.view(ASPECT).view).all()


def test_camera_cycle_visits_every_camera_and_returns() -> None:
    scene = scene_with_cameras(2)
    cam = FreeCamera(scene, position=(0.0, 0.0, 9.0), yaw=0.1)
    free = cam.view_matrix()
    for i in range(2):
        assert cam.update(0.016, press("next_camera"))
        assert cam.camera_index == i
        expected = scene_view(scene.cameras[i], ASPECT)
        v = cam.view(ASPECT)
        np.testing.assert_allclose(v.view, expected.view, atol=1e-12)
        np.testing.assert_allclose(v.proj, expected.proj, atol=1e-12)
    assert cam.update(0.016, press("next_camera"))
    assert cam.camera_index is None
    np.testing.assert_allclose(cam.view_matrix(), free, atol=1e-12)


def test_moving_off_a_camera_makes_it_free() -> None:
    scene = scene_with_cameras(2)
    cam = FreeCamera.for_scene(scene, ASPECT, camera=1)
    assert cam.camera_index == 1
    cam.update(0.1, held("forward"))
    assert cam.camera_index is None
    cam.update(0.0, press("next_camera"))
    assert cam.camera_index == 0


def test_no_cameras_no_change() -> None:
    cam = FreeCamera(scene_with_cameras(0))
    v = cam.view(ASPECT)
    assert not cam.update(0.016, press("next_camera"))
    assert cam.view(ASPECT) is v
    assert not fixed_camera().update(0.016, press("frame"))  # no scene to frame


def test_unknown_inputs_are_refused() -> None:
    with pytest.raises(ValueError, match="jump"):
        InputState(keys=frozenset({"jump"}))
    with pytest.raises(ValueError, match="zoom"):
        InputState(actions=frozenset({"zoom"}))


def test_a_rolled_camera_is_exact_until_moved() -> None:
    roll = np.eye(4)
    roll[:2, :2] = [[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]]
    transform = camera_to_world(np.array([2.0, 1.0, 4.0]), np.zeros(3)) @ roll
    view = scene_view(Camera("rolled", "perspective", transform, yfov=0.7), ASPECT)
    cam = FreeCamera()
    cam.from_view(view, ASPECT)
    assert cam.view(ASPECT) is view
    np.testing.assert_allclose(cam.forward, -view.inv_view[:3, 2], atol=1e-12)
    cam.update(0.01, look(1.0, 0.0))
    assert abs(cam.view(ASPECT).inv_view[1, 0]) < 1e-12  # right axis level again: no roll
