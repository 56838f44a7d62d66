"""The imgui_overlay pass: the background composited exactly, ImGui's draw data over it,
the 1.92 texture protocol (create, update, destroy) and no GPU object left behind."""

from __future__ import annotations

import contextlib
import textwrap
from pathlib import Path

import numpy as np
import pytest

from himalaya.graph.compiler import compile_plan
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.state import CompileOptions
from himalaya.passes.ui import imgui_backend, imgui_overlay

REPO = Path(__file__).resolve().parents[2]

imgui = pytest.importorskip("imgui_bundle").imgui

PIPELINE = textwrap.dedent("""
    pipeline: overlay_test
    passes:
      ramp:
        type: pattern
        params: {kind: gradient, color_a: [0.0, 0.2, 0.8, 1.0], color_b: [1.0, 0.5, 0.0, 1.0]}
        writes: {out: hdr}
      tonemap:
        type: tonemap
        params: {operator: clamp, metered: false}
        reads: {color: hdr}
        writes: {ldr: ldr}
      ui:
        type: imgui_overlay
        params: {format: FORMAT}
        reads: {background: ldr}
        writes: {target: screen}
    outputs: [screen]
""")
SIZE = (128, 96)
WINDOW_POS, WINDOW_SIZE = (8, 8), (100, 50)


def doc(fmt: str = "bgra8"):
    return parse_pipeline(PIPELINE.replace("FORMAT", fmt), "overlay_test.yaml")


def executor(ctx, fmt: str = "bgra8", size=SIZE):
    from himalaya.graph.executor import Executor

    return Executor(ctx, doc(fmt), CompileOptions(viewport=size))


def rgba(image: np.ndarray, fmt: str) -> np.ndarray:
    return image[..., [2, 1, 0, 3]] if fmt == "bgra8" else image


def test_declaration_slots_usages_and_format():
    for fmt, present in (("bgra8", True), ("rgba8", False)):
        plan = compile_plan(doc(fmt), CompileOptions(viewport=(64, 32), present=present))
        ui = plan.pass_("ui")
        assert ui.kind == "graphics" and ui.order == len(plan.passes) - 1
        assert {s.slot: (s.resource, s.usage) for s in ui.slots} == {
            "background": ("ldr", "sampled"), "target": ("screen", "color_attachment")}
        screen = plan.resource("screen")
        assert screen.format == fmt and (screen.width, screen.height) == (64, 32)
        assert screen.lifetime == ("imported" if present else "managed")
        assert screen.final_layout == ("PRESENT_SRC_KHR" if present
                                       else "COLOR_ATTACHMENT_OPTIMAL")
        # recorded every frame, in a segment of its own; the rest is replayed
        dynamic = [s for s in plan.segments if s.dynamic]
        assert [s.passes for s in dynamic] == [("ui",)]
        # nothing loads the old target: the composite writes every pixel
        first = next(b for b in plan.barriers if b.resource == "screen")
        assert first.old_layout == "UNDEFINED"


def test_vertex_layout_matches_imgui():
    dt = imgui_overlay.VERTEX_DTYPE
    assert dt.itemsize == imgui.VERTEX_SIZE == 20
    assert dt.fields["pos"][1] == imgui.VERTEX_BUFFER_POS_OFFSET
    assert dt.fields["uv"][1] == imgui.VERTEX_BUFFER_UV_OFFSET
    assert dt.fields["col"][1] == imgui.VERTEX_BUFFER_COL_OFFSET
    # what the pipeline feeds imgui.vert: locations 0..2 at those offsets, one binding
    attrs = {a.location: (a.format, a.offset) for a in imgui_overlay.VERTEX_ATTRIBUTES}
    assert attrs == {0: ("rg32f", 0), 1: ("rg32f", 8), 2: ("rgba8", 16)}
    assert imgui_overlay.VERTEX_BINDINGS[0].stride == dt.itemsize
    assert imgui.INDEX_SIZE in (2, 4)
    assert imgui_overlay.PUSH_SIZE == 20  # vec2 scale, vec2 translate, uint texture


@pytest.mark.gpu
@pytest.mark.parametrize("fmt", ["bgra8", "rgba8"])
def test_without_imgui_context_target_is_background(vk_ctx, fmt):
    assert imgui.get_current_context() is None
    with executor(vk_ctx, fmt) as ex:
        ex.render(3)
        screen, ldr = ex.readback(), ex.readback("ldr")
    assert screen.shape == (SIZE[1], SIZE[0], 4)
    np.testing.assert_array_equal(rgba(screen, fmt), ldr)


