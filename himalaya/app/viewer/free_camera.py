"""A free-flying camera for the viewer: WASD/EQ to move, right mouse to look, scroll for speed.

Independent of GLFW: the window turns its events into an `InputState` snapshot once per
frame and calls `FreeCamera.update`. The camera produces `himalaya.scene.camera.View`
objects and hands out the *same* object until something changes, because the executor
restarts temporal history (path-tracing accumulation) whenever the View's identity
changes.

Conventions are camera.py's: world up is +Y, a camera looks down its view-space -Z.
Orientation is yaw (a right-handed turn about world +Y; 0 looks down world -Z, positive
turns left) and pitch (positive looks up). There is no roll: a free camera that rolls
is disorienting. A glTF camera with roll is still shown exactly on its first frame (its
View is kept as it is) and loses the roll only once the user moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from himalaya.scene.camera import View, framing_view, perspective, scene_view
from himalaya.scene.scene_data import SceneData

MOVE_KEYS: Final = frozenset({"forward", "back", "left", "right", "up", "down"})
MODIFIER_KEYS: Final = frozenset({"fast", "slow"})
ACTIONS: Final = frozenset({"frame", "next_camera"})

# Just short of straight up/down: at exactly ±90° yaw and the view's "right" axis would
# be undefined by the forward vector alone.
PITCH_LIMIT: Final = math.pi / 2 - 0.01
DEFAULT_YFOV: Final = math.radians(45.0)
DEFAULT_SENSITIVITY: Final = 0.003  # rad per pixel of mouse travel
FAST_FACTOR: Final = 4.0
SLOW_FACTOR: Final = 0.25
SCROLL_FACTOR: Final = 1.2  # speed multiplier per scroll notch
# Scroll may take the speed this far below/above the scene's base speed.
SPEED_RANGE: Final = 100.0
MIN_BASE_SPEED: Final = 0.05  # m/s, for scenes of (almost) no size
# A frame this long (a stall, a breakpoint) is not turned into a leap across the scene.
MAX_DT: Final = 0.25


@dataclass(frozen=True)
class InputState:
    """One frame of input, as logical actions (the window maps physical keys onto them).

    ``keys``: held keys among "forward", "back", "left", "right", "up", "down" (W S A D E Q)
    and the modifiers "fast" (shift) and "slow" (ctrl). ``mouse_delta``: pixels the mouse
    moved this frame, used only while ``look`` (the right button) is held. ``scroll``:
    wheel notches (positive: faster). ``actions``: one-shot presses this frame, "frame"
    (F) and "next_camera" (C).
    """

    keys: frozenset[str] = field(default_factory=frozenset)
    mouse_delta: tuple[float, float] = (0.0, 0.0)
    look: bool = False
    scroll: float = 0.0
    actions: frozenset[str] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        # A misspelt action would otherwise be ignored silently.
        unknown = (set(self.keys) - MOVE_KEYS - MODIFIER_KEYS) | (set(self.actions) - ACTIONS)
        if unknown:
            raise ValueError(f"unknown camera inputs: {sorted(unknown)}")


@dataclass(frozen=True)
class _Pose:
    position: tuple[float, float, float]
    yaw: float
    pitch: float
    yfov: float
    near: float
    far: float | None


def base_speed(scene: SceneData | None) -> float:
    """Metres per second that cross a quarter of the scene's diagonal each second."""
    if scene is None:
        return 1.0
    lo, hi = scene.bounds()
    return max(float(np.linalg.norm(hi - lo)) / 4.0, MIN_BASE_SPEED)


def direction(yaw: float, pitch: float) -> np.ndarray:
    """The unit forward vector (world space) of a camera with this yaw and pitch."""
    cp = math.cos(pitch)
    return np.array([-math.sin(yaw) * cp, math.sin(pitch), -math.cos(yaw) * cp])


def yaw_pitch_of(rotation: np.ndarray) -> tuple[float, float]:
    """Yaw and pitch of a world-to-view rotation (rows: right, up, back), roll dropped."""
    right, back = rotation[0], rotation[2]
    right = right / max(float(np.linalg.norm(right)), 1e-300)
    forward = -back / max(float(np.linalg.norm(back)), 1e-300)
    pitch = math.asin(float(np.clip(forward[1], -1.0, 1.0)))
    # Looking (almost) straight up or down the forward vector says nothing about the
    # heading; the right axis is horizontal for a roll-free camera and still does.
    if math.hypot(forward[0], forward[2]) > 1e-6:
        yaw = math.atan2(-forward[0], -forward[2])
    else:
        yaw = math.atan2(-right[2], right[0])
    return yaw, pitch


