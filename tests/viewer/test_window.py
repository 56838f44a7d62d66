"""The GLFW window on the Xvfb display: several in one process."""

from __future__ import annotations

import pytest

glfw = pytest.importorskip("glfw")


def test_closing_one_window_leaves_the_others_working(xvfb, monkeypatch):
    from himalaya.app.viewer.window import Window

    # any GLFW error (e.g. "the library is not initialized") raises instead of warning
    monkeypatch.setattr(glfw, "ERROR_REPORTING", "raise")
    first, second = Window("first", (64, 48)), Window("second", (80, 60))
    try:
        first.destroy()
        first.destroy()  # closing twice is harmless
        second.poll()
        assert second.framebuffer_size() == (80, 60) and not second.should_close()
        second.set_title("still open")
        third = Window("third", (32, 32))
        assert third.window_size() == (32, 32)
        third.destroy()
        second.poll()
    finally:
        second.destroy()
    with pytest.raises(glfw.GLFWError, match="not initialized"):
        glfw.poll_events()  # the last window terminated GLFW