def _ui_frame(text: str, size=SIZE, big: str = "") -> None:
    io = imgui.get_io()
    io.display_size = size
    io.delta_time = 1.0 / 60.0
    imgui.new_frame()
    imgui.set_next_window_pos(WINDOW_POS)
    imgui.set_next_window_size(WINDOW_SIZE)
    imgui.begin("Himalaya")
    imgui.text(text)
    if big:
        imgui.push_font(None, 60.0)
        imgui.text(big)
        imgui.pop_font()
    imgui.end()
    imgui.render()


def _check_window(screen: np.ndarray, ldr: np.ndarray) -> None:
    """Pixels differ from the background inside the window only; the text is white."""
    (x, y), (w, h) = WINDOW_POS, WINDOW_SIZE
    inside = np.zeros(screen.shape[:2], bool)
    inside[y:y + h, x:x + w] = True
    changed = (screen != ldr).any(-1)
    assert changed[inside].mean() > 0.95  # the window background covers its rect
    assert not changed[~inside].any()  # scissors and projection: nothing outside
    body = screen[y + 22:y + h - 4, x + 4:x + w - 4, :3].astype(int)
    assert ((body > 200).all(-1)).sum() > 20  # white glyphs on the dark window


@contextlib.contextmanager
def imgui_context(ctx):
    """An ImGui context set up for our backend; afterwards the backend is shut down and
    every GPU object it made is gone."""
    live, bindless = ctx.resources.live_count(), ctx.descriptors.bindless.texture_count
    context = imgui.create_context()
    try:
        io = imgui.get_io()
        io.set_ini_filename(None)
        imgui_backend.configure_io(io, ctx)
        yield imgui_backend.backend(ctx)
    finally:
        imgui_backend.shutdown(ctx)
        imgui.destroy_context(context)
    assert ctx.resources.live_count() == live
    assert ctx.descriptors.bindless.texture_count == bindless


@pytest.mark.gpu
def test_draws_imgui_and_follows_the_texture_protocol(vk_ctx):
    ctx = vk_ctx
    bindless = ctx.descriptors.bindless.texture_count
    with imgui_context(ctx) as backend:
        io = imgui.get_io()
        assert io.backend_flags & imgui.BackendFlags_.renderer_has_textures
        assert io.backend_flags & imgui.BackendFlags_.renderer_has_vtx_offset
        with executor(ctx) as ex:
            # a context between new_frame() and render() has no draw data: background only
            imgui.get_io().display_size = SIZE
            imgui.new_frame()
            ex.render_frame()
            imgui.end_frame()
            np.testing.assert_array_equal(rgba(ex.readback(), "bgra8"), ex.readback("ldr"))
            assert not backend.textures
            _ui_frame("Himalaya 123")
            font = imgui.get_draw_data().textures[0]
            assert font.status == imgui.ImTextureStatus.want_create
            ex.render_frame()
            assert font.status == imgui.ImTextureStatus.ok
            assert list(backend.textures) == [font.tex_id]
            ldr = ex.readback("ldr")
            first = rgba(ex.readback(), "bgra8")
            _check_window(first, ldr)

            # new glyphs: the atlas asks for an update of a rectangle of the same texture,
            # while the frame before, which samples it, may still be running
            _ui_frame("Himalaya 123")
            ex.render_frame()
            _ui_frame("Himalaya 4567890")
            assert font.status == imgui.ImTextureStatus.want_updates
            ex.render_frame()
            assert font.status == imgui.ImTextureStatus.ok
            second = rgba(ex.readback(), "bgra8")
            _check_window(second, ldr)
            assert (second != first).any()

            # a rebuild (new pass instances) reuses the texture: ImGui sends no WantCreate
            assert backend.stream_count == 2  # one per frame slot
            ex.resize((112, 80))
            for _ in range(2):
                _ui_frame("Himalaya 123", size=(112, 80))
                ex.render_frame()
            assert list(backend.textures) == [font.tex_id]
            assert backend.stream_count == 2  # the old plan's streams are released
            _check_window(rgba(ex.readback(), "bgra8"), ex.readback("ldr"))

            # many large glyphs outgrow the atlas: ImGui asks for a bigger texture, then
            # for the old one's destruction (released once the GPU is done with it)
            size = (112, 80)
            _ui_frame("Himalaya 123", size=size, big="ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789")
            grown = [t for t in imgui.get_draw_data().textures if t is not font]
            assert grown[0].status == imgui.ImTextureStatus.want_create
            ex.render_frame()
            assert sorted(backend.textures) == sorted([font.tex_id, grown[0].tex_id])
            for _ in range(3):
                _ui_frame("Himalaya 123", size=size)
                ex.render_frame()
            assert list(backend.textures) == [grown[0].tex_id]
            ex.wait_idle()
            _ui_frame("Himalaya 123", size=size)
            ex.render_frame()  # collects what the GPU is done with
            assert ctx.descriptors.bindless.texture_count == bindless + 1
            _check_window(rgba(ex.readback(), "bgra8"), ex.readback("ldr"))
            font = grown[0]
        imgui_backend.shutdown(ctx)
        # ImGui keeps the pixels, so it would ask for the texture again (SetStatus turns
        # Destroyed into WantCreate)
        assert font.tex_id == 0 and font.status == imgui.ImTextureStatus.want_create

