"""The interactive viewer: a window, its swapchain, a free camera, ImGui panels and live
reload around one Renderer. ``Viewer.step`` is one frame, so scripts and tests drive it
frame by frame; ``run`` loops until the window closes or the frame budget is spent."""

from __future__ import annotations

import contextlib
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from himalaya.app.viewer.free_camera import ACTIONS, MODIFIER_KEYS, MOVE_KEYS, InputState
from himalaya.app.viewer.session import FAILURES, Message
from himalaya.app.viewer.window import InputFrame, Window

log = logging.getLogger("himalaya.viewer")


@dataclass
class ViewerOptions:
    scene: Any = None  # a glTF path, a SceneData, or None for the built-in scene
    pipeline: str | Path = ""
    env: Any = "sky"
    size: tuple[int, int] = (1280, 720)
    camera: int | None = None
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    vsync: bool = True
    validation: bool = False
    env_size: int = 256
    bake: str | Path = "auto"  # the scene's bake: auto (by content hash), none or a folder
    watch: bool = True  # live reload of pipeline files and shaders
    shader_root: str | Path | None = None  # default: the repository's shaders/


class Viewer:
    def __init__(self, options: ViewerOptions) -> None:
        from imgui_bundle import imgui

        from himalaya.app.headless import validation_requested
        from himalaya.app.renderer import DEFAULT_PIPELINE, Renderer
        from himalaya.app.viewer.file_watch import FileWatch
        from himalaya.app.viewer.free_camera import FreeCamera
        from himalaya.app.viewer.imgui_input import ImGuiInput
        from himalaya.app.viewer.panels import Panels, ViewerStatus
        from himalaya.app.viewer.pt_monitor import PathTracingMonitor
        from himalaya.app.viewer.session import PIPELINES_ROOT, Composer, ViewerSession
        from himalaya.passes.ui.imgui_backend import configure_io
        from himalaya.rhi.context import Context
        from himalaya.rhi.swapchain import Swapchain

        self._stack = contextlib.ExitStack()
        self.options = options
        self.ui_visible = True
        self.frames = 0  # frames presented
        self.screenshot_path: Path | None = None  # where F12 writes (None: out/shot-*.png)
        self._shot_pending = False
        self.status = ViewerStatus(vsync=options.vsync)
        try:
            self.window = Window("Himalaya", options.size)
            self._stack.callback(self.window.destroy)
            self.ctx = Context.create(
                validation=options.validation or validation_requested(),
                instance_extensions=self.window.instance_extensions(),
                device_extensions=("VK_KHR_swapchain",), shader_root=options.shader_root)
            self._stack.callback(self.ctx.destroy)
            self.surface = self.window.create_surface(self.ctx.instance)
            self._stack.callback(lambda: Window.destroy_surface(self.ctx.instance, self.surface))
            self.swapchain = Swapchain(self.ctx, self.surface, self.window.framebuffer_size(),
                                       vsync=options.vsync)
            self._stack.callback(self.swapchain.destroy)
            self.imgui_context = imgui.create_context()
            io = imgui.get_io()
            io.set_ini_filename(None)  # no imgui.ini written into the user's folder
            configure_io(io)
            self._stack.callback(self._shutdown_imgui)
            self.ui_input = ImGuiInput(self.window._glfw)
            self.window.ui = self.ui_input
            self.composer = Composer(target_format=self.swapchain.format)
            self.renderer = Renderer(
                options.scene, options.pipeline or DEFAULT_PIPELINE,
                size=self.swapchain.extent, env=options.env, camera=options.camera,
                overrides=options.overrides, ctx=self.ctx, env_size=options.env_size,
                present=True, compose=self.composer, bake=options.bake)
            self._stack.callback(self.renderer.close)
            self.session = ViewerSession(self.renderer, self.composer)
            self._stack.callback(self._cancel_bake)
            self.monitor = PathTracingMonitor(self.renderer)
            self._stack.callback(self.monitor.close)
            self.panels = Panels(self.session, self.monitor)
            w, h = self.swapchain.extent
            self.camera = FreeCamera.for_scene(self.renderer.scene, w / h, options.camera)
            self.renderer.executor.set_view(self.camera.view(w / h))
            self.watch = None
            if options.watch:
                pipeline_dir = Path(self.renderer.pipeline_file).resolve().parent
                self.watch = FileWatch([PIPELINES_ROOT, pipeline_dir, self.ctx.shaders.root])
                self._stack.callback(self.watch.close)
        except BaseException:
            self._stack.close()
            raise
        self._last = time.perf_counter()
        self._fps_window: list[float] = []

    # -- the loop ---------------------------------------------------------------------------

    def run(self, frames: int | None = None, screenshot: str | Path | None = None) -> Path | None:
        """Render until the window closes, or until ``frames`` frames were presented; with
        both ``frames`` and ``screenshot`` the last one is written there (what the window
        shows, overlay included) and its path returned. With ``screenshot`` alone, F12
        writes there. Steps that present nothing (minimised) do not count."""
        if frames is None and screenshot is not None:
            self.screenshot_path = Path(screenshot)
        while not self.window.should_close():
            last = frames is not None and self.frames == frames - 1
            if not self.step(capture=last and screenshot is not None):
                break
            if frames is not None and self.frames >= frames:
                break
        if frames is not None and screenshot is not None and self.frames >= frames:
            return self.save_screenshot(screenshot)
        return None

    def step(self, *, capture: bool = False, inputs: InputFrame | None = None) -> bool:
        """One frame: events, camera, live reload, UI, render, present. False once the
        window is closing. While minimised, waits for events and renders nothing."""
        self.window.poll()
        if self.window.should_close():
            return False
        if self.window.minimized:
            self.window.poll(wait=0.05)
            return True
        resize = self.window.resized or self.swapchain.needs_recreate
        if resize and not self._recreate_swapchain():
            return True
        from imgui_bundle import imgui

        now = time.perf_counter()
        dt, self._last = now - self._last, now
        io = imgui.get_io()
        frame_input = inputs if inputs is not None else self.window.input(
            ui_wants_mouse=io.want_capture_mouse, ui_wants_keyboard=io.want_capture_keyboard)
        self._handle_actions(frame_input)
        # a screenshot waits for a frame that is presented (not an out-of-date one)
        self._shot_pending |= "screenshot" in frame_input.pressed
        self._update_camera(dt, frame_input)
        if self.watch is not None:
            changed = self.watch.take()
            if changed:
                self.session.apply_file_changes(changed)
        self.session.poll_bake()  # a background bake that ended: its result goes on screen
        self._draw_ui(now)
        user_shot = self._shot_pending and not capture
        if self._render(capture or user_shot, now) and user_shot:
            self._shot_pending = False
            self._save_user_screenshot()
        return True

    def _cancel_bake(self) -> None:
        """A bake still running when the viewer closes stops, leaving its checkpoint."""
        bake = self.session.bake
        if bake is not None and bake.state() == "running":
            bake.cancel()
            bake.wait(30.0)

    def _save_user_screenshot(self) -> None:
        path = self.screenshot_path or Path("out") / time.strftime("shot-%Y%m%d-%H%M%S.png")
        try:
            written = self.save_screenshot(path)
        except (OSError, RuntimeError) as exc:
            self.session.errors["screenshot"] = Message(f"screenshot {path}: {exc}")
            return
        self.session.notices.append(Message(f"screenshot: {written}"))
        log.info("screenshot written to %s", written)

    def save_screenshot(self, path: str | Path) -> Path:
        from himalaya.app.image_io import write_image

        image = self.renderer.executor.captured()
        if image is None:
            raise RuntimeError("no frame was captured for the screenshot")
        return write_image(path, np.ascontiguousarray(image)).resolve()

    def close(self) -> None:
        self._stack.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- steps ------------------------------------------------------------------------------

    def _recreate_swapchain(self) -> bool:
        self.window.resized = False
        size = self.window.framebuffer_size()
        if not self.swapchain.recreate(size, self.status.vsync):
            self.swapchain.needs_recreate = True  # again once the surface has an area
            return False
        extent = self.swapchain.extent
        self.renderer.executor.forget_imports()
        if extent != self.renderer.size:
            try:
                self.renderer.resize(extent, reframe=False)
            except FAILURES as exc:
                # the graph stays at its old size; the overlay scales it into the window
                self.session.errors["resize"] = Message(f"resize to {extent}: {exc}")
                return True
            self.session.errors.pop("resize", None)
        self.renderer.executor.set_view(self.camera.view(extent[0] / extent[1]))
        return True

    def _handle_actions(self, frame_input: InputFrame) -> None:
        pressed = frame_input.pressed
        if "quit" in pressed:
            self.window.request_close()
        if "toggle_ui" in pressed:
            self.ui_visible = not self.ui_visible
        if "toggle_vsync" in pressed or "toggle_vsync" in self.status.actions:
            self.status.actions.discard("toggle_vsync")
            self.status.vsync = not self.status.vsync
            self.swapchain.needs_recreate = True

    def _update_camera(self, dt: float, frame_input: InputFrame) -> None:
        cam_input = InputState(
            keys=frame_input.held & (MOVE_KEYS | MODIFIER_KEYS),
            mouse_delta=frame_input.mouse_delta, look=frame_input.look,
            scroll=frame_input.scroll, actions=frame_input.pressed & ACTIONS)
        w, h = self.swapchain.extent
        self.camera.update(dt, cam_input)
        # the same View object while nothing moved: the executor keeps accumulating
        self.renderer.executor.set_view(self.camera.view(w / h))
        index = self.camera.camera_index
        self.status.camera = "free" if index is None else f"glTF camera {index}"

    def _draw_ui(self, now: float) -> None:
        from imgui_bundle import imgui

        self.ui_input.new_frame(self.window.window_size(), self.window.framebuffer_size(), now)
        imgui.new_frame()
        if self.ui_visible:
            self.status.size = self.swapchain.extent
            self.panels.draw(self.status)
        imgui.render()

    def _render(self, capture: bool, frame_start: float) -> bool:
        """Render and present one frame; False when nothing could be (out of date)."""
        ex = self.renderer.executor
        slot = ex.wait_for_next_slot()
        acquired = self.swapchain.acquire(slot, capture=capture)
        if acquired is None:
            return False  # out of date: recreated next step
        # a path-traced accumulation's frames are its job's iterations
        self.monitor.render_frame(acquired.target)
        host_ms = (time.perf_counter() - frame_start) * 1e3
        self.swapchain.present(acquired)
        self.frames += 1
        t0 = time.perf_counter()
        self.monitor.update()
        self.status.monitor_ms = (time.perf_counter() - t0) * 1e3
        self.session.timings.add(ex.timings_ms(), host_ms)
        self.status.host_ms = host_ms
        self._fps_window = [t for t in self._fps_window if frame_start - t < 1.0]
        self._fps_window.append(frame_start)
        self.status.fps = len(self._fps_window)
        return True

    def _shutdown_imgui(self) -> None:
        from imgui_bundle import imgui

        from himalaya.passes.ui.imgui_backend import shutdown

        self.ctx.wait_idle()
        shutdown(self.ctx)
        imgui.destroy_context(self.imgui_context)
