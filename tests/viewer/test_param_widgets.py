"""Parameter panels from Params models, and saving them into pipeline files (no GPU)."""

from __future__ import annotations

import enum
import shutil
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import pytest

import himalaya.passes  # noqa: F401  (registers the built-in passes)
from himalaya.app.viewer.param_widgets import (
    STRUCTURAL_SUFFIX,
    WidgetSpec,
    draw_params,
    from_widget,
    validated_changes,
    widgets_for,
)
from himalaya.app.viewer.param_yaml import save_params_to_yaml, yaml_params
from himalaya.graph.pass_api import PassParams, knob, structural
from himalaya.graph.registry import REGISTRY
from himalaya.graph.schema import load_pipeline
from himalaya.passes.raster.csm_shadow import CsmShadow
from himalaya.passes.tonemap import Tonemap

REPO = Path(__file__).resolve().parents[2]
RASTER = REPO / "pipelines" / "raster.yaml"


class Mode(enum.Enum):
    A = "a"
    B = "b"


class Sample(PassParams):
    """Every kind of field a pass may declare."""

    gain: float = knob(1.0, "a gain", unit="EV", ge=-4.0, le=4.0)
    radius: float = knob(2.0, "unbounded above", unit="m", gt=0.0)
    free: float = knob(0.0, "no bounds at all")
    wide: float = knob(1.0, "spans decades", ge=0.001, le=100.0)
    count: int = structural(4, "a count", ge=1, le=16)
    seed: int = knob(0, "large", ge=0)
    on: bool = knob(True, "a switch")
    kind: Literal["x", "y", "z"] = knob("y", "a choice")
    mode: Mode = knob(Mode.A, "an enum")
    tint: tuple[float, float, float] = knob((1.0, 0.5, 0.25), "tint colour")
    rgba: tuple[float, float, float, float] = knob((0.0, 0.0, 0.0, 1.0), "background color")
    offset: tuple[float, float, float] = knob((0.0, 1.0, 2.0), "an offset", unit="m")
    span: tuple[float, float] = knob((0.0, 1.0), "a range")
    label: str = knob("hi", "a name")


def spec_of(cls: type[PassParams], name: str) -> WidgetSpec:
    return next(s for s in widgets_for(cls) if s.name == name)


# -- the widget model ----------------------------------------------------------------------


def registered_params() -> list[tuple[str, type[PassParams]]]:
    return [(n, cls.Params) for n in REGISTRY.names() if (cls := REGISTRY.get(n)) is not None]


@pytest.mark.parametrize(("type_name", "params_cls"), registered_params())
def test_every_registered_pass_gets_a_panel(type_name: str,
                                            params_cls: type[PassParams]) -> None:
    specs = widgets_for(params_cls)
    assert [s.name for s in specs] == list(params_cls.model_fields)
    for spec in specs:
        info = params_cls.model_fields[spec.name]
        if info.annotation is not str:
            assert spec.kind != "text", f"{type_name}.{spec.name}: no widget for {info.annotation}"
        assert spec.description == (info.description or "")
        assert spec.structural == (spec.name in params_cls.structural_fields())
        assert spec.label.endswith(STRUCTURAL_SUFFIX) == spec.structural
        if spec.kind.startswith("slider"):
            assert spec.min is not None and spec.max is not None and spec.min < spec.max
            # The default is reachable, so the panel can show the shipped value.
            assert spec.min <= info.default <= spec.max


def test_shipped_passes_kinds_ranges_and_units() -> None:
    res = spec_of(CsmShadow.Params, "resolution")
    assert (res.kind, res.min, res.max, res.unit, res.structural) == (
        "slider_int", 64, 8192, "texels", True)
    assert "recompiles" in res.label and "recompiles" in res.tooltip
    dist = spec_of(CsmShadow.Params, "distance")
    assert dist.kind == "slider_float" and dist.unit == "m" and dist.logarithmic
    assert 0.0 < dist.min < 1.0 and dist.max == 1e5  # gt=0: zero itself is out of reach
    exposure = spec_of(Tonemap.Params, "exposure")
    assert (exposure.kind, exposure.min, exposure.max, exposure.unit) == (
        "slider_float", -16.0, 16.0, "EV")
    assert not exposure.logarithmic
    op = spec_of(Tonemap.Params, "operator")
    assert op.kind == "combo" and op.options == ("aces", "clamp")
    assert spec_of(Tonemap.Params, "metered").kind == "checkbox"
    assert spec_of(Tonemap.Params, "exposure").description in spec_of(
        Tonemap.Params, "exposure").tooltip