@pytest.mark.gpu
def test_a_texture_too_large_for_the_staging_ring_has_its_own_buffer(vk_ctx, monkeypatch):
    monkeypatch.setattr(vk_ctx.staging, "capacity", 64 * 1024)  # the atlas is 256 KiB
    with imgui_context(vk_ctx), executor(vk_ctx, "rgba8") as ex:
        for _ in range(3):  # the staging buffer goes once the next frame records
            _ui_frame("Himalaya 123")
            ex.render_frame()
        _check_window(ex.readback(), ex.readback("ldr"))


@pytest.mark.gpu
@pytest.mark.parametrize("pick", [None, "checks"])
def test_the_overlay_after_async_compute_matches_one_queue(vk_ctx, pick):
    """The overlay's per-frame segment next to an async compute segment: barriers of the
    other queue at its level stay replayed (on a device with a compute-only family)."""
    from himalaya.app.viewer.compose import compose, pick_for
    from himalaya.graph.executor import Executor
    from himalaya.graph.schema import load_pipeline

    if not vk_ctx.caps.async_compute:
        pytest.skip("this device has no async compute queue (lavapipe has one family)")
    user = load_pipeline(REPO / "pipelines" / "examples" / "async_overlap.yaml")
    images = []
    for async_compute in (False, True):
        options = CompileOptions(viewport=(64, 64), async_compute=async_compute)
        chosen = None
        if pick is not None:
            chosen = pick_for(compile_plan(compose(user, target_format="rgba8"), options), pick)
        with Executor(vk_ctx, compose(user, target_format="rgba8", pick=chosen),
                      options) as ex:
            if async_compute:
                assert "async_compute" in {s.queue for s in ex.plan.segments}
            ex.render(4)
            images.append(ex.readback())
    np.testing.assert_array_equal(images[0], images[1])


def _image_frame(index: int, size=SIZE) -> None:
    io = imgui.get_io()
    io.display_size = size
    io.delta_time = 1.0 / 60.0
    imgui.new_frame()
    imgui.get_background_draw_list().add_image(imgui.ImTextureRef(index), (0, 0), size)
    imgui.render()


@pytest.mark.gpu
def test_a_user_texture_is_uploaded_inside_the_next_overlay_frame(vk_ctx):
    """What the viewer shows a denoised frame with: ``set`` records nothing and waits for
    nothing; the next overlay frame uploads it before drawing (sync validation checks the
    update while the frame before still samples the old contents)."""
    ctx = vk_ctx
    bindless = ctx.descriptors.bindless.texture_count
    with imgui_context(ctx) as backend:
        w, h = SIZE
        texture = backend.user_texture("test", w, h)
        assert not texture.drawable and texture.size == SIZE
        with pytest.raises(ValueError, match=r"takes \(96, 128, 4\) uint8"):
            texture.set(np.zeros((h, w, 3), np.uint8))
        with executor(ctx, "rgba8") as ex:
            for value in (40, 200):
                pixels = np.zeros((h, w, 4), np.uint8)
                pixels[..., 0], pixels[..., 3] = value, 255
                pixels[: h // 2, :, 1] = 255 - value
                texture.set(pixels)
                assert texture.drawable
                _image_frame(texture.index)
                ex.render_frame()
                np.testing.assert_array_equal(ex.readback(), pixels)
            _image_frame(texture.index)  # nothing new: drawn again, not uploaded again
            ex.render_frame()
            np.testing.assert_array_equal(ex.readback(), pixels)
            texture.release()
            for _ in range(3):
                _ui_frame("Himalaya")
                ex.render_frame()
            ex.wait_idle()
            _ui_frame("Himalaya")
            ex.render_frame()  # collects the released texture
            assert ctx.descriptors.bindless.texture_count == bindless + 1  # the font only
