"""GLFW events into Dear ImGui's input queue (the platform half of an ImGui backend; the
renderer half is the imgui_overlay pass)."""

from __future__ import annotations

from typing import Any

from imgui_bundle import imgui

_NAMED = {
    "TAB": "tab", "LEFT": "left_arrow", "RIGHT": "right_arrow", "UP": "up_arrow",
    "DOWN": "down_arrow", "PAGE_UP": "page_up", "PAGE_DOWN": "page_down", "HOME": "home",
    "END": "end", "INSERT": "insert", "DELETE": "delete", "BACKSPACE": "backspace",
    "SPACE": "space", "ENTER": "enter", "ESCAPE": "escape", "KP_ENTER": "keypad_enter",
    "LEFT_SHIFT": "left_shift", "RIGHT_SHIFT": "right_shift", "LEFT_CONTROL": "left_ctrl",
    "RIGHT_CONTROL": "right_ctrl", "LEFT_ALT": "left_alt", "RIGHT_ALT": "right_alt",
    "LEFT_SUPER": "left_super", "RIGHT_SUPER": "right_super", "MINUS": "minus",
    "PERIOD": "period", "COMMA": "comma", "SLASH": "slash", "SEMICOLON": "semicolon",
    "EQUAL": "equal", "APOSTROPHE": "apostrophe",
}


def _key_map(glfw: Any) -> dict[int, Any]:
    keys = {getattr(glfw, f"KEY_{g}"): getattr(imgui.Key, i) for g, i in _NAMED.items()}
    for c in "ABCDEFGHIJKLMNOPQRSTUVWXYZ":
        keys[getattr(glfw, f"KEY_{c}")] = getattr(imgui.Key, c.lower())
    for d in range(10):
        keys[getattr(glfw, f"KEY_{d}")] = getattr(imgui.Key, f"_{d}")
    for f in range(1, 13):
        keys[getattr(glfw, f"KEY_F{f}")] = getattr(imgui.Key, f"f{f}")
    return keys


class ImGuiInput:
    def __init__(self, glfw: Any) -> None:
        self._glfw = glfw
        self._keys = _key_map(glfw)
        self._time: float | None = None

    @property
    def io(self) -> Any:
        return imgui.get_io()

    def key(self, key: int, action: int, mods: int) -> None:
        glfw = self._glfw
        if action not in (glfw.PRESS, glfw.RELEASE):
            return
        io = self.io
        io.add_key_event(imgui.Key.mod_ctrl, bool(mods & glfw.MOD_CONTROL))
        io.add_key_event(imgui.Key.mod_shift, bool(mods & glfw.MOD_SHIFT))
        io.add_key_event(imgui.Key.mod_alt, bool(mods & glfw.MOD_ALT))
        io.add_key_event(imgui.Key.mod_super, bool(mods & glfw.MOD_SUPER))
        mapped = self._keys.get(key)
        if mapped is not None:
            io.add_key_event(mapped, action == glfw.PRESS)

    def char(self, char: int) -> None:
        self.io.add_input_character(char)

    def cursor(self, x: float, y: float) -> None:
        self.io.add_mouse_pos_event(x, y)

    def button(self, button: int, down: bool) -> None:
        if 0 <= button < 5:
            self.io.add_mouse_button_event(button, down)

    def scroll(self, dx: float, dy: float) -> None:
        self.io.add_mouse_wheel_event(dx, dy)

    def new_frame(self, window_size: tuple[int, int], framebuffer_size: tuple[int, int],
                  now: float) -> None:
        io = self.io
        io.display_size = imgui.ImVec2(*window_size)
        if window_size[0] > 0 and window_size[1] > 0:
            io.display_framebuffer_scale = imgui.ImVec2(framebuffer_size[0] / window_size[0],
                                                        framebuffer_size[1] / window_size[1])
        io.delta_time = max(1e-4, now - self._time) if self._time is not None else 1 / 60
        self._time = now
