"""The GLFW window: a Vulkan surface, its events, and the input the viewer reads.

GLFW runs on the main thread only; events are gathered in callbacks and read once per
frame as an InputFrame, so the camera, the UI and the tests all see plain data.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from himalaya.app.errors import UsageError


class NoDisplayError(UsageError):
    """There is no display to open a window on."""


# logical camera actions held while their key is down
HELD_KEYS = {"W": "forward", "S": "back", "A": "left", "D": "right", "E": "up", "Q": "down",
             "LEFT_SHIFT": "fast", "RIGHT_SHIFT": "fast", "LEFT_CONTROL": "slow",
             "RIGHT_CONTROL": "slow"}
# one-shot actions on key press
PRESSED_KEYS = {"F": "frame", "C": "next_camera", "F1": "toggle_ui", "F12": "screenshot",
                "V": "toggle_vsync", "ESCAPE": "quit"}


# GLFW stays initialised while any Window is open: terminating it would destroy the
# other windows of the process too
_open_windows = 0


def _terminate_unless_used(glfw: Any) -> None:
    if _open_windows == 0:
        glfw.terminate()


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@dataclass
class InputFrame:
    """The input gathered since the previous frame."""

    held: frozenset[str] = frozenset()
    pressed: frozenset[str] = frozenset()
    mouse_delta: tuple[float, float] = (0.0, 0.0)
    look: bool = False  # the right mouse button is held
    scroll: float = 0.0


@dataclass
class _Pending:
    held: set[str] = field(default_factory=set)
    pressed: set[str] = field(default_factory=set)
    dx: float = 0.0
    dy: float = 0.0
    scroll: float = 0.0
    last_cursor: tuple[float, float] | None = None


class Window:
    def __init__(self, title: str, size: tuple[int, int]) -> None:
        if not has_display():
            raise NoDisplayError("no display (DISPLAY and WAYLAND_DISPLAY are not set)")
        import glfw

        self._glfw = glfw
        if not glfw.init():
            raise NoDisplayError("GLFW could not initialise a display connection")
        if not glfw.vulkan_supported():
            _terminate_unless_used(glfw)
            raise NoDisplayError("GLFW found no Vulkan loader able to present to a window")
        glfw.window_hint(glfw.CLIENT_API, glfw.NO_API)
        glfw.window_hint(glfw.RESIZABLE, glfw.TRUE)
        self.handle = glfw.create_window(size[0], size[1], title, None, None)
        if not self.handle:
            _terminate_unless_used(glfw)
            raise NoDisplayError("GLFW could not create a window")
        global _open_windows
        _open_windows += 1
        self._pending = _Pending()
        self._keys = {getattr(glfw, f"KEY_{k}"): v for k, v in HELD_KEYS.items()}
        self._presses = {getattr(glfw, f"KEY_{k}"): v for k, v in PRESSED_KEYS.items()}
        self.resized = False
        self.ui: Any = None  # an ImGuiInput fed from the same callbacks, set by the viewer
        glfw.set_key_callback(self.handle, self._on_key)
        glfw.set_char_callback(self.handle, self._on_char)
        glfw.set_cursor_pos_callback(self.handle, self._on_cursor)
        glfw.set_mouse_button_callback(self.handle, self._on_button)
        glfw.set_scroll_callback(self.handle, self._on_scroll)
        glfw.set_framebuffer_size_callback(self.handle, self._on_resize)

    # -- Vulkan --------------------------------------------------------------------------

    def instance_extensions(self) -> list[str]:
        return list(self._glfw.get_required_instance_extensions())

    def create_surface(self, instance: Any) -> Any:
        from himalaya.rhi import vk

        out = vk.ffi.new("VkSurfaceKHR*")
        result = self._glfw.create_window_surface(instance, self.handle, None, out)
        if result != 0:
            raise RuntimeError(f"glfwCreateWindowSurface failed with VkResult {result}")
        return out[0]

    @staticmethod
    def destroy_surface(instance: Any, surface: Any) -> None:
        from himalaya.rhi import vk

        vk.instance_proc(instance, "vkDestroySurfaceKHR")(instance, surface, vk.ffi.NULL)

    # -- state ----------------------------------------------------------------------------

    def framebuffer_size(self) -> tuple[int, int]:
        w, h = self._glfw.get_framebuffer_size(self.handle)
        return int(w), int(h)

    def window_size(self) -> tuple[int, int]:
        w, h = self._glfw.get_window_size(self.handle)
        return int(w), int(h)

    @property
    def minimized(self) -> bool:
        w, h = self.framebuffer_size()
        return w == 0 or h == 0 or bool(self._glfw.get_window_attrib(self.handle,
                                                                     self._glfw.ICONIFIED))

    def should_close(self) -> bool:
        return bool(self._glfw.window_should_close(self.handle))

    def request_close(self) -> None:
        self._glfw.set_window_should_close(self.handle, True)

    def set_title(self, title: str) -> None:
        self._glfw.set_window_title(self.handle, title)

    def set_size(self, size: tuple[int, int]) -> None:
        self._glfw.set_window_size(self.handle, *size)

    def iconify(self) -> None:
        self._glfw.iconify_window(self.handle)

    def restore(self) -> None:
        self._glfw.restore_window(self.handle)

    def poll(self, wait: float = 0.0) -> None:
        if wait > 0:
            self._glfw.wait_events_timeout(wait)
        else:
            self._glfw.poll_events()

    def input(self, *, ui_wants_mouse: bool = False,
              ui_wants_keyboard: bool = False) -> InputFrame:
        """The input since the last call; what the UI is using is not the camera's."""
        p = self._pending
        look = (not ui_wants_mouse and self._glfw.get_mouse_button(
            self.handle, self._glfw.MOUSE_BUTTON_RIGHT) == self._glfw.PRESS)
        frame = InputFrame(
            held=frozenset() if ui_wants_keyboard else frozenset(p.held),
            pressed=frozenset() if ui_wants_keyboard else frozenset(p.pressed),
            mouse_delta=(p.dx, p.dy) if look else (0.0, 0.0),
            look=look,
            scroll=0.0 if ui_wants_mouse else p.scroll,
        )
        p.pressed.clear()
        p.dx = p.dy = p.scroll = 0.0
        return frame

    def destroy(self) -> None:
        global _open_windows
        if self.handle is not None:
            self._glfw.destroy_window(self.handle)
            self.handle = None
            _open_windows -= 1
            _terminate_unless_used(self._glfw)

    # -- callbacks ------------------------------------------------------------------------

    def _on_key(self, _w: Any, key: int, _scancode: int, action: int, mods: int) -> None:
        glfw = self._glfw
        if self.ui is not None:
            self.ui.key(key, action, mods)
        held = self._keys.get(key)
        if held is not None:
            if action == glfw.PRESS:
                self._pending.held.add(held)
            elif action == glfw.RELEASE:
                self._pending.held.discard(held)
        if action == glfw.PRESS and key in self._presses:
            self._pending.pressed.add(self._presses[key])

    def _on_char(self, _w: Any, char: int) -> None:
        if self.ui is not None:
            self.ui.char(char)

    def _on_cursor(self, _w: Any, x: float, y: float) -> None:
        p = self._pending
        if p.last_cursor is not None:
            p.dx += x - p.last_cursor[0]
            p.dy += y - p.last_cursor[1]
        p.last_cursor = (x, y)
        if self.ui is not None:
            self.ui.cursor(x, y)

    def _on_button(self, _w: Any, button: int, action: int, _mods: int) -> None:
        if self.ui is not None:
            self.ui.button(button, action == self._glfw.PRESS)

    def _on_scroll(self, _w: Any, dx: float, dy: float) -> None:
        self._pending.scroll += dy
        if self.ui is not None:
            self.ui.scroll(dx, dy)

    def _on_resize(self, _w: Any, _width: int, _height: int) -> None:
        self.resized = True
