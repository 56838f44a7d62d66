"""The image picker's ``image_view`` pass: it compiles against every kind of image a plan
holds (HDR, MSAA colour and depth, depth arrays, histories), and on lavapipe turns each
into the display image it promises, with NaN/Inf shown as magenta."""

from __future__ import annotations

import io
import struct
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ruamel.yaml import YAML

from himalaya.graph.compiler import compile_plan
from himalaya.graph.errors import GraphErrors
from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.plan import Plan
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.slots import ImageSpec, Slot, storage_write
from himalaya.graph.state import CompileOptions
from himalaya.passes.ui.image_view import BAR_GREY, ImageView, source_params

PIPELINES = Path(__file__).resolve().parents[2] / "pipelines"
RASTER = PIPELINES / "raster.yaml"
PT = PIPELINES / "reference_pt.yaml"
SIZE = (96, 64)
FULL = frozenset({"directional_light", "punctual_lights", "alpha_mask", "transparent",
                  "environment", "ray_tracing"})
RASTER_SOURCES = ("shadow_map", "depth", "depth_ms", "normal", "normal_ms", "hdr", "hdr_ms",
                  "ldr")
# radiance.history is left out: see test_a_history_read_as_storage_elsewhere_...
PT_SOURCES = ("radiance", "albedo", "normal")
TEMPORAL = PIPELINES / "examples" / "temporal.yaml"
MAGENTA = (255, 0, 255)


def view_name(source: str) -> str:
    return "view_" + source.replace(".", "_")


def options(features: frozenset[str] = FULL) -> CompileOptions:
    return CompileOptions(viewport=SIZE, features=features, settings={"scene_draws": 10})


def with_views(path: Path, plan: Plan, sources: Sequence[str],
               extra: Mapping[str, Mapping[str, Any]] | None = None) -> str:
    """The pipeline file at ``path`` with one image_view pass per source, as the viewer
    inserts it: params from ``source_params(plan, source)``, the view marked an output."""
    yaml = YAML()  # round trip: the passes keep their order, which the graph reads
    doc = yaml.load(path.read_text())
    for source in sources:
        params = {**source_params(plan, source), **(extra or {}).get(source, {})}
        doc["passes"][view_name(source)] = {
            "type": "image_view", "params": params,
            "reads": {"source": source}, "writes": {"out": view_name(source)}}
        doc["outputs"].append(view_name(source))
    out = io.StringIO()
    yaml.dump(doc, out)
    return out.getvalue()


def raster_views_text(features: frozenset[str] = FULL) -> str:
    return with_views(RASTER, compile_plan(RASTER, options(features)), RASTER_SOURCES)


def pt_views_text() -> str:
    return with_views(PT, compile_plan(PT, options()), PT_SOURCES)


# -- declaration: no GPU ----------------------------------------------------------------


def source_slot(plan: Plan, source: str):
    planned = plan.pass_(view_name(source))
    assert planned.type == "image_view" and planned.kind == "compute"
    slots = {s.slot: s for s in planned.slots}
    # set-2 bindings 0, 1 and the uniform Params block at 2
    assert [s.slot for s in planned.slots] == ["source", "out", "params"]
    assert (slots["out"].usage, slots["out"].binding) == ("storage_write", 1)
    assert (slots["params"].usage, slots["params"].binding) == ("uniform", 2)
    assert slots["out"].resource == view_name(source)
    return slots["source"]


def test_source_params_describe_each_raster_image():
    plan = compile_plan(RASTER, options())
    got = {s: source_params(plan, s) for s in RASTER_SOURCES}
    assert got["shadow_map"] == {"source_kind": "depth", "source_samples": 1,
                                 "source_layers": 4, "source_channels": 1,
                                 "source_encoded": False, "metered": False,
                                 "mode": "auto"}
    assert got["depth_ms"]["source_kind"] == "depth" and got["depth_ms"]["source_samples"] == 4
    # the resolved depth is r32f: colour to Vulkan, depth to the eye
    assert got["depth"]["source_kind"] == "depth" and got["depth"]["source_samples"] == 1
    assert got["hdr"]["metered"] and got["hdr_ms"]["metered"]  # radiance: tonemap reads it
    assert got["hdr_ms"]["source_samples"] == 4
    assert not got["normal"]["metered"] and not got["normal_ms"]["metered"]
    assert got["normal"]["mode"] == got["normal_ms"]["mode"] == "normal"
    assert got["hdr"]["mode"] == "auto"
    assert got["ldr"]["source_encoded"] and not got["ldr"]["metered"]
    with pytest.raises(ValueError, match="not an image"):
        source_params(plan, "camera_draws")


