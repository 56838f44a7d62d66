"""The command line as a user runs it: outputs, files, and exit status 2 on bad input."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from himalaya.app.cli import main

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "pipelines" / "examples"
ASSETS = Path(__file__).resolve().parents[3] / "shared" / "assets"


@pytest.fixture
def shared_ctx(vk_ctx, monkeypatch):
    """CLI commands render with the session's validated context instead of their own."""
    from contextlib import nullcontext

    from himalaya.app import headless

    monkeypatch.setattr(headless, "open_context", lambda: nullcontext(vk_ctx))
    return vk_ctx


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_graph_json_has_the_documented_keys(capsys):
    code, out, _ = run(capsys, "graph", str(EXAMPLES / "fan_in.yaml"), "--format", "json")
    assert code == 0
    plan = json.loads(out)
    assert {"name", "type", "level", "queue"} <= set(plan["passes"][0])
    assert {"name", "lifetime", "format", "size", "samples", "layers"} <= set(plan["resources"][0])
    assert {"before", "resource", "src_stage", "dst_stage", "src_access", "dst_access",
            "old_layout", "new_layout"} <= set(plan["barriers"][0])
    levels = {p["name"]: p["level"] for p in plan["passes"]}
    assert levels["gradient"] == levels["checker"] == 0


def test_graph_text_shows_culled_reasons(capsys, tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text((EXAMPLES / "fan_in.yaml").read_text().replace(
        "outputs: [ldr]", "  spare:\n    type: pattern\n    writes: {out: spare}\noutputs: [ldr]"))
    code, out, _ = run(capsys, "graph", str(f))
    assert code == 0
    assert "culled:" in out and "spare" in out and "output unused: nothing reads 'spare'" in out


def test_graph_with_scene_features(capsys):
    scene = ASSETS / "gltf" / "AlphaBlendModeTest" / "AlphaBlendModeTest.glb"
    if not scene.exists():
        pytest.skip(f"asset missing: {scene}")
    code, out, _ = run(capsys, "graph", str(EXAMPLES / "triangle.yaml"), "--scene", str(scene),
                       "--format", "json")
    assert code == 0
    assert {"alpha_mask", "transparent"} <= set(json.loads(out)["features"])


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz 'dot' not installed")
def test_dot_renders_with_graphviz(capsys, tmp_path):
    code, out, _ = run(capsys, "graph", str(EXAMPLES / "temporal.yaml"), "--format", "dot")
    assert code == 0
    svg = subprocess.run(["dot", "-Tsvg"], input=out, capture_output=True, text=True, check=True)
    assert "<svg" in svg.stdout and "accumulate" in svg.stdout


def test_bad_yaml_exits_2_naming_file_line_field(capsys, tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("pipeline: x\npasses:\n  a: {type: nope, writes: {out: x}}\noutputs: [x]\n")
    code, _, err = run(capsys, "graph", str(f))
    assert code == 2
    assert f"{f}:3: passes.a.type: unknown pass type 'nope'" in err
    assert "Traceback" not in err


def test_bad_yaml_in_a_process_has_no_traceback(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("pipeline: x\npasses: [\n")
    proc = subprocess.run([sys.executable, "-m", "himalaya.app.cli", "graph", str(f)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "YAML syntax error" in proc.stderr and "Traceback" not in proc.stderr


def test_unknown_feature_and_missing_scene_are_usage_errors(capsys, tmp_path):
    code, _, err = run(capsys, "graph", str(EXAMPLES / "triangle.yaml"), "--features", "sunn")
    assert code == 2 and "unknown feature 'sunn'" in err
    code, _, err = run(capsys, "graph", str(EXAMPLES / "triangle.yaml"),
                       "--scene", str(tmp_path / "none.glb"))
    assert code == 2 and "none.glb: file not found" in err


def test_bench_graph_json_keys(capsys):
    code, out, _ = run(capsys, "bench", "graph", str(EXAMPLES / "bench_25.yaml"),
                       "--format", "json", "--repeat", "3")
    assert code == 0
    result = json.loads(out)
    assert result["passes"] == 25
    assert result["compile_ms_median"] > 0 and result["cached_lookup_us_median"] > 0


@pytest.mark.gpu
def test_render_writes_png(shared_ctx, capsys, tmp_path):
    from PIL import Image

    out = tmp_path / "tri.png"
    code, text, _ = run(capsys, "render", "--pipeline", str(EXAMPLES / "triangle.yaml"),
                        "--output", str(out), "--size", "48x32", "--frames", "2")
    assert code == 0 and str(out) in text
    img = np.array(Image.open(out))
    assert img.shape == (32, 48, 3) and img.max() > 200


@pytest.mark.gpu
def test_render_npy_of_a_named_resource(shared_ctx, capsys, tmp_path):
    out = tmp_path / "hdr.npy"
    code, _, _ = run(capsys, "render", "--pipeline", str(EXAMPLES / "fan_in.yaml"),
                     "--output", str(out), "--size", "16x16", "--resource", "hdr",
                     "--set", "blend.weight_b=0.5")
    assert code == 0
    hdr = np.load(out)
    assert hdr.dtype == np.float32 and hdr.shape == (16, 16, 4)
    assert set(np.unique(hdr[..., 2])) == {0.0, 0.5}


@pytest.mark.gpu
def test_render_bad_param_exits_2(shared_ctx, capsys, tmp_path):
    code, _, err = run(capsys, "render", "--pipeline", str(EXAMPLES / "fan_in.yaml"),
                       "--output", str(tmp_path / "x.png"), "--set", "blend.weight_b=1000")
    assert code == 2 and "passes.blend.params.weight_b" in err


@pytest.mark.gpu
def test_view_without_display_renders_headless(shared_ctx, capsys, tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    shot = tmp_path / "view.png"
    code, out, _ = run(capsys, "view", "--size", "32x32", "--frames", "1",
                       "--screenshot", str(shot))
    assert code == 0 and shot.exists()
    assert "no display" in out and str(shot) in out


@pytest.mark.gpu
@pytest.mark.parametrize("name", ["triangle", "fan_in", "temporal", "async_overlap"])
def test_every_example_renders_through_the_cli(shared_ctx, capsys, tmp_path, name):
    out = tmp_path / f"{name}.png"
    code, _, _ = run(capsys, "render", "--pipeline", str(EXAMPLES / f"{name}.yaml"),
                     "--output", str(out), "--size", "24x16", "--frames", "3")
    assert code == 0 and out.stat().st_size > 0


@pytest.mark.gpu
def test_shader_error_exits_2_with_file_and_line(capsys, tmp_path, monkeypatch):
    shaders = tmp_path / "shaders"
    shutil.copytree(REPO / "shaders", shaders)
    tonemap = shaders / "passes" / "tonemap.comp"
    tonemap.write_text(tonemap.read_text().replace("vec3 c = sanitize", "vec3 c = sanitise"))
    monkeypatch.setenv("HIMALAYA_SHADER_DIR", str(shaders))
    code, _, err = run(capsys, "render", "--pipeline", str(EXAMPLES / "triangle.yaml"),
                       "--output", str(tmp_path / "x.png"), "--size", "8x8")
    assert code == 2
    assert "tonemap.comp:" in err and "sanitise" in err and "Traceback" not in err


@pytest.mark.gpu
@pytest.mark.parametrize("ui", [False, True])
def test_bench_frame_json_with_and_without_the_ui_overlay(shared_ctx, capsys, ui):
    argv = ["bench", "frame", "--size", "64x48", "--frames", "3", "--warmup", "1",
            "--format", "json", "--env", "none"] + (["--ui"] if ui else [])
    code, out, _ = run(capsys, *argv)
    result = json.loads(out)
    assert code == 0 and result["width"] == 64 and result["host_ms_median"] > 0
    assert ("viewer_ui" in result["gpu_ms"]) == ui
    assert "tonemap" in result["gpu_ms"]


def test_set_values_that_do_not_parse_are_usage_errors(capsys):
    pipeline = str(Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml")
    for value in ("tonemap.exposure=[1, 2", "tonemap.exposure=!!python/object:os.system x",
                  "tonemap.exposure={a: b"):
        code, _, err = run(capsys, "graph", pipeline, "--set", value)
        assert code == 2, err
        assert "--set tonemap.exposure=" in err and "not a value" in err, err
        assert "Traceback" not in err


def test_render_of_an_unknown_resource_is_a_usage_error(capsys, tmp_path):
    code, _, err = run(capsys, "render", "--size", "16x16", "--frames", "1",
                       "--resource", "nosuch", "--output", str(tmp_path / "x.npy"))
    assert code == 2 and "--resource nosuch: the plan has no such resource" in err, err


def test_graph_of_a_pipeline_with_imports_assumes_them(capsys):
    pipeline = str(Path(__file__).resolve().parents[2] / "pipelines" / "ibl_bake.yaml")
    code, out, err = run(capsys, "graph", pipeline, "--format", "json")
    assert code == 0, err
    assert "equirect (imported from the persistent store) assumed" in err
    plan = json.loads(out)
    assert any(p["name"] == "prefilter_1" for p in plan["passes"])


def test_an_unwritable_output_is_refused_before_rendering(capsys, tmp_path):
    (tmp_path / "file").write_text("")
    code, _, err = run(capsys, "render", "--size", "16x16", "--frames", "1",
                       "--output", str(tmp_path / "file" / "x.png"))
    assert code == 2 and "is a file, where a folder should be" in err, err
    code, _, err = run(capsys, "render", "--size", "16x16", "--output", str(tmp_path))
    assert code == 2 and "cannot write" in err, err


def test_version_names_the_package_and_the_vulkan_device(capsys):
    from importlib.metadata import version

    from himalaya.app.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"himalaya {version('himalaya')}"
    assert out[1].startswith("Vulkan 1.") and " driver " in out[1]
    assert out[2] in ("ray tracing: yes", "ray tracing: no")


def test_version_without_vulkan_still_prints_the_version(capsys, monkeypatch):
    from himalaya.app.cli import main
    from himalaya.rhi.context import Context

    def missing(*args, **kwargs):
        raise OSError("libvulkan.so.1: cannot open shared object file")

    monkeypatch.setattr(Context, "create", staticmethod(missing))
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("himalaya ")
    assert out[1] == "Vulkan: not available (libvulkan.so.1: cannot open shared object file)"


def test_a_list_of_overrides_reads_as_the_same_number_of_set_items():
    from himalaya.app.options import parse_override_list

    assert parse_override_list("gtao.enabled=false,gtao.radius=0.25,ao_filter.radius=1") == {
        "gtao": {"enabled": False, "radius": 0.25}, "ao_filter": {"radius": 1}}
