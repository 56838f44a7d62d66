"""The viewer in a real window (Xvfb) on lavapipe, with validation: any validation
message fails the test. Frames are stepped one by one, as a user's session would run."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from himalaya.app.viewer.window import InputFrame

REPO = Path(__file__).resolve().parents[2]
RASTER = REPO / "pipelines" / "raster.yaml"
PT = REPO / "pipelines" / "reference_pt.yaml"
SIZE = (320, 240)

pytestmark = pytest.mark.usefixtures("xvfb")


def steps(viewer: Any, n: int, **kw: Any) -> None:
    for _ in range(n):
        assert viewer.step(**kw)


def shot(viewer: Any) -> np.ndarray:
    assert viewer.step(capture=True)
    image = viewer.renderer.executor.captured()
    assert image is not None
    return image.astype(np.float32)


def until(viewer: Any, condition: Callable[[], bool], timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        assert viewer.step()
        time.sleep(0.01)


def test_the_viewer_writes_a_screenshot_with_the_overlay_text(make_viewer, tmp_path):
    viewer = make_viewer()
    path = viewer.run(frames=3, screenshot=tmp_path / "shot.png")
    assert path.stat().st_size > 1000
    with_ui = np.asarray(Image.open(path).convert("RGB"), np.float32)
    assert with_ui.shape == (SIZE[1], SIZE[0], 3)
    viewer.ui_visible = False
    without = shot(viewer)[..., :3]
    # the panel's title bar and first text line: text pixels are near white
    band = (slice(0, 40), slice(0, 200))
    assert np.abs(with_ui[band] - without[band]).mean() > 10
    assert (with_ui[band].min(axis=-1) > 200).sum() > 30
    assert (without[band].min(axis=-1) > 200).sum() < (with_ui[band].min(axis=-1) > 200).sum()


def test_resize_minimize_and_restore_leave_no_leak(make_viewer, monkeypatch):
    viewer = make_viewer()
    steps(viewer, 3)
    live = viewer.ctx.resources.live_count()
    viewer.window.set_size((400, 300))
    until(viewer, lambda: viewer.swapchain.extent == (400, 300))
    steps(viewer, 2)
    assert viewer.renderer.executor.plan.viewport == (400, 300)
    # minimised: a zero-area framebuffer (Xvfb has no window manager to iconify with)
    monkeypatch.setattr(type(viewer.window), "minimized", property(lambda self: True))
    frames = viewer.frames
    steps(viewer, 3)
    assert viewer.frames == frames  # nothing rendered while minimised
    monkeypatch.undo()
    viewer.window.set_size(SIZE)
    until(viewer, lambda: viewer.swapchain.extent == SIZE)
    steps(viewer, 2)
    assert viewer.frames > frames
    assert viewer.ctx.resources.live_count() == live


def test_out_of_date_and_vsync_toggle_recreate_the_swapchain(make_viewer):
    viewer = make_viewer()
    steps(viewer, 2)
    generation = viewer.swapchain.generation
    viewer.swapchain.needs_recreate = True  # what a SUBOPTIMAL/OUT_OF_DATE result sets
    steps(viewer, 2)
    assert viewer.swapchain.generation == generation + 1
    viewer.status.actions.add("toggle_vsync")
    steps(viewer, 2)
    assert not viewer.status.vsync and viewer.swapchain.generation == generation + 2


def test_switching_raster_to_path_tracing_and_back(make_viewer):
    viewer = make_viewer()
    viewer.ui_visible = False
    raster = shot(viewer)
    session = viewer.session
    assert session.switch_pipeline(PT)
    assert all(p.kind != "graphics" or p.type == "imgui_overlay" for p in session.plan.passes)
    steps(viewer, 4)
    assert viewer.monitor.samples >= 4 and viewer.monitor.rejected == 0
    run = viewer.monitor.run  # the accumulation's job, presenting each sample
    assert run is not None and run.submitted == viewer.monitor.samples
    traced = shot(viewer)
    assert np.abs(traced - raster).mean() > 1
    assert session.switch_pipeline(RASTER)
    back = shot(viewer)
    assert viewer.monitor.run is None  # raster frames are no job
    assert np.abs(back - raster).max() <= 2


def test_a_parameter_change_through_the_ui_model_changes_the_image(make_viewer):
    viewer = make_viewer()
    viewer.ui_visible = False
    before = shot(viewer)
    rebuilds = viewer.renderer.executor.rebuilds
    assert viewer.session.set_param("tonemap", exposure=2.0)
    assert viewer.renderer.executor.rebuilds == rebuilds  # a knob: no recompile
    brighter = shot(viewer)
    assert brighter.mean() > before.mean() + 5
    assert viewer.session.set_param("shadows", resolution=512)  # structural
    assert viewer.renderer.executor.rebuilds == rebuilds + 1
    assert not viewer.session.set_param("tonemap", exposure=99.0)  # out of range
    assert "exposure" in viewer.session.last_error()
    steps(viewer, 2)


def test_a_broken_yaml_edit_keeps_the_viewer_running_and_a_fix_recovers(make_viewer,
                                                                        pipelines):
    path = pipelines / "raster.yaml"
    good = path.read_text()
    viewer = make_viewer(pipeline=path, watch=True)
    steps(viewer, 2)
    path.write_text(good.replace("operator: aces}", "operator: sepia}"))
    until(viewer, lambda: "pipeline" in viewer.session.errors)
    error = viewer.session.last_error()
    line = next(i for i, text in enumerate(path.read_text().splitlines(), 1) if "sepia" in text)
    assert f"raster.yaml:{line}" in error and "operator" in error
    frames = viewer.frames
    steps(viewer, 3)
    assert viewer.frames == frames + 3  # the last good plan keeps rendering
    recompiles = viewer.session.recompiles
    path.write_text(good.replace("exposure: 1.0, operator: aces", "exposure: 2.0, operator: aces"))
    until(viewer, lambda: "pipeline" not in viewer.session.errors
          and viewer.session.recompiles > recompiles)
    assert viewer.renderer.executor.params_of("tonemap")["exposure"] == 2.0


def test_the_picker_shows_graph_images(make_viewer):
    viewer = make_viewer()
    viewer.ui_visible = False
    output = shot(viewer)
    session = viewer.session
    for name in ("depth", "normal", "shadow_map", "hdr_ms"):
        assert session.pick(name), session.last_error()
        image = shot(viewer)
        assert np.abs(image - output).mean() > 1, name
    assert session.pick(None)
    assert np.abs(shot(viewer) - output).max() <= 2


def test_the_path_tracing_panel_state_and_background_denoise(make_viewer):
    pytest.importorskip("pyoidn")
    viewer = make_viewer(pipeline=PT)
    steps(viewer, 3)
    m = viewer.monitor
    assert m.active and m.samples == 3
    run = m.run
    assert run is not None and run.submitted == 3 and run.progress() is None  # open-ended
    m.denoise_now()
    m.wait()
    assert m.denoised_texture() is not None and m.denoised_samples == 3
    steps(viewer, 1)
    # moving the camera starts a new accumulation: the denoised image no longer applies
    steps(viewer, 1, inputs=InputFrame(held=frozenset({"forward"})))
    assert m.samples <= 1 and m.denoised_texture() is None
    assert m.run is not run and m.run.submitted == m.samples


# GTAO off: its temporal filter converges over the first frames, and these tests compare
# a frame with a later one
STILL = {"gtao": {"enabled": False}}


def test_a_broken_shader_edit_shows_file_and_line_and_a_fix_reloads(make_viewer, tmp_path):
    import shutil

    shaders = tmp_path / "shaders"
    shutil.copytree(REPO / "shaders", shaders)
    source = shaders / "passes" / "tonemap.comp"
    good = source.read_text()
    viewer = make_viewer(shader_root=shaders, watch=True, overrides=STILL)
    viewer.ui_visible = False
    before = shot(viewer)
    broken = good.replace("vec3 c = sanitize(hdr.rgb) * scale;", "vec3 c = sanitize(hdr.rgb) * ;")
    line = next(i for i, text in enumerate(broken.splitlines(), 1) if "* ;" in text)
    source.write_text(broken)
    until(viewer, lambda: "shader" in viewer.session.errors)
    assert f"tonemap.comp:{line}" in viewer.session.last_error()
    assert np.abs(shot(viewer) - before).max() <= 2  # the last good pipeline still runs
    source.write_text(good.replace("vec3 c = sanitize(hdr.rgb) * scale;",
                                   "vec3 c = sanitize(hdr.rgb) * scale * 4.0;"))
    until(viewer, lambda: "shader" not in viewer.session.errors)
    assert shot(viewer).mean() > before.mean() + 5


def test_f12_writes_a_screenshot_and_says_where(make_viewer, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    viewer = make_viewer()
    steps(viewer, 1)
    steps(viewer, 1, inputs=InputFrame(pressed=frozenset({"screenshot"})))
    shots = list((tmp_path / "out").glob("shot-*.png"))
    assert len(shots) == 1 and shots[0].stat().st_size > 1000
    assert any(str(shots[0].resolve()) in n.text for n in viewer.session.notices)


def test_a_pipeline_that_fails_to_build_leaves_the_running_one_intact(make_viewer, pipelines):
    viewer = make_viewer(overrides=STILL)
    viewer.ui_visible = False
    if 8 in viewer.ctx.caps.msaa_sample_counts:
        pytest.skip("the device renders MSAA 8: no build failure to provoke")
    before = shot(viewer)
    broken = pipelines / "raster_msaa8.yaml"
    broken.write_text((pipelines / "raster.yaml").read_text().replace("msaa: 4", "msaa: 8"))
    assert not viewer.session.switch_pipeline(broken)
    assert "8 samples" in viewer.session.last_error()
    steps(viewer, 3)  # the fixture fails the test on any validation message
    assert np.abs(shot(viewer) - before).max() <= 2


def test_screenshots_on_consecutive_frames(make_viewer):
    viewer = make_viewer()
    images = [shot(viewer) for _ in range(4)]
    assert all(image.shape == images[0].shape for image in images)


def test_a_screenshot_waits_for_a_presented_frame(make_viewer, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    viewer = make_viewer()
    steps(viewer, 1)
    real = viewer.swapchain.acquire
    out_of_date = [True]

    def acquire(slot: int, capture: bool = False) -> Any:
        if out_of_date.pop() if out_of_date else False:
            return None
        return real(slot, capture=capture)

    monkeypatch.setattr(viewer.swapchain, "acquire", acquire)
    steps(viewer, 1, inputs=InputFrame(pressed=frozenset({"screenshot"})))  # out of date
    assert not list(tmp_path.glob("out/shot-*.png"))
    steps(viewer, 1)
    assert len(list(tmp_path.glob("out/shot-*.png"))) == 1


def test_view_settings_of_one_pick_do_not_carry_over_to_the_next(make_viewer):
    from himalaya.app.viewer.compose import PICK_PASS

    viewer = make_viewer()
    session = viewer.session
    assert session.pick("hdr_ms")
    assert session.set_param(PICK_PASS, exposure=4.0)
    assert session.pick("depth")
    assert viewer.renderer.executor.params_of(PICK_PASS)["exposure"] == 0.0
    steps(viewer, 1)