def test_reference_pt_clamp_is_dragged() -> None:
    clamp = spec_of(REGISTRY.get("reference_pt").Params, "clamp")  # type: ignore[union-attr]
    assert clamp.kind == "drag_float" and clamp.min == 0.0 and clamp.max is None
    assert clamp.unit == "W/(sr·m²)"


def test_sample_kinds() -> None:
    kinds = {s.name: s.kind for s in widgets_for(Sample)}
    assert kinds == {
        "gain": "slider_float", "radius": "drag_float", "free": "drag_float",
        "wide": "slider_float", "count": "slider_int", "seed": "drag_int", "on": "checkbox",
        "kind": "combo", "mode": "combo", "tint": "color3", "rgba": "color4",
        "offset": "vec3", "span": "vec2", "label": "text",
    }
    assert spec_of(Sample, "wide").logarithmic and not spec_of(Sample, "gain").logarithmic
    assert spec_of(Sample, "kind").options == ("x", "y", "z")
    assert spec_of(Sample, "mode").options == (Mode.A, Mode.B)
    assert spec_of(Sample, "radius").min > 0.0
    assert spec_of(Sample, "count").structural


# -- values from widgets -------------------------------------------------------------------


def test_from_widget_converts() -> None:
    assert from_widget(spec_of(Sample, "kind"), 2) == "z"
    assert from_widget(spec_of(Sample, "mode"), 1) is Mode.B
    assert from_widget(spec_of(Sample, "gain"), 0.10000000149011612) == 0.1  # float32 noise
    assert from_widget(spec_of(Sample, "tint"), [0.5, 0.25, 1.0]) == (0.5, 0.25, 1.0)

    class V4:
        x, y, z, w = 1.0, 2.0, 3.0, 4.0

    assert from_widget(spec_of(Sample, "rgba"), V4()) == (1.0, 2.0, 3.0, 4.0)
    assert from_widget(spec_of(Sample, "count"), 7.0) == 7


def test_validated_changes_returns_only_valid_new_values() -> None:
    p = Sample()
    out = validated_changes(p, {
        "gain": 2.5, "count": 99, "on": True, "tint": [0.1, 0.2, 0.3], "radius": 0.0,
        "kind": "w", "label": "there",
    })
    # count is out of range, radius must be > 0, kind is not an option, on did not change.
    assert out == {"gain": 2.5, "tint": (0.1, 0.2, 0.3), "label": "there"}
    assert isinstance(out["tint"], tuple)
    assert validated_changes(p, {}) == {}
    assert validated_changes(p, {"nope": 1}) == {}


# -- drawing without a renderer ------------------------------------------------------------


@pytest.fixture
def imgui_frame() -> Iterator[None]:
    from imgui_bundle import imgui

    ctx = imgui.create_context()
    try:
        io = imgui.get_io()
        io.set_ini_filename(None)  # no imgui.ini in the working directory
        io.display_size = imgui.ImVec2(1280.0, 720.0)
        io.delta_time = 1.0 / 60.0
        # No renderer: claim texture support so ImGui 1.92 builds its font atlas lazily.
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        imgui.new_frame()
        imgui.begin("p")
        yield
        imgui.end()
        imgui.render()
    finally:
        imgui.destroy_context(ctx)


@pytest.mark.parametrize(("type_name", "params_cls"), registered_params())
def test_draw_every_registered_pass(imgui_frame: None, type_name: str,
                                    params_cls: type[PassParams]) -> None:
    assert draw_params(type_name, params_cls(), params_cls.structural_fields()) == {}


def test_draw_every_widget_kind(imgui_frame: None) -> None:
    p = Sample(seed=3_000_000_000, mode=Mode.B, kind="z")
    assert draw_params("sample", p, ("gain",)) == {}
    assert draw_params("sample_again", p) == {}  # a second panel: ids do not collide


class Switch(PassParams):
    on: bool = knob(False, "a switch")


def test_a_click_is_returned_as_a_change() -> None:
    """A real click on the checkbox, through ImGui's input queue, comes back validated."""
    from imgui_bundle import imgui

    ctx = imgui.create_context()
    try:
        io = imgui.get_io()
        io.set_ini_filename(None)  # no imgui.ini in the working directory
        io.display_size = imgui.ImVec2(800.0, 600.0)
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        params, target, results = Switch(), (0.0, 0.0), []
        # Settle, hover, press, hold, release: a checkbox toggles on release.
        for button in (None, None, None, None, True, None, False, None):
            io.delta_time = 1.0 / 60.0
            io.add_mouse_pos_event(*target)
            if button is not None:
                io.add_mouse_button_event(0, button)
            imgui.new_frame()
            imgui.set_next_window_pos(imgui.ImVec2(0.0, 0.0))
            imgui.set_next_window_size(imgui.ImVec2(400.0, 300.0))
            imgui.begin("p")
            results.append(draw_params("switch", params))
            lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
            target = (lo.x + 5.0, (lo.y + hi.y) / 2.0)
            imgui.end()
            imgui.render()
    finally:
        imgui.destroy_context(ctx)
    assert [r for r in results if r] == [{"on": True}]


