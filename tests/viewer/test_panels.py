"""The panels driven through ImGui itself: mouse events into ImGui's input queue at the
positions the panels recorded (``Panels.record_items``), in a real viewer under Xvfb
with validation. Frames on lavapipe are slow (about 0.2 s raster, 0.4 s path traced at
640x480), so each test does as much as it can with one viewer, and clicks take the
fewest frames ImGui allows (see ``click``)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from typing import Any

import pytest

from himalaya.app.viewer.compose import PICK_PASS
from himalaya.app.viewer.panels import Rect
from himalaya.app.viewer.session import Message

PT = Path(__file__).resolve().parents[2] / "pipelines" / "reference_pt.yaml"
# Frames cost what they cover, so each test runs at the smallest size its clicks fit in
# (380 wide, the panel is 16 pixels shorter than the window)
SIZE = (480, 360)

def started(make_viewer: Any, size: tuple[int, int] = SIZE, **kw: Any) -> Any:
    viewer = make_viewer(size=size, **kw)
    viewer.panels.record_items = True
    steps(viewer, 2)  # ImGui lays a new window out in its first frame, draws it next
    return viewer


_before: dict[int, dict[str, Rect]] = {}  # by id(viewer): the rectangles a frame earlier


def steps(viewer: Any, n: int) -> None:
    for _ in range(n):
        _before[id(viewer)] = dict(viewer.panels.item_rects)
        assert viewer.step()
        assert "ui" not in viewer.session.errors, viewer.session.errors["ui"].text


def click(viewer: Any, key: str) -> None:
    """A left click at the middle of what the panels drew as ``key``. The mouse moves
    there first until the item stays put (a popup's items are placed the frame after it
    opens) and, for a tab, for a frame (tabs take a click only when hovered the frame
    before); then press and release, which ImGui applies a frame apart."""
    from imgui_bundle import imgui

    io = imgui.get_io()
    settled = not key.startswith("tab/")
    for _ in range(4):
        rects = viewer.panels.item_rects
        assert key in rects, f"{key} was not drawn; drawn: {sorted(rects)}"
        x0, y0, x1, y1 = rects[key]
        width, height = viewer.swapchain.extent
        assert 0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height, f"{key} is off screen"
        io.add_mouse_pos_event((x0 + x1) / 2, (y0 + y1) / 2)
        if settled and rects[key] == _before[id(viewer)].get(key):
            break
        steps(viewer, 1)
        settled = True
    else:
        pytest.fail(f"{key} does not stay put")
    io.add_mouse_button_event(0, True)
    io.add_mouse_button_event(0, False)
    steps(viewer, 2)


def select(viewer: Any, tab: str) -> None:
    click(viewer, f"tab/{tab}")
    assert viewer.panels.tab == tab


def test_every_tab_the_picker_and_the_error_window_in_the_raster_pipeline(make_viewer):
    viewer = started(make_viewer)
    session, panels = viewer.session, viewer.panels
    assert panels.tab == "Pipeline"  # the first tab, drawn already
    for tab in ("Params", "Scene", "PT", "Timings", "Graph"):
        select(viewer, tab)
        if tab == "Timings":
            assert session.timings.host  # the history the plot shows is filling
            click(viewer, "timings/shadows")
            assert panels.plot_pass == "shadows"
    # Graph: the depth buffer through the picker's combo, then the output again
    click(viewer, "show")
    click(viewer, "show/depth")
    assert session.composer.pick.resource == "depth"
    assert PICK_PASS in {p.name for p in session.plan.passes}
    click(viewer, "show")  # the image_view pass's own parameters are drawn meanwhile
    click(viewer, "show/(pipeline output)")
    assert session.composer.pick is None
    # an error: the window at the bottom, dismissed by its button
    session.errors["params"] = Message("set tonemap: 100% out of range (%s %d)\n" * 3)
    steps(viewer, 2)  # placed in its second frame
    assert panels.item_rects["errors/dismiss"][3] > SIZE[1] - 20  # at the bottom
    click(viewer, "errors/dismiss")
    assert not session.errors


def test_choosing_the_path_tracer_and_its_tabs(make_viewer):
    viewer = started(make_viewer, size=(400, 300))
    session, monitor = viewer.session, viewer.monitor
    click(viewer, "pipeline/reference_pt.yaml")
    assert session.plan.pipeline == "reference_pt"
    assert session.set_param("trace", max_bounces=1)  # faster still
    for tab in ("Params", "Timings", "Graph", "PT"):
        select(viewer, tab)
    assert monitor.samples >= 2 and monitor.rejected == 0
    monitor.auto_every = 32  # not one of the combo's choices: drawn as one
    click(viewer, "pt/denoise now")
    if importlib.util.find_spec("pyoidn") is None:
        assert monitor.error and "denoising failed" in monitor.error
        return
    monitor.wait()
    assert monitor.denoised_texture() is not None
    steps(viewer, 2)  # the denoised image behind the panels, and its line in the PT tab
    assert monitor.denoised_texture() is not None and monitor.denoised_samples >= 2


def test_reset_and_save_to_yaml_in_params(make_viewer, pipelines: Path):
    path = pipelines / "raster.yaml"
    original = path.read_text()
    viewer = started(make_viewer, size=(640, 960), pipeline=path)  # tonemap's header is last
    session = viewer.session
    # a file from outside pipelines/ is still listed, as the running one
    assert str(path.resolve()) in {k.removeprefix("pipeline/")
                                   for k in viewer.panels.item_rects}
    select(viewer, "Params")
    click(viewer, "params/tonemap")
    assert session.set_param("tonemap", exposure=2.0)
    steps(viewer, 1)
    click(viewer, "params/tonemap/reset to YAML")
    assert session.executor.params_of("tonemap")["exposure"] == 1.0
    assert session.set_param("tonemap", exposure=2.0)
    click(viewer, "params/tonemap/save to YAML")
    saved = path.read_text()
    assert saved == original.replace("{exposure: 1.0, operator: aces}   # EV",
                                     "{exposure: 2.0, operator: aces}   # EV")
    assert "saved tonemap" in session.notices[-1].text
    assert "notice" in viewer.panels.item_rects  # shown, top right


def test_a_failing_panel_is_shown_and_the_frames_go_on(make_viewer, monkeypatch):
    viewer = make_viewer()
    viewer.panels.record_items = True
    steps(viewer, 2)
    click(viewer, "tab/Scene")

    def broken(status: Any) -> None:
        from imgui_bundle import imgui

        imgui.begin_child("left open")  # the failure leaves a child window open
        raise RuntimeError("boom")

    monkeypatch.setattr(viewer.panels, "_scene", broken)
    frames = viewer.frames
    for _ in range(2):
        assert viewer.step()
    assert viewer.frames == frames + 2
    assert "boom" in viewer.session.errors.pop("ui").text
    monkeypatch.undo()
    steps(viewer, 1)



def test_the_path_tracer_panel_shows_the_accumulation_job_progress(make_viewer):
    target = 16
    viewer = started(make_viewer, size=(400, 300), pipeline=PT,
                     overrides={"trace": {"target_samples": target, "max_bounces": 1}})
    monitor, texts = viewer.monitor, viewer.panels.item_texts
    select(viewer, "PT")
    assert "pt/progress" in viewer.panels.item_rects  # the bar
    shown = []
    while monitor.samples < target:
        steps(viewer, 1)
        shown.append((texts["pt/progress"], texts["pt/rate"]))
    steps(viewer, 1)  # the panel draws before the frame: the last sample a frame later
    # each sample on its way as "n / target" with the pace and the time left
    assert len(shown) > 1
    counts = [int(bar.split(" / ")[0]) for bar, _ in shown]
    assert counts == list(range(counts[0], target))
    assert all(bar == f"{n} / {target} spp" for n, (bar, _) in zip(counts, shown, strict=True))
    assert all(re.fullmatch(r"[\d.]+ samples/s, ETA \d+:\d\d", rate) for _, rate in shown)
    assert texts["pt/progress"] == f"{target} / {target} spp"
    assert re.fullmatch(r"target reached at [\d.]+ samples/s", texts["pt/rate"])
    assert monitor.run is not None and monitor.run.done()
    # no target: an open-ended count
    assert viewer.session.set_param("trace", target_samples=0)
    steps(viewer, 3)
    assert texts["pt/progress"] == f"{monitor.samples - 1} samples (open-ended)"
    assert texts["pt/rate"].endswith(" samples/s") and monitor.run.progress() is None


def test_the_bake_button_bakes_in_the_background_and_switches_to_it(make_viewer, tmp_path):
    """The Scene tab's Bake runs `himalaya bake` beside the viewer (tiny settings here)
    into the folder the viewer reads (--bake DIR); frames go on meanwhile, and when it
    ends the raster path shades with it."""
    import time

    folder = tmp_path / "bake"
    viewer = started(make_viewer, size=(480, 600), bake=str(folder))
    viewer.session.bake_args = ("--spp", "1", "--texel-density", "1", "--page-size", "64",
                                "--probe-size", "4", "--no-denoise")
    select(viewer, "Scene")
    assert viewer.renderer.baked is None
    click(viewer, "bake/start")
    assert viewer.session.bake is not None
    deadline = time.monotonic() + 300
    while viewer.session.bake.state() == "running":
        assert time.monotonic() < deadline, viewer.session.bake.last_line()
        steps(viewer, 1)
    steps(viewer, 2)
    assert "bake" not in viewer.session.errors
    assert viewer.renderer.baked is not None
    assert [p.name for p in viewer.session.plan.passes
            if p.type.startswith("forward")] == ["forward_baked"]
    assert "bake/start" in viewer.panels.item_rects  # ready for another
