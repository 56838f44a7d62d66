"""The viewer's ImGui panels. Each panel draws from the session and acts through it;
none knows a pass type (parameters are drawn from each pass's own Params model).

Actions that can recompile (switching the pipeline, a parameter, the picked image) are
queued while drawing and run once the main window is done, so that every widget of a
frame describes one plan.

Test hook: with ``record_items`` set, ``item_rects`` holds the screen rectangles of the
tabs, buttons and selectables drawn last frame (keys like "tab/Params",
"pipeline/reference_pt.yaml", "params/tonemap/save to YAML"), so tests can click them
through ImGui's own input queue, and ``item_texts`` the text of some of them (the path
tracer's progress: "pt/progress", "pt/rate").
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from imgui_bundle import imgui

from himalaya.app.viewer.compose import PICK_PASS, displayable_images
from himalaya.app.viewer.param_widgets import draw_params
from himalaya.app.viewer.pt_monitor import PathTracingMonitor
from himalaya.app.viewer.session import (
    PIPELINES_ROOT,
    Message,
    ViewerSession,
    pipeline_files,
)

log = logging.getLogger("himalaya.viewer")
RED = imgui.ImVec4(1.0, 0.35, 0.3, 1.0)
DIM = imgui.ImVec4(0.65, 0.65, 0.65, 1.0)
GREEN = imgui.ImVec4(0.5, 0.9, 0.5, 1.0)
PT_AUTO_CHOICES = (0, 16, 64, 256, 1024)
OUTPUT = "(pipeline output)"
NOTICE_SECONDS = 5.0
Rect = tuple[float, float, float, float]  # x0, y0, x1, y1 in ImGui's screen coordinates


@dataclass
class ViewerStatus:
    """What the window loop knows and the panels show or change."""

    fps: float = 0.0
    host_ms: float = 0.0
    monitor_ms: float = 0.0  # the path-tracing monitor's work after the frame
    vsync: bool = True
    size: tuple[int, int] = (0, 0)
    camera: str = "free"
    actions: set[str] = field(default_factory=set)  # requests for the loop: "toggle_vsync"


class Panels:
    TABS = ("Pipeline", "Params", "Timings", "Graph", "Scene", "PT")

    def __init__(self, session: ViewerSession, monitor: PathTracingMonitor) -> None:
        self.session = session
        self.monitor = monitor
        self.plot_pass = "total"  # "total", "host" or a pass name
        self.tab: str | None = None  # the tab drawn last (tests check their clicks)
        self.record_items = False
        self.item_rects: dict[str, Rect] = {}
        self.item_texts: dict[str, str] = {}
        self._pending: list[Callable[[], Any]] = []
        self._triangles: tuple[Any, int] | None = None  # (scene, count): counted once

    def draw(self, status: ViewerStatus) -> None:
        if self.record_items:
            self.item_rects.clear()
            self.item_texts.clear()
        state = imgui.internal.ErrorRecoveryState()
        imgui.internal.error_recovery_store_state(state)
        try:
            self._main_window(status)
            for action in self._pending:
                action()
            self._errors()
            self._notice()
            self._denoised_background()
        except Exception as exc:  # a panel bug must not end the session
            self._recover(state, exc)
        finally:
            self._pending.clear()

    def _main_window(self, status: ViewerStatus) -> None:
        io = imgui.get_io()
        imgui.set_next_window_pos(imgui.ImVec2(8, 8), imgui.Cond_.first_use_ever)
        imgui.set_next_window_size(imgui.ImVec2(380, min(900, io.display_size.y - 16)),
                                   imgui.Cond_.first_use_ever)
        expanded, _ = imgui.begin("Himalaya")
        if expanded:
            self._header(status)
            if imgui.begin_tab_bar("tabs"):
                for label in self.TABS:
                    selected, _ = imgui.begin_tab_item(label)
                    self._record(f"tab/{label}")
                    if selected:
                        self.tab = label
                        getattr(self, f"_{label.lower()}")(status)
                        imgui.end_tab_item()
                imgui.end_tab_bar()
        imgui.end()

    # -- panels -----------------------------------------------------------------------------

    def _header(self, status: ViewerStatus) -> None:
        imgui.text(f"{self.session.plan.pipeline}  {status.size[0]}x{status.size[1]}  "
                   f"{status.fps:.0f} fps  host {status.host_ms:.1f} ms")
        imgui.text(f"camera: {status.camera}")
        _dim_wrapped("RMB look, WASD/QE move, wheel speed, F frame, C cameras, V vsync, "
                     "F1 hide panels, F12 screenshot")

    def _pipeline(self, status: ViewerStatus) -> None:
        s = self.session
        current = s.pipeline_file.resolve()
        files = [f.resolve() for f in pipeline_files()]
        if current not in files:  # a file from elsewhere (--pipeline): still show it
            files.insert(0, current)
        for f in files:
            label = _relative(f)
            clicked, _ = imgui.selectable(label, f == current)
            self._record(f"pipeline/{label}")
            if clicked and f != current:
                self._act(s.switch_pipeline, f)
        imgui.separator()
        changed, _ = imgui.checkbox("vsync", status.vsync)
        if changed:
            status.actions.add("toggle_vsync")
        imgui.text_colored(DIM, f"recompiles this session: {s.recompiles}")

    def _params(self, status: ViewerStatus) -> None:
        s = self.session
        for p in s.user_passes():
            opened = imgui.collapsing_header(f"{p.name}  ({p.type})")
            self._record(f"params/{p.name}")
            if not opened:
                continue
            params = s.executor.pass_params(p.name)
            if not type(params).model_fields:
                imgui.text_colored(DIM, "no parameters")
                continue
            changed = _draw_params(p.name, params)
            if changed:
                self._act(s.set_param, p.name, **changed)
            imgui.push_id(p.name)
            if imgui.button("reset to YAML"):
                self._act(s.reset_params, p.name)
            self._record(f"params/{p.name}/reset to YAML")
            imgui.same_line()
            if imgui.button("save to YAML"):
                self._act(s.save_params, p.name)
            self._record(f"params/{p.name}/save to YAML")
            imgui.pop_id()

    def _timings(self, status: ViewerStatus) -> None:
        s = self.session
        gpu = s.executor.timings_ms()
        names = [p.name for p in s.plan.passes]
        if self.plot_pass not in ("total", "host", *names):
            self.plot_pass = "total"  # the plotted pass left the plan
        series = self._series(names)
        if series.size:
            imgui.plot_lines("##timing", series,
                             overlay_text=f"{self.plot_pass}: {series[-1]:.3f} ms "
                                          f"(max {series.max():.3f})",
                             scale_min=0.0, graph_size=imgui.ImVec2(-1, 60))
        else:
            imgui.text_colored(DIM, "no timings yet")
        _dim_wrapped(f"the last {s.timings.host.maxlen} frames; click a row to plot it")
        flags = imgui.TableFlags_.row_bg | imgui.TableFlags_.borders_inner_v
        if imgui.begin_table("timings", 2, flags):
            rows = [("GPU, all passes", "total", sum(gpu.values()) if gpu else None),
                    ("host (CPU), per frame", "host", status.host_ms or None),
                    *((n, n, gpu.get(n)) for n in names)]
            for label, key, ms in rows:
                imgui.table_next_row()
                imgui.table_set_column_index(0)
                clicked, _ = imgui.selectable(label, self.plot_pass == key,
                                              imgui.SelectableFlags_.span_all_columns)
                self._record(f"timings/{key}")
                if clicked:
                    self.plot_pass = key
                imgui.table_set_column_index(1)
                imgui.text("-" if ms is None else f"{ms:8.3f} ms")
            imgui.end_table()

    def _series(self, names: list[str]) -> np.ndarray:
        history = self.session.timings
        if self.plot_pass == "host":
            return np.asarray(history.host, np.float32)
        if self.plot_pass != "total":
            return np.asarray(history.gpu.get(self.plot_pass, ()), np.float32)
        # the sum over the plan's passes, over the frames all of them were timed in
        runs = [history.gpu[n] for n in names if n in history.gpu]
        n = min((len(r) for r in runs), default=0)
        if not n:
            return np.zeros(0, np.float32)
        return np.sum([np.asarray(r, np.float32)[-n:] for r in runs], axis=0)

    def _graph(self, status: ViewerStatus) -> None:
        s = self.session
        plan = s.plan
        imgui.text(f"{len(plan.passes)} passes, {len(plan.culled)} culled, "
                   f"{len(plan.resources)} resources")
        imgui.text(f"{len(plan.barriers)} barriers, {len(plan.segments)} submissions")
        self._picker(plan)
        if imgui.tree_node("passes"):
            for p in plan.passes:
                imgui.text(f"L{p.level}  {p.name}  ({p.type}, {p.kind}, {p.queue} queue)")
            imgui.tree_pop()
        if plan.culled and imgui.tree_node(f"culled ({len(plan.culled)})"):
            for c in plan.culled:
                imgui.text_colored(DIM, f"{c.name} ({c.type}): {c.reason}")
            imgui.tree_pop()
        if imgui.tree_node("resources"):
            for r in plan.resources:
                imgui.text(f"{r.name}: {r.lifetime} {r.type}, {_describe(r)}")
            imgui.tree_pop()

    def _picker(self, plan: Any) -> None:
        s = self.session
        pick = s.composer.pick
        shown = pick.resource if pick is not None else None
        if imgui.begin_combo("show", shown or OUTPUT):
            for name in (None, *displayable_images(plan)):
                clicked, _ = imgui.selectable(name or OUTPUT, name == shown)
                self._record(f"show/{name or OUTPUT}")
                if clicked and name != shown:
                    self._act(s.pick, name)
            imgui.end_combo()
        self._record("show")
        imgui.set_item_tooltip("any image of the plan, in the main view")
        if pick is not None and PICK_PASS in {p.name for p in plan.passes}:
            # the source_* fields describe the picked image: set by the picker, not by hand
            params = s.executor.pass_params(PICK_PASS)
            source = [f for f in type(params).model_fields if f.startswith("source_")]
            changed = _draw_params(PICK_PASS, params, hidden=source)
            if changed:
                self._act(s.set_param, PICK_PASS, **changed)

    def _scene(self, status: ViewerStatus) -> None:
        r = self.session.renderer
        scene = r.scene
        imgui.text(f"source: {scene.source}")
        imgui.push_text_wrap_pos(0.0)
        imgui.text(f"features: {', '.join(sorted(self.session.plan.features)) or 'none'}")
        imgui.pop_text_wrap_pos()
        imgui.text(f"instances {len(scene.instances)}   triangles {self._triangle_count(scene):,}")
        imgui.text(f"meshes {len(scene.meshes)}   materials {len(scene.materials)}   "
                   f"textures {len(scene.textures)}")
        imgui.text(f"lights {len(scene.lights)}   cameras {len(scene.cameras)}")
        mem = r.ctx.memory.stats()
        used = mem.bytes_allocated + mem.dedicated_bytes  # dedicated ones are used whole
        imgui.text(f"GPU memory: {_mib(used)} used of {_mib(mem.bytes_reserved)} reserved")
        imgui.text_colored(DIM, f"{mem.allocation_count} allocations in {mem.block_count} "
                           f"blocks, {mem.dedicated_count} dedicated")
        imgui.text(f"resources alive: {r.ctx.resources.live_count()}")
        self._bake()

    def _bake(self) -> None:
        """The scene's bake: which one the frame uses, and a button that bakes it anew in
        the background (the frame switches to the result when it is done)."""
        s = self.session
        imgui.separator()
        baked = s.renderer.baked
        imgui.text(f"bake: {baked.bake.folder}" if baked is not None else "bake: none")
        bake = s.bake
        if bake is not None and bake.state() == "running":
            _dim_wrapped(bake.last_line() or "starting...")
            if imgui.button("Cancel bake"):
                self._act(bake.cancel)
            self._record("bake/cancel")
            return
        why = s.can_bake()
        if why is not None:
            _dim_wrapped(f"no bake button: {why}")
            return
        if imgui.button("Bake"):
            self._act(s.start_bake)
        self._record("bake/start")
        if bake is not None:
            imgui.same_line()
            imgui.text_colored(DIM, f"last bake: {bake.state()}")

    def _triangle_count(self, scene: Any) -> int:
        if self._triangles is None or self._triangles[0] is not scene:
            count = sum(int(prim.indices.size // 3) for inst in scene.instances
                        for prim in scene.meshes[inst.mesh].primitives)
            self._triangles = (scene, count)
        return self._triangles[1]

    def _pt(self, status: ViewerStatus) -> None:
        m = self.monitor
        if not m.active:
            _dim_wrapped("the running pipeline does not path trace; choose "
                         "reference_pt.yaml under Pipeline")
            return
        self._pt_progress(m)
        color = GREEN if m.rejected == 0 else RED
        counted = f" (counted at {m.rejected_at} spp)" if m.rejected_at else ""
        imgui.text_colored(color, f"rejected (NaN/Inf) samples: {m.rejected}{counted}")
        if m.clamp:
            imgui.text_colored(RED, f"clamped at {m.clamp:g}: biased, not a reference")
        imgui.separator()
        if imgui.button("denoise now"):
            m.denoise_now()
        self._record("pt/denoise now")
        # the current value stays a choice even when set from elsewhere (a script)
        choices = sorted({*PT_AUTO_CHOICES, m.auto_every})
        labels = ["off" if n == 0 else f"every {n} spp" for n in choices]
        changed, index = imgui.combo("auto denoise", choices.index(m.auto_every), labels)
        if changed:
            m.auto_every = choices[index]
        _, m.show_denoised = imgui.checkbox("show denoised", m.show_denoised)
        if m.denoised_texture() is not None:
            imgui.text_colored(GREEN, f"showing the OIDN image of {m.denoised_samples} spp")
        if m.error:
            imgui.push_text_wrap_pos(0.0)
            imgui.text_colored(RED, m.error)
            imgui.pop_text_wrap_pos()

    def _pt_progress(self, m: PathTracingMonitor) -> None:
        """The accumulation's job: a bar to the target with its rate and time left, or
        the count of an open-ended one."""
        if not m.target:
            text = f"{m.samples} samples (open-ended)"
            imgui.text(text)
            self._record("pt/progress", text)
        else:
            text = f"{m.samples} / {m.target} spp"
            imgui.progress_bar(min(m.samples / m.target, 1.0), imgui.ImVec2(-1, 0), text)
            self._record("pt/progress", text)
        rate = _rate_text(m.rate, m.eta, m.target > 0 and m.samples >= m.target)
        imgui.text_colored(DIM, rate)
        self._record("pt/rate", rate)

    # -- overlays ---------------------------------------------------------------------------

    def _errors(self) -> None:
        errors = self.session.errors
        if not errors:
            return
        topic, message = max(errors.items(), key=lambda item: item[1].when)
        io = imgui.get_io()
        imgui.set_next_window_pos(imgui.ImVec2(8, io.display_size.y - 8), imgui.Cond_.always,
                                  imgui.ImVec2(0, 1))
        imgui.set_next_window_size(imgui.ImVec2(io.display_size.x - 16, 0), imgui.Cond_.always)
        flags = (imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_move
                 | imgui.WindowFlags_.no_saved_settings)
        imgui.begin("##errors", None, flags)
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        imgui.text_colored(RED, f"{topic} error{more}; the last good plan keeps running:")
        imgui.push_text_wrap_pos(0.0)
        imgui.text_colored(RED, message.text)
        imgui.pop_text_wrap_pos()
        if imgui.button("dismiss"):
            errors.pop(topic, None)
        self._record("errors/dismiss")
        imgui.end()

    def _notice(self) -> None:
        """The latest notice ("saved tonemap to raster.yaml", a screenshot's path) for a
        few seconds, top right: its own window, so that no panel moves while it shows."""
        notices = self.session.notices
        if not notices or time.monotonic() - notices[-1].when > NOTICE_SECONDS:
            return
        io = imgui.get_io()
        imgui.set_next_window_pos(imgui.ImVec2(io.display_size.x - 8, 8), imgui.Cond_.always,
                                  imgui.ImVec2(1, 0))
        flags = (imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_inputs
                 | imgui.WindowFlags_.always_auto_resize | imgui.WindowFlags_.no_saved_settings
                 | imgui.WindowFlags_.no_focus_on_appearing | imgui.WindowFlags_.no_nav)
        imgui.begin("##notice", None, flags)
        imgui.text_colored(GREEN, notices[-1].text)
        self._record("notice")
        imgui.end()

    def _denoised_background(self) -> None:
        index = self.monitor.denoised_texture()
        if index is None:
            return
        io = imgui.get_io()
        imgui.get_background_draw_list().add_image(
            imgui.ImTextureRef(index), imgui.ImVec2(0, 0), io.display_size)

    # -- helpers ----------------------------------------------------------------------------

    def _act(self, action: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        self._pending.append(functools.partial(action, *args, **kwargs))

    def _record(self, key: str, text: str | None = None) -> None:
        if self.record_items:
            lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
            self.item_rects[key] = (lo.x, lo.y, hi.x, hi.y)
            if text is not None:
                self.item_texts[key] = text

    def _recover(self, state: Any, exc: Exception) -> None:
        """Close what the failed panel left open, so that the frame still ends (else
        every later frame fails too), and show the error like any other."""
        io = imgui.get_io()
        asserts = io.config_error_recovery_enable_assert
        io.config_error_recovery_enable_assert = False  # recover, don't raise again
        try:
            imgui.internal.error_recovery_try_to_recover_state(state)
        finally:
            io.config_error_recovery_enable_assert = asserts
        text = f"panel failed: {type(exc).__name__}: {exc}"
        old = self.session.errors.get("ui")
        if old is None or old.text != text:  # once, not every frame
            log.exception("%s", text)
            self.session.errors["ui"] = Message(text)


def _rate_text(rate: float | None, eta: float | None, reached: bool) -> str:
    """The accumulation's pace: samples per second and, toward a target, the time left."""
    if reached:
        return "target reached" + (f" at {rate:.1f} samples/s" if rate else "")
    if rate is None:
        return "measuring samples/s"
    left = f", ETA {_clock(eta)}" if eta is not None else ""
    return f"{rate:.1f} samples/s{left}"


def _clock(seconds: float) -> str:
    """``seconds`` as m:ss, or h:mm:ss from an hour on (tqdm's way)."""
    m, s = divmod(max(0, round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def _draw_params(pass_name: str, params: Any, hidden: Collection[str] = ()) -> dict[str, Any]:
    # room for long labels ("... (recompiles)"): ImGui's default leaves a third
    imgui.push_item_width(-15 * imgui.get_font_size())
    try:
        return draw_params(pass_name, params, hidden=hidden)
    finally:
        imgui.pop_item_width()


def _dim_wrapped(text: str) -> None:
    imgui.push_text_wrap_pos(0.0)
    imgui.text_colored(DIM, text)
    imgui.pop_text_wrap_pos()


def _relative(path: Path) -> str:
    try:
        return str(path.relative_to(PIPELINES_ROOT.resolve()))
    except ValueError:
        return str(path)


def _describe(r: Any) -> str:
    """A plan resource in a line: its format and extent, and the size class it follows
    (e.g. "viewport") when that is not a fixed extent."""
    if r.type != "image":
        return _mib(r.bytes) if r.bytes >= 2**20 else f"{r.bytes:,} B"
    extent = f"{r.width}x{r.height}"
    return (f"{r.format} {extent}"
            + (f", {r.samples} samples" if r.samples > 1 else "")
            + (f", {r.layers} layers" if r.layers > 1 else "")
            + (f", {r.mips} mips" if r.mips > 1 else "")
            + (f" ({r.size})" if r.size != extent else ""))


def _mib(n: int) -> str:
    return f"{n / 2**20:.1f} MiB"