# -- YAML ----------------------------------------------------------------------------------


@pytest.fixture
def raster_copy(tmp_path: Path) -> Path:
    path = tmp_path / "raster.yaml"
    shutil.copy(RASTER, path)
    return path


def changed_lines(before: str, after: str) -> list[tuple[str, str]]:
    a, b = before.splitlines(), after.splitlines()
    assert len(a) == len(b), "lines were added or removed"
    return [(x, y) for x, y in zip(a, b, strict=True) if x != y]


def test_save_changes_exactly_the_intended_values(raster_copy: Path) -> None:
    before = raster_copy.read_text()
    params = CsmShadow.Params(resolution=2048, distance=80.0, pcf_radius=1, slope_bias=3.0)
    assert save_params_to_yaml(raster_copy, "shadows", params.model_dump())
    after = raster_copy.read_text()
    assert changed_lines(before, after) == [(
        "    params: {resolution: 2048, distance: 60.0, pcf_radius: 1}",
        "    params: {resolution: 2048, distance: 80.0, pcf_radius: 1, slope_bias: 3.0}",
    )]
    doc = load_pipeline(raster_copy)
    assert doc.spec.passes["shadows"].params == {
        "resolution": 2048, "distance": 80.0, "pcf_radius": 1, "slope_bias": 3.0}
    assert yaml_params(raster_copy, "shadows") == doc.spec.passes["shadows"].params
    # Everything else in the file is as it was, the other passes' params included.
    original = load_pipeline(RASTER).spec
    for name, spec in original.passes.items():
        if name != "shadows":
            assert doc.spec.passes[name] == spec
    assert not save_params_to_yaml(raster_copy, "shadows", params.model_dump())
    assert raster_copy.read_text() == after


def test_save_keeps_a_trailing_comment(raster_copy: Path) -> None:
    before = raster_copy.read_text()
    save_params_to_yaml(raster_copy, "tonemap", Tonemap.Params(exposure=0.5).model_dump())
    assert changed_lines(before, raster_copy.read_text()) == [(
        "    params: {exposure: 1.0, operator: aces}   # EV on top of the metered exposure",
        "    params: {exposure: 0.5, operator: aces}   # EV on top of the metered exposure",
    )]
    assert yaml_params(raster_copy, "tonemap") == {"exposure": 0.5, "operator": "aces"}


def test_save_writes_a_default_already_in_the_file(raster_copy: Path) -> None:
    # The file names pcf_radius (at the model's default): it stays; the other defaults are
    # not added, so saving the defaults changes nothing.
    before = raster_copy.read_text()
    assert not save_params_to_yaml(raster_copy, "shadows", CsmShadow.Params().model_dump())
    assert raster_copy.read_text() == before
    assert save_params_to_yaml(raster_copy, "shadows", {"pcf_radius": 2, "distance": 60.0})
    assert save_params_to_yaml(raster_copy, "shadows", {"pcf_radius": 1})
    assert raster_copy.read_text() == before  # back at the default, still written
    assert save_params_to_yaml(raster_copy, "shadows", {"pcf_radius": 0})
    assert yaml_params(raster_copy, "shadows")["pcf_radius"] == 0


def test_save_adds_params_to_a_pass_without_them(raster_copy: Path) -> None:
    before = raster_copy.read_text()
    assert not save_params_to_yaml(raster_copy, "prepass", {"masked": False})  # the default
    assert raster_copy.read_text() == before
    assert save_params_to_yaml(raster_copy, "prepass", {"masked": True})
    after = raster_copy.read_text()
    lines = after.splitlines()
    at_ = lines.index("  prepass:")
    assert lines[at_ + 1:at_ + 3] == ["    type: depth_prepass", "    params: {masked: true}"]
    assert after.replace("    params: {masked: true}\n", "", 1) == before
    assert load_pipeline(raster_copy).spec.passes["prepass"].params == {"masked": True}


def test_save_refuses_invalid_values(raster_copy: Path) -> None:
    before = raster_copy.read_text()
    with pytest.raises(ValueError, match="pcf_radius"):
        save_params_to_yaml(raster_copy, "shadows", {"pcf_radius": 99})
    with pytest.raises(ValueError, match="nonsense"):
        save_params_to_yaml(raster_copy, "shadows", {"nonsense": 1})
    with pytest.raises(KeyError, match="nope"):
        save_params_to_yaml(raster_copy, "nope", {})
    assert raster_copy.read_text() == before
    assert [p.name for p in raster_copy.parent.iterdir()] == ["raster.yaml"]  # no tmp left


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "p.yaml"
    path.write_text(textwrap.dedent(text).lstrip())
    return path