def test_raster_views_compile_with_the_right_slots():
    plan = compile_plan(parse_pipeline(raster_views_text(), "raster_views.yaml"), options())
    assert [c.name for c in plan.culled] == ["forward_baked"]  # no bake
    for source in RASTER_SOURCES:
        slot = source_slot(plan, source)
        assert (slot.resource, slot.usage, slot.history, slot.binding) == (
            source, "sampled", False, 0)
        view = plan.resource(view_name(source))
        assert (view.format, view.width, view.height, view.samples) == ("rgba8", *SIZE, 1)
        assert view_name(source) in plan.resource(source).readers
    assert plan.resource("shadow_map").layers == 4
    assert plan.resource("depth_ms").samples == plan.resource("hdr_ms").samples == 4
    # every view runs after the source's writers, and the source's last barrier before
    # it (shared with other readers of its level) makes it readable by a compute shader
    level = {name: i for i, names in enumerate(plan.levels) for name in names}
    for source in RASTER_SOURCES:
        at = level[view_name(source)]
        assert all(level[w] < at for w in plan.resource(source).writers)
        b = [b for b in plan.barriers if b.resource == source and 0 <= b.level <= at][-1]
        assert "COMPUTE_SHADER" in b.dst_stage and "SAMPLED_READ" in b.dst_access, b
        assert b.new_layout in ("SHADER_READ_ONLY_OPTIMAL", "DEPTH_READ_ONLY_OPTIMAL"), b


def test_a_history_view_compiles_as_a_temporal_read():
    base = compile_plan(TEMPORAL, options())
    plan = compile_plan(parse_pipeline(with_views(TEMPORAL, base, ["accum.history"]),
                                       "temporal_views.yaml"), options())
    slot = source_slot(plan, "accum.history")
    assert (slot.resource, slot.history, slot.usage) == ("accum", True, "sampled")
    assert plan.resource("accum").lifetime == "temporal"
    # radiance for the tonemap; metered only as far as that tonemap meters it
    assert source_params(plan, "accum.history")["metered"]
    params_of = {"tonemap": {"metered": False}}.__getitem__
    assert not source_params(plan, "accum.history", params_of)["metered"]
    # the view of last frame's image needs no writer this frame: it may run first
    assert view_name("accum.history") in plan.levels[0]


def test_pt_views_compile():
    plan = compile_plan(parse_pipeline(pt_views_text(), "pt_views.yaml"), options())
    for source in PT_SOURCES:
        assert source_slot(plan, source).resource == source
    assert source_params(plan, "radiance")["metered"]  # the tonemap reads radiance
    assert not source_params(plan, "albedo")["metered"]


def test_a_history_read_as_storage_elsewhere_compiles():
    """The trace pass reads radiance.history as a storage image (GENERAL) and the view
    samples it: the two readers are ordered, not merged into one level."""
    plan = compile_plan(PT, options())
    viewed = compile_plan(
        parse_pipeline(with_views(PT, plan, ["radiance.history"]), "pt_h.yaml"), options())
    levels = {p.name: p.level for p in viewed.passes}
    assert levels[view_name("radiance.history")] != levels["trace"]


def test_an_integer_image_is_refused_with_a_sentence():
    text = """
    pipeline: uint_view
    resources: {ids: {format: r32ui}}
    passes:
      ids: {type: pattern, writes: {out: ids}}
      view: {type: image_view, reads: {source: ids}, writes: {out: picked}}
    outputs: [picked]
    """
    with pytest.raises(GraphErrors, match=r"slot 'source' of pass 'view' accepts .*r32f"):
        compile_plan(parse_pipeline(textwrap.dedent(text), "uint.yaml"), options())


def test_auto_resolves_to_the_right_display():
    from himalaya.passes.ui.image_view import display_mode

    P = ImageView.Params
    assert display_mode(P(source_kind="depth")) == "depth_log"
    assert display_mode(P(source_kind="depth", source_layers=4)) == "depth_linear"
    assert display_mode(P(source_kind="depth", depth_scale="log", source_layers=4)) == "depth_log"
    assert display_mode(P(source_channels=1)) == "r"
    assert display_mode(P()) == "rgb"
    assert display_mode(P(mode="normal", source_kind="depth")) == "normal"
    assert set(P.structural_fields()) == {"source_kind", "source_samples", "source_layers"}


