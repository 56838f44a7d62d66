"""Pass Params as generated std140 blocks: the headers are current, their offsets are what
the compiled shaders use, and a parameter change takes effect without re-recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.graph.pass_api import PassParams, knob
from himalaya.graph.registry import REGISTRY
from himalaya.graph.uniforms import block_size, fields, header_path, header_text, pack

ROOT = Path(__file__).resolve().parents[2]
UNIFORM = sorted(n for n in REGISTRY.names() if REGISTRY.get(n).uniform_params)


def test_some_passes_use_uniform_params():
    assert {"tonemap", "blend", "pattern", "downsample", "upsample", "ibl_brdf_lut",
            "ibl_to_cube", "ibl_prefilter", "triangle", "image_view"} <= set(UNIFORM)


@pytest.mark.parametrize("type_name", UNIFORM)
def test_header_is_current(type_name):
    path = header_path(ROOT / "shaders", type_name)
    assert path.read_text() == header_text(type_name, REGISTRY.get(type_name)), (
        f"{path} is out of date: run python -m himalaya.graph.uniforms")


def test_std140_layout_and_packing():
    from typing import Literal

    class P(PassParams):
        a: float = knob(1.5, "a")
        mode: Literal["x", "y", "z"] = knob("z", "mode")
        v: tuple[float, float, float] = knob((1.0, 2.0, 3.0), "v")
        on: bool = knob(True, "on")
        w: tuple[float, float] = knob((4.0, 5.0), "w")
        n: int = knob(-3, "n")

    got = [(f.name, f.glsl, f.offset) for f in fields(P)]
    assert got == [("a", "float", 0), ("mode", "uint", 4), ("v", "vec3", 16), ("on", "uint", 28),
                   ("w", "vec2", 32), ("n", "int", 40)]
    assert block_size(P) == 48
    data = pack(P())
    assert np.frombuffer(data[0:8], "<f4")[0] == 1.5 and np.frombuffer(data[4:8], "<u4")[0] == 2
    np.testing.assert_array_equal(np.frombuffer(data[16:28], "<f4"), [1, 2, 3])
    assert np.frombuffer(data[40:44], "<i4")[0] == -3


@pytest.mark.gpu
@pytest.mark.parametrize("type_name", ["tonemap", "pattern", "upsample", "ibl_prefilter",
                                       "image_view"])
def test_offsets_are_the_shaders(vk_ctx, type_name):
    import json
    import subprocess
    import tempfile

    from himalaya.rhi.reflection import tool

    shader = {"tonemap": "passes/tonemap.comp", "pattern": "examples/pattern.comp",
              "upsample": "post/upsample.comp", "ibl_prefilter": "ibl/prefilter.comp",
              "image_view": "ui/image_view.comp"}[type_name]
    spirv = vk_ctx.pipelines.shaders.compile(shader, {"PARAMS_BINDING": "9"}, "compute")
    with tempfile.NamedTemporaryFile(suffix=".spv") as f:
        f.write(spirv)
        f.flush()
        data = json.loads(subprocess.run([tool(), f.name, "--reflect"], capture_output=True,
                                         text=True, check=True).stdout)
    ubo = next(u for u in data["ubos"] if u["binding"] == 9)
    # in declaration order (optimized SPIR-V may have lost the member names)
    offsets = [m["offset"] for m in data["types"][ubo["type"]]["members"]]
    params = REGISTRY.get(type_name).Params
    assert offsets == [f.offset for f in fields(params)]
    assert ubo["block_size"] <= block_size(params)


@pytest.mark.gpu
def test_a_parameter_change_rewrites_the_block_without_recording(vk_ctx, monkeypatch):
    from himalaya.graph.executor import Executor
    from himalaya.graph.state import CompileOptions

    with Executor(vk_ctx, ROOT / "pipelines" / "examples" / "fan_in.yaml",
                  CompileOptions(viewport=(32, 16))) as ex:
        ex.render_frame()
        before = ex.readback("hdr")
        recorded = []
        monkeypatch.setattr(ex, "_record", lambda: recorded.append(1))
        rebuilds = ex.rebuilds
        ex.set_params("blend", weight_a=0.0)
        assert recorded == [] and ex.rebuilds == rebuilds
        ex.render_frame()
        after = ex.readback("hdr")
    assert before[..., 0].max() > 0.9
    np.testing.assert_allclose(after[..., 0], 0.0, atol=1e-6)  # red came from input a
    np.testing.assert_array_equal(after[..., 2], before[..., 2])