def test_save_in_flow_passes_and_block_params(tmp_path: Path) -> None:
    path = write(tmp_path, """
        # a header comment
        pipeline: demo
        passes:
          a: {type: pattern, writes: {out: ramp}}   # flow pass without params
          b:
            type: pattern
            params:
              kind: checker   # block params with a comment
              cell: 4
            writes: {out: checks}
          blend: {type: blend, reads: {a: ramp, b: checks}, writes: {out: hdr}}
          tonemap:  {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
        outputs: [ldr]
        """)
    before = path.read_text()
    assert save_params_to_yaml(path, "a", {"kind": "noise", "color_b": (0.5, 0.25, 1.0, 1.0)})
    assert save_params_to_yaml(path, "b", {"cell": 16, "seed": 7, "kind": "checker"})
    after = path.read_text()
    assert "a: {type: pattern, params: {kind: noise, color_b: [0.5, 0.25, 1.0, 1.0]}, " \
           "writes: {out: ramp}}   # flow pass without params" in after
    assert "      kind: checker   # block params with a comment\n      cell: 16\n" \
           "      seed: 7\n" in after
    doc = load_pipeline(path)
    assert doc.spec.passes["a"].params == {"kind": "noise", "color_b": [0.5, 0.25, 1.0, 1.0]}
    assert doc.spec.passes["b"].params == {"kind": "checker", "cell": 16, "seed": 7}
    untouched = [line for line in before.splitlines() if "pattern" not in line
                 and "cell" not in line]
    assert all(line in after.splitlines() for line in untouched)


def test_save_small_and_large_floats_reload_as_floats(tmp_path: Path) -> None:
    path = write(tmp_path, """
        pipeline: demo
        passes:
          shadows: {type: csm_shadow, writes: {shadow_map: sm}}
        outputs: [sm]
        """)
    save_params_to_yaml(path, "shadows", {"constant_bias": 1e-5, "distance": 12345.5})
    params = yaml_params(path, "shadows")
    assert params == {"constant_bias": 1e-5, "distance": 12345.5}
    assert all(isinstance(v, float) for v in params.values())
    assert CsmShadow.Params(**params).constant_bias == 1e-5


def test_save_block_sequence_value(tmp_path: Path) -> None:
    path = write(tmp_path, """
        pipeline: demo
        passes:
          tri:
            type: triangle
            params:
              background:   # a block sequence: the round-trip fallback
                - 0.0
                - 0.0
                - 0.0
            writes: {out: hdr}
        outputs: [hdr]
        """)
    assert save_params_to_yaml(path, "tri", {"background": (0.25, 0.5, 1.0)})
    assert yaml_params(path, "tri") == {"background": [0.25, 0.5, 1.0]}
    assert "# a block sequence" in path.read_text()


def test_save_empty_params_and_crlf(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    text = ("pipeline: demo\r\npasses:\r\n  tm:\r\n    type: tonemap\r\n    params:\r\n"
            "    reads: {color: hdr}  # note\r\n    writes: {ldr: ldr}\r\n"
            "  b:\r\n    type: blend\r\n    params: {}\r\n    writes: {out: hdr}\r\n"
            "outputs: [ldr]\r\n")
    path.write_bytes(text.encode())
    assert save_params_to_yaml(path, "tm", {"exposure": 2.0})
    assert save_params_to_yaml(path, "b", {"weight_a": 0.25})
    data = path.read_bytes().decode()
    assert "\n" not in data.replace("\r\n", "")  # every line break is still CRLF
    assert "    params: {exposure: 2.0}\r\n    reads: {color: hdr}  # note\r\n" in data
    assert "    params: {weight_a: 0.25}\r\n" in data
    assert yaml_params(path, "tm") == {"exposure": 2.0}
    assert yaml_params(path, "b") == {"weight_a": 0.25}


def test_save_keeps_file_mode(raster_copy: Path) -> None:
    raster_copy.chmod(0o640)
    save_params_to_yaml(raster_copy, "tonemap", {"exposure": 2.0})
    assert raster_copy.stat().st_mode & 0o777 == 0o640


def test_yaml_params_of_a_pass_without_params(raster_copy: Path) -> None:
    assert yaml_params(raster_copy, "cull") == {}
    with pytest.raises(KeyError):
        yaml_params(raster_copy, "missing")