def test_every_shader_variant_compiles():
    from himalaya.rhi.shaders import ShaderCompiler

    compiler = ShaderCompiler()
    for samples in (1, 2, 4, 8):
        for layered in ("0", "1"):
            for depth in ("0", "1"):
                assert compiler.compile("ui/image_view.comp", {
                    "SAMPLES": str(samples), "LAYERED": layered, "SOURCE_DEPTH": depth,
                    "PARAMS_BINDING": "2"})


# -- on lavapipe ------------------------------------------------------------------------


def srgb8(linear: np.ndarray) -> np.ndarray:
    c = np.clip(linear, 0.0, 1.0)
    return np.round(255.0 * np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055))


def magenta(img: np.ndarray) -> np.ndarray:
    return (img[..., :3] == MAGENTA).all(-1)


def render_views(ctx, tmp_path: Path, text: str, pipeline: str, frames: int):
    from himalaya.app.renderer import Renderer

    path = tmp_path / pipeline
    path.write_text(text)
    r = Renderer(None, path, ctx=ctx, size=SIZE, env="sky", env_size=32)
    r.render(frames)
    return r


@pytest.mark.gpu
def test_every_raster_image_shows(vk_ctx, tmp_path):
    with render_views(vk_ctx, tmp_path, raster_views_text(), "raster_views.yaml", 2) as r:
        ex = r.executor
        views = {s: ex.readback(view_name(s)) for s in RASTER_SOURCES}
        ldr, hdr, depth = ex.readback("ldr"), ex.readback("hdr"), ex.readback("depth")
        normal = ex.readback("normal")
        exposure = float(ex.frame_data["exposure"])
    for source, img in views.items():
        assert img.shape == (SIZE[1], SIZE[0], 4) and img.dtype == np.uint8
        assert (img[..., 3] == 255).all()
        assert not magenta(img).any(), f"{source}: NaN/Inf shown in a finite image"
        assert img[..., :3].std() > 2.0, f"{source}: a flat view of a non-flat image"
    # a display-encoded source is shown exactly as it is
    np.testing.assert_array_equal(views["ldr"], ldr)
    # HDR: clamp(v * metered exposure) then sRGB, no tone curve
    expected = srgb8(np.maximum(hdr[..., :3], 0.0) * exposure)
    np.testing.assert_allclose(views["hdr"][..., :3], expected, atol=1.0)
    # depth: log of reverse-Z over 3 decades (white at 1, black at 1e-3 and at 0)
    d = depth[..., 0].astype(np.float64)
    ramp = np.clip(np.log10(np.maximum(d, 1e-38)) / 3.0 + 1.0, 0.0, 1.0)
    np.testing.assert_allclose(views["depth"][..., 0], np.round(ramp * 255), atol=1.0)
    assert (views["depth"][d == 0.0][:, :3] == 0).all()  # the sky is black
    # normals: n * 0.5 + 0.5 as code values
    expected = np.round(np.clip(normal[..., :3] * 0.5 + 0.5, 0.0, 1.0) * 255.0)
    np.testing.assert_allclose(views["normal"][..., :3], expected, atol=1.0)
    # MSAA depth averages the samples: equal to the resolve away from edges
    agree = np.abs(views["depth_ms"][..., 0].astype(int) - views["depth"][..., 0]) <= 1
    assert agree.mean() > 0.8
    # four 2048^2 cascades tiled 2x2, letterboxed square in the middle of 96x64
    shadow = views["shadow_map"]
    bar = round(BAR_GREY * 255)
    assert (shadow[:, :16, :3] == bar).all() and (shadow[:, 80:, :3] == bar).all()
    for qy in (0, 32):
        for qx in (16, 48):
            cell = shadow[qy:qy + 32, qx:qx + 32, 0]
            assert cell.std() > 1.0, f"cascade at ({qx}, {qy}) is flat"


@pytest.mark.gpu
def test_path_traced_images_show(vk_ctx, tmp_path):
    if not vk_ctx.caps.ray_tracing:
        pytest.skip("no ray tracing on this device")
    with render_views(vk_ctx, tmp_path, pt_views_text(), "pt_views.yaml", 2) as r:
        views = {s: r.executor.readback(view_name(s)) for s in PT_SOURCES}
    for source, img in views.items():
        assert not magenta(img).any(), source
        assert img[..., :3].std() > 2.0, source