class FreeCamera:
    """Position, yaw, pitch, vertical fov, near plane and speed of a flying camera."""

    def __init__(
        self,
        scene: SceneData | None = None,
        *,
        position: tuple[float, float, float] = (0.0, 0.0, 0.0),
        yaw: float = 0.0,
        pitch: float = 0.0,
        yfov: float = DEFAULT_YFOV,
        near: float = 0.05,
        far: float | None = None,
        speed: float | None = None,
        sensitivity: float = DEFAULT_SENSITIVITY,
    ) -> None:
        self.scene = scene
        self.position = np.asarray(position, dtype=float).copy()
        self.yaw = float(yaw)
        self.pitch = _clamp(float(pitch), -PITCH_LIMIT, PITCH_LIMIT)
        self.yfov = float(yfov)
        self.near = float(near)
        self.far = far
        self.base_speed = float(speed) if speed is not None else base_speed(scene)
        self.speed = self.base_speed
        self.sensitivity = sensitivity
        # The glTF camera shown now (None: flying freely) and the free pose to return to
        # once "next_camera" has cycled through all of them.
        self.camera_index: int | None = None
        self._free_pose: _Pose | None = None
        self._view: View | None = None
        self._view_aspect = 0.0  # the viewport aspect self._view answers for
        self._aspect = 16.0 / 9.0  # the last aspect asked for: framing and cycling need one

    # -- construction ------------------------------------------------------------------------

    @classmethod
    def for_scene(cls, scene: SceneData, aspect: float, camera: int | None = None) -> FreeCamera:
        """Start where the headless renderer does: glTF camera ``camera``, else the scene's
        first camera, else the view that frames its bounds."""
        cam = cls(scene)
        cam.from_view(framing_view(scene, aspect), aspect)
        index = camera if camera is not None else (0 if scene.cameras else None)
        if index is None:
            return cam
        if not 0 <= index < len(scene.cameras):
            raise IndexError(f"camera {index} does not exist (the scene has {len(scene.cameras)})")
        # Cycling past the last glTF camera comes back to the framing view.
        cam._free_pose = cam._pose()
        cam.from_view(scene_view(scene.cameras[index], aspect), aspect)
        cam.camera_index = index
        return cam

    def from_view(self, view: View, aspect: float | None = None) -> None:
        """Take the pose and projection of ``view``. Until the camera moves, `view(aspect)`
        returns this very View, so the first frame is the headless render's. ``aspect``: the
        viewport aspect ``view`` was made for (default: its projection's); give it for a
        glTF camera with an aspect of its own, or an orthographic one."""
        self.position = np.array(view.position, dtype=float)
        self.yaw, pitch = yaw_pitch_of(view.view[:3, :3])
        self.pitch = _clamp(pitch, -PITCH_LIMIT, PITCH_LIMIT)
        if not view.orthographic and view.yfov > 0.0:
            self.yfov = float(view.yfov)
        self.near = float(view.near)
        self.far = None if view.orthographic else view.far
        self._view = view
        self._view_aspect = aspect or _aspect_of(view) or self._aspect
        self._aspect = self._view_aspect

    # -- per frame ---------------------------------------------------------------------------

    def update(self, dt: float, inp: InputState) -> bool:
        """Apply one frame of input; True when the view changed (the caller resets
        accumulation only then)."""
        changed = False
        if "next_camera" in inp.actions:
            changed |= self.next_camera()
        if "frame" in inp.actions:
            changed |= self.frame()
        if inp.scroll:
            # Speed is not the view: a scroll alone does not restart accumulation.
            lo, hi = self.base_speed / SPEED_RANGE, self.base_speed * SPEED_RANGE
            self.speed = _clamp(self.speed * SCROLL_FACTOR ** inp.scroll, lo, hi)
        moved = self._look(inp) | self._move(dt, inp)
        if moved:
            # Flying off a glTF camera makes the camera free from where it is now.
            self.camera_index = None
            self._free_pose = None
            self._invalidate()
        return changed or moved

    def view(self, aspect: float) -> View:
        """The current View; the same object while neither the camera nor ``aspect`` changed."""
        self._aspect = aspect
        if self._view is not None and math.isclose(self._view_aspect, aspect, rel_tol=1e-12):
            return self._view
        self._view = View(self.view_matrix(), perspective(self.yfov, aspect, self.near, self.far),
                          self.near, self.far, self.yfov)
        self._view_aspect = aspect
        return self._view

    def view_matrix(self) -> np.ndarray:
        """World-to-view matrix of the current pose: Rx(-pitch) Ry(-yaw) T(-position)."""
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        right = np.array([cy, 0.0, -sy])
        forward = direction(self.yaw, self.pitch)
        up = np.array([sy * sp, cp, cy * sp])  # cross(right, forward), written out
        v = np.eye(4)
        v[0, :3], v[1, :3], v[2, :3] = right, up, -forward
        v[:3, 3] = -v[:3, :3] @ self.position
        return v

    @property
    def forward(self) -> np.ndarray:
        return direction(self.yaw, self.pitch)

    @property
    def right(self) -> np.ndarray:
        return np.array([math.cos(self.yaw), 0.0, -math.sin(self.yaw)])

    # -- one-shot actions --------------------------------------------------------------------

    def frame(self) -> bool:
        """Fit the scene's bounds in the fov, looking at their centre along the current view
        direction (distance and near plane as `framing_view` chooses them)."""
        if self.scene is None:
            return False
        lo, hi = self.scene.bounds()
        centre = (lo + hi) / 2.0
        # framing_view's geometry, only its fixed direction replaced by ours.
        fit = framing_view(self.scene, self._aspect, self.yfov)
        distance = float(np.linalg.norm(fit.position - centre))
        self.position = centre - self.forward * distance
        self.near = fit.near
        self.far = None
        self.camera_index = None
        self._free_pose = None
        self._invalidate()
        return True

    def next_camera(self) -> bool:
        """Show the scene's next glTF camera; after the last, fly freely again from where the
        cycle started."""
        cameras = self.scene.cameras if self.scene is not None else []
        if not cameras:
            return False
        if self.camera_index is None:
            self._free_pose = self._pose()
            self.camera_index = 0
        else:
            self.camera_index += 1
        if self.camera_index < len(cameras):
            self.from_view(scene_view(cameras[self.camera_index], self._aspect), self._aspect)
            return True
        self.camera_index = None
        if self._free_pose is not None:
            self._set_pose(self._free_pose)
        self._free_pose = None
        return True

    # -- internals ---------------------------------------------------------------------------

    def _look(self, inp: InputState) -> bool:
        dx, dy = inp.mouse_delta
        if not inp.look or (dx == 0.0 and dy == 0.0):
            return False
        # Per pixel, not per second: the same hand movement turns the same angle at any
        # frame rate. Mouse right turns right (yaw down); mouse down (GLFW +y) looks down.
        self.yaw = math.remainder(self.yaw - dx * self.sensitivity, 2.0 * math.pi)
        self.pitch = _clamp(self.pitch - dy * self.sensitivity, -PITCH_LIMIT, PITCH_LIMIT)
        return True

    def _move(self, dt: float, inp: InputState) -> bool:
        keys = inp.keys
        axes = (
            (self.forward, _axis(keys, "forward", "back")),
            (self.right, _axis(keys, "right", "left")),
            (np.array([0.0, 1.0, 0.0]), _axis(keys, "up", "down")),
        )
        step = sum((a * s for a, s in axes if s), np.zeros(3))
        length = float(np.linalg.norm(step))
        dt = min(max(dt, 0.0), MAX_DT)
        if length == 0.0 or dt == 0.0:
            return False
        factor = (FAST_FACTOR if "fast" in keys else 1.0) * (SLOW_FACTOR if "slow" in keys else 1.0)
        # Normalised, so a diagonal is no faster than a straight line; linear in dt, so the
        # distance covered does not depend on the frame rate.
        self.position = self.position + step / length * (self.speed * factor * dt)
        return True

    def _pose(self) -> _Pose:
        x, y, z = (float(c) for c in self.position)
        return _Pose((x, y, z), self.yaw, self.pitch, self.yfov, self.near, self.far)

    def _set_pose(self, pose: _Pose) -> None:
        self.position = np.array(pose.position)
        self.yaw, self.pitch = pose.yaw, pose.pitch
        self.yfov, self.near, self.far = pose.yfov, pose.near, pose.far
        self._invalidate()

    def _invalidate(self) -> None:
        self._view = None


def _axis(keys: frozenset[str], positive: str, negative: str) -> float:
    return float(positive in keys) - float(negative in keys)


def _aspect_of(view: View) -> float | None:
    """The aspect a perspective View was built for (p00 = f / aspect, p11 = -f)."""
    if view.orthographic or view.proj[0, 0] == 0.0:
        return None
    return float(-view.proj[1, 1] / view.proj[0, 0])


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)
