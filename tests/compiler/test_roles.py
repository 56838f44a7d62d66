"""Roles: what an application may ask of a pass without knowing its type (the display
pass's HDR input, an accumulating renderer's images)."""

from __future__ import annotations

from pathlib import Path

from himalaya.graph.compiler import compile_plan
from himalaya.graph.state import CompileOptions

PIPELINES = Path(__file__).resolve().parents[2] / "pipelines"


def test_shipped_pipelines_name_their_display_and_path_tracer_by_role():
    raster = compile_plan(PIPELINES / "raster.yaml", CompileOptions())
    assert raster.role_resource("display_input") == "hdr"
    assert raster.role_resource("display") == "ldr"
    assert raster.pass_with_role("radiance") is None
    pt = compile_plan(PIPELINES / "reference_pt.yaml",
                      CompileOptions(features=frozenset({"ray_tracing"})))
    tracer = pt.pass_with_role("radiance")
    assert tracer is not None and tracer.type == "reference_pt"
    roles = dict(tracer.roles)
    assert set(roles) == {"radiance", "albedo", "normal"}
    assert pt.role_resource("display_input") is not None


def test_a_pipeline_without_the_role_has_none():
    plan = compile_plan(PIPELINES / "examples" / "triangle.yaml", CompileOptions())
    assert plan.pass_with_role("radiance") is None