@pytest.mark.gpu
def test_a_history_image_shows_last_frame(vk_ctx):
    from himalaya.graph.executor import Executor

    base = compile_plan(TEMPORAL, options())
    text = with_views(TEMPORAL, base, ["accum.history", "accum"],
                      extra={s: {"metered": False} for s in ("accum.history", "accum")})
    doc = parse_pipeline(text, "temporal_views.yaml")
    with Executor(vk_ctx, doc, CompileOptions(viewport=SIZE)) as ex:
        ex.render(3)
        current = ex.readback(view_name("accum"))
        ex.render(1)
        history = ex.readback(view_name("accum.history"))
    # this frame's history is the frame before: what the current view showed then
    np.testing.assert_array_equal(history, current)
    assert history[..., :3].std() > 2.0 and not magenta(history).any()


# A test-only source: finite, NaN, +Inf, negative and -Inf-alpha columns (rgba32f).
@register_pass("test_image_view_nan_source")
class NanSource(Pass):
    kind = "compute"

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [storage_write("out", ImageSpec("rgba32f"))]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("tests/nan_source.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("out")


NAN_PIPELINE = """
pipeline: nan_view
passes:
  source: {type: test_image_view_nan_source, writes: {out: bad}}
  view:
    type: image_view
    params: {source_channels: 4}
    reads: {source: bad}
    writes: {out: picked}
outputs: [picked]
"""


@pytest.mark.gpu
def test_nan_and_inf_show_magenta_and_negatives_black(vk_ctx, monkeypatch):
    from himalaya.graph.executor import Executor

    w, h = 64, 32
    doc = parse_pipeline(NAN_PIPELINE, "nan_view.yaml")
    with Executor(vk_ctx, doc, CompileOptions(viewport=(w, h))) as ex:
        ex.render(1)
        src = ex.readback("bad")
        rgb = ex.readback()
        recorded = []
        monkeypatch.setattr(ex, "_record", lambda: recorded.append(1))
        rebuilds = ex.rebuilds
        ex.set_params("view", mode="r")  # a knob: its block rewritten, nothing recorded
        assert recorded == [] and ex.rebuilds == rebuilds
        ex.render(1)
        red = ex.readback()
    q = w // 4
    finite, nan_r, inf_g, negative = (slice(i * q, (i + 1) * q) for i in range(4))
    assert np.isnan(src[:, nan_r, 0]).all() and np.isposinf(src[:, inf_g, 1]).all()
    top, bottom = slice(0, h // 2), slice(h // 2, h)
    # rgb: every non-finite channel is magenta; only those
    assert magenta(rgb[:, nan_r]).all() and magenta(rgb[:, inf_g]).all()
    assert magenta(rgb[bottom, negative]).all()  # -Inf alpha
    assert not magenta(rgb[:, finite]).any() and not magenta(rgb[top, negative]).any()
    np.testing.assert_allclose(rgb[:, finite, :3], srgb8(src[:, finite, :3]), atol=1.0)
    assert (rgb[top, negative, :3] == 0).all()  # negatives clamp to black
    # r alone: the NaN column is still magenta, the Inf in g is not looked at
    assert magenta(red[:, nan_r]).all()
    assert not magenta(red[:, inf_g]).any() and not magenta(red[:, negative]).any()
    np.testing.assert_allclose(red[:, finite, 0], srgb8(src[:, finite, 0]), atol=1.0)
    assert (red[..., 3] == 255).all() and (rgb[..., 3] == 255).all()


def test_the_shader_reads_the_raw_knobs_from_the_params_block():
    from himalaya.graph.uniforms import fields, pack

    P = ImageView.Params
    assert ImageView.uniform_params
    # raw values, not what display_mode() resolves: the shader resolves them
    data = pack(P(mode="auto", exposure=1.0, layer=2, sample=-1))
    by_name = {f.name: f for f in fields(P)}
    mode = by_name["mode"]
    assert struct.unpack_from("<I", data, mode.offset) == (mode.choices.index("auto"),)
    assert struct.unpack_from("<f", data, by_name["exposure"].offset) == (1.0,)
    assert struct.unpack_from("<2i", data, by_name["layer"].offset) == (2, -1)
    shader = (Path(__file__).resolve().parents[2] / "shaders/ui/image_view.comp").read_text()
    assert "push_constant" not in shader and '#include "params/image_view.glsl"' in shader


def test_params_that_do_not_match_the_image_are_an_error():
    # record() checks before recording anything; a fake recording is enough (building an
    # Executor that fails in record leaks its query pools: an executor matter)
    from types import SimpleNamespace

    params = ImageView.Params(source_samples=4)
    image = SimpleNamespace(desc=SimpleNamespace(samples=1, layers=1))
    rec = SimpleNamespace(image=lambda slot: image)
    with pytest.raises(ValueError, match=r"source has 1 sample.* say 4 and 1; fill them"):
        ImageView("view", params, {}).record(rec)  # type: ignore[arg-type]
