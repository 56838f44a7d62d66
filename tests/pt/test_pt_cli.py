"""The path tracer from the command line, and its refusal on a device without RT."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from himalaya.app.cli import main
from himalaya.graph.compiler import compile_plan
from himalaya.graph.errors import GraphError
from himalaya.graph.state import CompileOptions

PT = Path(__file__).resolve().parents[2] / "pipelines" / "reference_pt.yaml"


def test_refused_without_ray_tracing():
    with pytest.raises(GraphError) as info:
        compile_plan(PT, CompileOptions(viewport=(32, 32)))
    assert "output 'ldr' is not produced" in str(info.value)
    assert "the device has no ray-tracing support" in str(info.value)


@pytest.fixture
def shared_ctx(vk_ctx, monkeypatch):
    from contextlib import nullcontext

    from himalaya.app import headless

    monkeypatch.setattr(headless, "open_context", lambda: nullcontext(vk_ctx))
    return vk_ctx


@pytest.mark.gpu
def test_render_spp_exr_and_denoise(shared_ctx, capsys, tmp_path):
    from himalaya.app.image_io import read_exr

    exr = tmp_path / "pt.exr"
    assert main(["render", "--pipeline", str(PT), "--spp", "4", "--size", "32x24",
                 "--output", str(exr)]) == 0
    out = capsys.readouterr().out
    assert "4 samples per pixel, 0 NaN/Inf samples rejected" in out
    radiance = read_exr(exr)
    assert radiance.shape == (24, 32, 3) and np.isfinite(radiance).all()
    pytest.importorskip("pyoidn")  # the GPU machines cannot carry its wheel
    png = tmp_path / "pt.png"
    assert main(["render", "--pipeline", str(PT), "--spp", "4", "--size", "32x24",
                 "--denoise", "--output", str(png), "--set", "trace.clamp=50"]) == 0
    out = capsys.readouterr().out
    assert "clamped to 50.0" in out and png.stat().st_size > 0


@pytest.mark.gpu
def test_bench_pt_json(shared_ctx, capsys):
    assert main(["bench", "pt", "--size", "16x16", "--frames", "2", "--warmup", "1",
                 "--max-bounces", "2", "--format", "json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert {"mpaths_per_s", "width", "height", "max_bounces"} <= set(result)
    assert result["width"] == 16 and result["max_bounces"] == 2
    assert result["mpaths_per_s"] > 0


@pytest.mark.gpu
def test_bench_readback_json(shared_ctx, capsys):
    assert main(["bench", "readback", "--size", "16x16", "--repeat", "1", "--format",
                 "json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert (result["width"], result["height"]) == (16, 16)
    for key in ("blocking_ms", "read_later_request_ms", "read_later_pickup_ms"):
        assert result[key] > 0, key


def test_bench_readback_refuses_a_pipeline_without_a_path_tracer(capsys):
    raster = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
    assert main(["bench", "readback", "--pipeline", str(raster), "--size", "16x16"]) == 2
    assert "has no path-tracing pass" in capsys.readouterr().err
