"""glslc compilation: errors with file:line, includes, the disk cache, invalidation,
and hot reload of pipelines built from a changed file."""

from __future__ import annotations

from pathlib import Path

import pytest

from himalaya.rhi.context import Context
from himalaya.rhi.shaders import ShaderCompileError, ShaderCompiler, parse_depfile

pytestmark = pytest.mark.gpu

COMPUTE = """#version 460
#include "util.glsl"
layout(local_size_x = 8) in;
layout(set = 2, binding = 0) buffer Out {{ float values[]; }};
void main() {{ values[gl_GlobalInvocationID.x] = {body}; }}
"""


@pytest.fixture
def root(tmp_path: Path) -> Path:
    shaders = tmp_path / "shaders"
    (shaders / "common").mkdir(parents=True)
    (shaders / "common" / "util.glsl").write_text("float twice(float x) { return 2.0 * x; }\n")
    (shaders / "fx").mkdir()
    (shaders / "fx" / "ok.comp").write_text(COMPUTE.format(body="twice(SCALE)"))
    return shaders


def _compiler(root: Path) -> ShaderCompiler:
    return ShaderCompiler(root, cache_dir=root.parent / "cache")


def test_compile_error_names_file_and_line(root: Path) -> None:
    (root / "fx" / "broken.comp").write_text(
        "#version 460\nlayout(local_size_x = 1) in;\n"
        "void main() {\n    float y = 1.0;\n    y = x;\n}\n"
    )
    with pytest.raises(ShaderCompileError) as err:
        _compiler(root).compile("fx/broken.comp")
    e = err.value
    assert e.file == (root / "fx" / "broken.comp").resolve()
    assert e.line == 5
    assert "undeclared identifier" in e.message
    assert str(e) == "shaders/fx/broken.comp:5: error: 'x' : undeclared identifier"


def test_error_in_include_names_the_included_file(root: Path) -> None:
    (root / "common" / "bad.glsl").write_text("float bad(float v) {\n    return w;\n}\n")
    (root / "fx" / "uses_bad.comp").write_text(
        '#version 460\n#include "bad.glsl"\nlayout(local_size_x = 1) in;\nvoid main() {}\n'
    )
    with pytest.raises(ShaderCompileError) as err:
        _compiler(root).compile("fx/uses_bad.comp")
    assert err.value.file == (root / "common" / "bad.glsl").resolve()
    assert err.value.line == 2
    assert str(err.value).startswith("shaders/common/bad.glsl:2: error:")


def test_includes_defines_and_dependencies(root: Path) -> None:
    c = _compiler(root)
    a = c.compile("fx/ok.comp", {"SCALE": "1.0"})
    b = c.compile(root / "fx" / "ok.comp", {"SCALE": "3.0"})
    assert a[:4] == b"\x03\x02\x23\x07"  # SPIR-V magic, little endian
    assert a != b
    assert c.dependencies("fx/ok.comp") == {
        (root / "fx" / "ok.comp").resolve(),
        (root / "common" / "util.glsl").resolve(),
    }
    with pytest.raises(ShaderCompileError, match="SCALE"):
        c.compile("fx/ok.comp")  # the define is required


def test_stage_inference(root: Path) -> None:
    (root / "fx" / "lib.glsl").write_text(
        "#version 460\nlayout(local_size_x = 1) in;\nvoid main() {}\n"
    )
    c = _compiler(root)
    with pytest.raises(ValueError, match="stage"):
        c.compile("fx/lib.glsl")
    assert c.compile("fx/lib.glsl", stage="comp")[:4] == b"\x03\x02\x23\x07"


def test_disk_cache_hit_skips_glslc(root: Path) -> None:
    first = _compiler(root)
    spirv = first.compile("fx/ok.comp", {"SCALE": "2.0"})
    assert first.glslc_runs == 1
    assert first.compile("fx/ok.comp", {"SCALE": "2.0"}) == spirv  # in-process cache
    assert first.glslc_runs == 1

    fresh = _compiler(root)
    assert fresh.compile("fx/ok.comp", {"SCALE": "2.0"}) == spirv
    assert fresh.glslc_runs == 0
    assert fresh.compile("fx/ok.comp", {"SCALE": "5.0"}) != spirv  # other defines: other entry
    assert fresh.glslc_runs == 1


def test_editing_an_include_invalidates(root: Path) -> None:
    c = _compiler(root)
    before = c.compile("fx/ok.comp", {"SCALE": "2.0"})
    (root / "common" / "util.glsl").write_text("float twice(float x) { return x + x + 1.0; }\n")

    fresh = _compiler(root)  # disk cache: the recorded include hash no longer matches
    after = fresh.compile("fx/ok.comp", {"SCALE": "2.0"})
    assert fresh.glslc_runs == 1 and after != before

    heard: list[set[Path]] = []
    c.add_reload_listener(heard.append)
    affected = c.on_change(root / "common" / "util.glsl")
    assert affected == {(root / "fx" / "ok.comp").resolve()}
    assert heard == [affected]
    assert c.compile("fx/ok.comp", {"SCALE": "2.0"}) == after
    assert c.on_change(root / "common" / "unrelated.glsl") == set()


def test_depfile_parsing() -> None:
    text = "out.spv: /a/b.comp /with\\ space/c.glsl \\\n /d/e.glsl\n"
    assert parse_depfile(text) == [Path("/a/b.comp"), Path("/with space/c.glsl"), Path("/d/e.glsl")]


def test_pipeline_hot_reload(vk_ctx: Context, tmp_path: Path) -> None:
    shader = tmp_path / "reload.comp"
    template = (
        "#version 460\nlayout(local_size_x = 8) in;\n"
        "layout(set = 2, binding = 0) buffer Out {{ float values[]; }};\n"
        "void main() {{ values[gl_GlobalInvocationID.x] = {body}; }}\n"
    )
    shader.write_text(template.format(body="1.0"))
    pipeline = vk_ctx.pipelines.compute(str(shader), push_kinds=("storage_buffer",))
    original = pipeline.vk

    shader.write_text(template.format(body="2.0"))
    vk_ctx.shaders.on_change(shader)
    assert pipeline.stale and pipeline in vk_ctx.pipelines.stale()
    assert vk_ctx.pipelines.reload_stale() == []
    assert not pipeline.stale and pipeline.vk != original

    # a broken edit keeps the working pipeline and reports the error
    working = pipeline.vk
    shader.write_text(template.format(body="undefined_thing"))
    vk_ctx.shaders.on_change(shader)
    errors = vk_ctx.pipelines.reload_stale()
    assert len(errors) == 1 and errors[0].line == 4 and "undefined_thing" in errors[0].message
    assert pipeline.vk == working and pipeline.stale
