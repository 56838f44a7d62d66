"""The viewer's ImGui panels. Each panel draws from the session and acts through it;
none knows a pass type (parameters are drawn from each pass's own Params model)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from imgui_bundle import imgui

from himalaya.app.viewer.compose import PICK_PASS, displayable_images
from himalaya.app.viewer.param_widgets import draw_params
from himalaya.app.viewer.pt_monitor import PathTracingMonitor
from himalaya.app.viewer.session import PIPELINES_ROOT, ViewerSession, pipeline_files

RED = imgui.ImVec4(1.0, 0.35, 0.3, 1.0)
DIM = imgui.ImVec4(0.65, 0.65, 0.65, 1.0)
GREEN = imgui.ImVec4(0.5, 0.9, 0.5, 1.0)
PT_AUTO_CHOICES = (0, 16, 64, 256, 1024)


@dataclass
class ViewerStatus:
    """What the window loop knows and the panels show or change."""

    fps: float = 0.0
    host_ms: float = 0.0
    vsync: bool = True
    size: tuple[int, int] = (0, 0)
    camera: str = "free"
    actions: set[str] = field(default_factory=set)  # requests for the loop: "toggle_vsync"


class Panels:
    def __init__(self, session: ViewerSession, monitor: PathTracingMonitor) -> None:
        self.session = session
        self.monitor = monitor
        self.plot_pass = "total"

    def draw(self, status: ViewerStatus) -> None:
        imgui.set_next_window_pos(imgui.ImVec2(8, 8), imgui.Cond_.first_use_ever)
        imgui.set_next_window_size(imgui.ImVec2(380, 520), imgui.Cond_.first_use_ever)
        expanded, _ = imgui.begin("Himalaya")
        if expanded:
            self._header(status)
            if imgui.begin_tab_bar("tabs"):
                for label, draw in (("Pipeline", self.pipeline), ("Params", self.parameters),
                                    ("Timings", self.timings), ("Graph", self.graph),
                                    ("Scene", self.scene), ("PT", self.path_tracing)):
                    selected, _ = imgui.begin_tab_item(label)
                    if selected:
                        draw(status)
                        imgui.end_tab_item()
                imgui.end_tab_bar()
        imgui.end()
        self._errors()
        self._denoised_background()

    # -- panels -----------------------------------------------------------------------------

    def _header(self, status: ViewerStatus) -> None:
        s = self.session
        imgui.text(f"{s.plan.pipeline}  {status.size[0]}x{status.size[1]}  "
                   f"{status.fps:.0f} fps  host {status.host_ms:.2f} ms")
        imgui.text_colored(DIM, f"camera: {status.camera}   RMB look, WASD/QE move, "
                           "wheel speed, F frame, C cameras")

    def pipeline(self, status: ViewerStatus) -> None:
        s = self.session
        files = pipeline_files()
        current = s.pipeline_file.resolve()
        for f in files:
            label = _relative(f)
            clicked, _ = imgui.selectable(label, f.resolve() == current)
            if clicked and f.resolve() != current:
                s.switch_pipeline(f)
        imgui.separator()
        changed, _ = imgui.checkbox("vsync", status.vsync)
        if changed:
            status.actions.add("toggle_vsync")
        imgui.text_colored(DIM, f"recompiles this session: {s.recompiles}")

    def parameters(self, status: ViewerStatus) -> None:
        s = self.session
        for p in s.user_passes():
            if not imgui.collapsing_header(f"{p.name}  ({p.type})"):
                continue
            params = s.executor.pass_params(p.name)
            if type(params).model_fields:
                changed = draw_params(p.name, params)
                if changed:
                    s.set_param(p.name, **changed)
            else:
                imgui.text_colored(DIM, "no parameters")
            imgui.push_id(p.name)
            if imgui.button("reset to YAML"):
                s.reset_params(p.name)
            imgui.same_line()
            if imgui.button("save to YAML"):
                s.save_params(p.name)
            imgui.pop_id()

    def timings(self, status: ViewerStatus) -> None:
        s = self.session
        gpu = s.executor.timings_ms()
        total = sum(gpu.values())
        imgui.text(f"GPU {total:.3f} ms   host {status.host_ms:.3f} ms")
        history = s.timings
        series = (np.array(history.host, np.float32) if self.plot_pass == "host"
                  else _total(history.gpu) if self.plot_pass == "total"
                  else np.array(history.gpu.get(self.plot_pass, ()), np.float32))
        if series.size:
            imgui.plot_lines(f"##{self.plot_pass}", series, overlay_text=self.plot_pass,
                             scale_min=0.0, graph_size=imgui.ImVec2(-1, 60))
        for name in ("total", "host"):
            clicked, _ = imgui.selectable(f"{name}##plot", self.plot_pass == name)
            if clicked:
                self.plot_pass = name
        if imgui.begin_table("gpu", 2, imgui.TableFlags_.row_bg):
            for p in s.plan.passes:
                imgui.table_next_row()
                imgui.table_set_column_index(0)
                clicked, _ = imgui.selectable(p.name, self.plot_pass == p.name)
                if clicked:
                    self.plot_pass = p.name
                imgui.table_set_column_index(1)
                ms = gpu.get(p.name)
                imgui.text("-" if ms is None else f"{ms:.3f} ms")
            imgui.end_table()

    def graph(self, status: ViewerStatus) -> None:
        s = self.session
        plan = s.plan
        imgui.text(f"{len(plan.passes)} passes, {len(plan.culled)} culled, "
                   f"{len(plan.resources)} resources, {len(plan.barriers)} barriers, "
                   f"{len(plan.segments)} submissions")
        self._picker(plan)
        if imgui.tree_node("passes"):
            for p in plan.passes:
                imgui.text(f"{p.level}  {p.name}  ({p.type}, {p.kind}, {p.queue})")
            imgui.tree_pop()
        if plan.culled and imgui.tree_node(f"culled ({len(plan.culled)})"):
            for c in plan.culled:
                imgui.text_colored(DIM, f"{c.name} ({c.type}): {c.reason}")
            imgui.tree_pop()
        if imgui.tree_node("resources"):
            for r in plan.resources:
                what = (f"{r.format} {r.width}x{r.height}"
                        + (f" x{r.samples}" if r.samples > 1 else "")
                        + (f" [{r.layers}]" if r.layers > 1 else "")
                        if r.type == "image" else f"{r.bytes} B")
                imgui.text(f"{r.name}: {r.kind} {r.type}, {what} ({r.size})")
            imgui.tree_pop()

    def _picker(self, plan: Any) -> None:
        s = self.session
        images = ["(pipeline output)", *displayable_images(plan)]
        pick = s.composer.pick
        current = images.index(pick.resource) if pick and pick.resource in images else 0
        changed, index = imgui.combo("show", current, images)
        if changed:
            s.pick(None if index == 0 else images[index])
        if pick is not None and PICK_PASS in {p.name for p in plan.passes}:
            params = s.executor.pass_params(PICK_PASS)
            changed_params = draw_params(PICK_PASS, params)
            if changed_params:
                s.set_param(PICK_PASS, **changed_params)

    def scene(self, status: ViewerStatus) -> None:
        r = self.session.renderer
        scene = r.scene
        triangles = sum(int(prim.indices.size // 3) for inst in scene.instances
                        for prim in scene.meshes[inst.mesh].primitives)
        imgui.text(f"source: {scene.source}")
        imgui.text(f"features: {', '.join(sorted(self.session.plan.features)) or 'none'}")
        imgui.text(f"instances {len(scene.instances)}   triangles {triangles:,}")
        imgui.text(f"meshes {len(scene.meshes)}   materials {len(scene.materials)}   "
                   f"textures {len(scene.textures)}   lights {len(scene.lights)}   "
                   f"cameras {len(scene.cameras)}")
        mem = r.ctx.memory.stats()
        imgui.text(f"GPU memory: {mem.bytes_allocated / 2**20:.1f} MiB used of "
                   f"{mem.bytes_reserved / 2**20:.1f} MiB reserved "
                   f"({mem.allocation_count} allocations, {mem.dedicated_count} dedicated)")
        imgui.text(f"resources alive: {r.ctx.resources.live_count()}")

    def path_tracing(self, status: ViewerStatus) -> None:
        m = self.monitor
        if not m.active:
            imgui.text_colored(DIM, "the running pipeline does not path trace;")
            imgui.text_colored(DIM, "choose pipelines/reference_pt.yaml under Pipeline")
            return
        imgui.text(f"samples per pixel: {m.samples}")
        color = GREEN if m.rejected == 0 else RED
        imgui.text_colored(color, f"rejected (NaN/Inf) samples: {m.rejected}")
        if m.clamp:
            imgui.text_colored(RED, f"clamped at {m.clamp}: biased, not a reference")
        if imgui.button("denoise now"):
            m.denoise_now()
        labels = ["off" if n == 0 else f"every {n}" for n in PT_AUTO_CHOICES]
        current = PT_AUTO_CHOICES.index(m.auto_every) if m.auto_every in PT_AUTO_CHOICES else 0
        changed, index = imgui.combo("auto denoise", current, labels)
        if changed:
            m.auto_every = PT_AUTO_CHOICES[index]
        _, m.show_denoised = imgui.checkbox("show denoised", m.show_denoised)
        if m.denoised_texture() is not None:
            imgui.text(f"showing OIDN at {m.denoised_samples} spp")
        if m.error:
            imgui.text_colored(RED, m.error)

    # -- overlays ---------------------------------------------------------------------------

    def _errors(self) -> None:
        message = self.session.last_error()
        if message is None:
            return
        io = imgui.get_io()
        imgui.set_next_window_pos(imgui.ImVec2(8, io.display_size.y - 8), imgui.Cond_.always,
                                  imgui.ImVec2(0, 1))
        imgui.set_next_window_size(imgui.ImVec2(io.display_size.x - 16, 0), imgui.Cond_.always)
        flags = (imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_move
                 | imgui.WindowFlags_.no_saved_settings)
        imgui.begin("##errors", None, flags)
        imgui.text_colored(RED, "the last good plan keeps running:")
        imgui.push_text_wrap_pos(0.0)
        imgui.text_colored(RED, message)
        imgui.pop_text_wrap_pos()
        imgui.end()

    def _denoised_background(self) -> None:
        index = self.monitor.denoised_texture()
        if index is None:
            return
        io = imgui.get_io()
        imgui.get_background_draw_list().add_image(
            imgui.ImTextureRef(index), imgui.ImVec2(0, 0), io.display_size)


def _relative(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(PIPELINES_ROOT.resolve()))
    except ValueError:
        return str(path)


def _total(gpu: dict[str, Any]) -> np.ndarray:
    if not gpu:
        return np.zeros(0, np.float32)
    n = min(len(v) for v in gpu.values())
    return np.sum([np.array(v, np.float32)[-n:] for v in gpu.values()], axis=0).astype(
        np.float32) if n else np.zeros(0, np.float32)
