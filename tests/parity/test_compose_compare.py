"""The parity check without a GPU: how it composes the pipeline files, what the first-hit
passes declare, and how two first hits are compared."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.app.parity.compare import (
    NO_PRIMITIVE,
    FirstHit,
    MaterialFlags,
    compare_first_hits,
)
from himalaya.app.parity.compose import compose_path_tracer, compose_raster
from himalaya.graph.compiler import compile_plan
from himalaya.graph.errors import GraphError
from himalaya.graph.schema import load_pipeline, parse_pipeline
from himalaya.graph.state import CompileOptions

PIPELINES = Path(__file__).resolve().parents[2] / "pipelines"
FEATURES = frozenset({"directional_light", "alpha_mask", "transparent", "ray_tracing"})


def options(**settings) -> CompileOptions:
    return CompileOptions(viewport=(64, 48), features=FEATURES,
                          settings={"scene_draws": 4, **settings})


def resources(plan) -> dict:
    return {r.name: r for r in plan.resources}


def test_shipped_raster_pipeline_culls_nothing_new_and_has_no_surface_ids() -> None:
    plan = compile_plan(PIPELINES / "raster.yaml", options())
    assert "surface_ids" not in {p.type for p in plan.passes}
    assert "surface_ids" not in {c.type for c in plan.culled}


def test_composed_raster_pipeline_draws_surface_ids_single_sampled() -> None:
    doc, images = compose_raster(load_pipeline(PIPELINES / "raster.yaml"))
    plan = compile_plan(doc, options(msaa=4))
    res = resources(plan)
    ids = next(p for p in plan.passes if p.type == "surface_ids")
    wired = {s.slot: s.resource for s in ids.slots}
    assert wired["commands"] == "camera_draws"  # the draws the depth prepass draws
    assert res[images.surface].format == "rgba32ui" and res[images.surface].samples == 1
    assert res[images.albedo].format == "rgba16f" and res[images.normal].format == "rgba16f"
    assert res[wired["depth"]].format == "d32f" and res[wired["depth"]].samples == 1
    assert (images.depth, images.prepass_normal) == ("depth", "normal")  # depth_resolve's
    assert set(images.names) <= set(plan.outputs)
    # the user's passes are all still there
    assert {p.name for p in compile_plan(PIPELINES / "raster.yaml", options()).passes} <= {
        p.name for p in plan.passes}


def test_composed_path_tracer_writes_the_surface_aov_through_pixel_centres() -> None:
    doc, images = compose_path_tracer(load_pipeline(PIPELINES / "reference_pt.yaml"))
    params = doc.spec.passes["trace"].params
    assert params["surface_aov"] and not params["jitter"] and params["max_bounces"] == 0
    plan = compile_plan(doc, options())
    res = resources(plan)
    assert res[images.surface].format == "rgba32ui" and res[images.depth].format == "r32f"
    assert (images.normal, images.albedo) == ("normal", "albedo")
    assert images.prepass_normal is None


def test_the_path_tracer_declares_the_surface_aov_only_when_asked() -> None:
    from himalaya.passes.reference_pt import ReferencePathTracer

    def slots(**params) -> list[str]:
        p = ReferencePathTracer.Params(**params)
        return [s.name for s in ReferencePathTracer.declare(p, {})]

    assert "surface" not in slots() and "depth" not in slots()
    assert slots(surface_aov=True)[-2:] == ["surface", "depth"]
    assert "surface_aov" in ReferencePathTracer.Params.structural_fields()
    # an AOV asked for but left unwired is the usual clear error
    text = (PIPELINES / "reference_pt.yaml").read_text().replace(
        "params: {max_bounces: 8, rr_start: 3}", "params: {surface_aov: true}")
    with pytest.raises(GraphError, match="surface"):
        compile_plan(parse_pipeline(text, "pt.yaml"), options())


def test_compose_refuses_pipelines_it_cannot_check() -> None:
    doc = parse_pipeline("pipeline: p\npasses:\n  t: {type: tonemap, reads: {color: c}, "
                         "writes: {ldr: ldr}}\noutputs: [ldr]\n", "p.yaml")
    with pytest.raises(GraphError, match="depth_prepass"):
        compose_raster(doc)
    with pytest.raises(GraphError, match="reference_pt"):
        compose_path_tracer(doc)


# -- comparison ----------------------------------------------------------------------------

H, W = 24, 32
PLAIN = MaterialFlags(blend=np.array([False, False, True, False]),
                      normal_mapped=np.array([False, True, False, False]))


def hits(material: int = 0) -> FirstHit:
    """Two quads side by side (instance 1 and 2, two triangles each) on a background."""
    surface = np.zeros((H, W, 4), np.uint32)
    surface[4:20, 2:14] = (1, material, 0, 0)
    surface[4:20, 16:30] = (2, material, 6, 0)
    surface[4:20, 16:30, 3][np.triu(np.ones((16, 14), bool))] = 1
    hit = surface[..., 0] > 0
    depth = np.where(hit, 0.25, 0.0).astype(np.float32)
    normal = np.zeros((H, W, 3), np.float32)
    normal[hit] = (0.0, 0.0, 1.0)
    albedo = np.ones((H, W, 4), np.float32)
    albedo[hit, :3] = (0.8, 0.2, 0.1)
    return FirstHit(surface, depth, normal, albedo, prepass_normal=normal.copy())


def test_identical_first_hits_agree_everywhere_but_edges() -> None:
    report = compare_first_hits(hits(), hits(), PLAIN)
    assert report.failures() == []
    assert all(c.compared > 0 for c in report.checks.values())
    assert not report.interior[4, 2] and not report.interior[3, 5]  # edges
    assert report.interior[10, 8] and report.interior[0, 0]
    image = report.mismatch_image()
    assert image.dtype == np.uint8 and image.shape[0] == H
    assert image.shape[1] == 9 * W + 8 * 2  # two albedos and seven checks


def test_a_missing_primitive_is_a_coverage_failure() -> None:
    pt = hits()
    pt.surface[pt.surface[..., 0] == 2] = 0
    report = compare_first_hits(hits(), pt, PLAIN)
    assert [f.split(":")[0] for f in report.failures()] == [
        "coverage", "instance 1 primitive at index 6"]
    mismatch = report.checks["coverage"].mismatch
    assert mismatch[10, 20] and not mismatch[10, 8]
    assert (report.mismatch_image()[10, 2 * (W + 2) + 20] == (255, 30, 30)).all()


@pytest.mark.parametrize(("edit", "check"), [
    (lambda h: h.surface[..., 1].__setitem__(h.surface[..., 0] == 2, 3), "surface"),
    (lambda h: h.surface[..., 3].__setitem__(h.surface[..., 0] == 2, 1), "triangle"),
    (lambda h: h.depth.__imul__(1.01), "depth"),
    (lambda h: h.normal.__setitem__(h.surface[..., 0] > 0, (0.0, 0.3, 0.95)), "normal"),
    (lambda h: h.albedo.__setitem__((slice(None), slice(None), 1), 0.5), "albedo"),
])
def test_each_kind_of_disagreement_is_named(edit, check: str) -> None:
    pt = hits()
    edit(pt)
    failed = {f.split(":")[0] for f in compare_first_hits(hits(), pt, PLAIN).failures()}
    assert check in failed
    assert "coverage" not in failed


def test_the_prepass_normal_is_not_compared_on_normal_maps() -> None:
    raster = hits(material=1)
    raster.prepass_normal[...] = (1.0, 0.0, 0.0)  # mip-filtered normal map: anything
    report = compare_first_hits(raster, hits(material=1), PLAIN)
    assert report.checks["prepass normal"].compared == 0 and report.failures() == []
    raster = hits()
    raster.prepass_normal[...] = (1.0, 0.0, 0.0)
    assert compare_first_hits(raster, hits(), PLAIN).failures()[0].startswith("prepass normal")


def test_partly_transparent_blending_is_not_compared_and_opaque_blending_is() -> None:
    raster, pt = hits(material=2), hits(material=2)
    pt.surface[::2] = 0  # the tracer went through on every other row
    raster.albedo[..., 3] = 0.5
    report = compare_first_hits(raster, pt, PLAIN)
    assert report.failures() == [] and report.stochastic.sum() > 0
    raster.albedo[..., 3] = 1.0
    assert "coverage" in {f.split(":")[0] for f in compare_first_hits(raster, pt, PLAIN).failures()}
    # blending draws no depth: the prepass's depth and normal are not compared there
    raster = hits(material=2)
    raster.depth[...] = 0.0
    report = compare_first_hits(raster, hits(material=2), PLAIN)
    assert report.checks["depth"].compared == 0 and report.failures() == []


def test_a_device_without_triangle_ids_skips_that_check() -> None:
    raster = hits()
    raster.surface[..., 3][raster.surface[..., 0] > 0] = NO_PRIMITIVE
    report = compare_first_hits(raster, hits(), PLAIN)
    assert report.checks["triangle"].compared == 0 and report.failures() == []


def test_a_small_part_gone_missing_fails_though_the_image_mostly_agrees() -> None:
    def big(with_part: bool) -> FirstHit:
        surface = np.zeros((128, 128, 4), np.uint32)
        surface[8:120, 8:120] = (1, 0, 0, 0)
        if with_part:
            surface[60:70, 60:70] = (2, 0, 42, 0)
        hit = surface[..., 0] > 0
        return FirstHit(surface, np.where(hit, 0.5, 0.0).astype(np.float32),
                        np.dstack([np.zeros_like(hit), np.zeros_like(hit), hit]).astype(
                            np.float32), np.ones((128, 128, 4), np.float32))

    pt = big(False)
    pt.surface[60:70, 60:70] = (1, 0, 0, 0)  # the tracer sees the big quad through it
    report = compare_first_hits(big(True), pt, PLAIN)
    assert report.checks["surface"].agreement > 0.99
    assert report.failures() == ["instance 1 primitive at index 42: 0.0 % of 64 pixels agree"]
    assert compare_first_hits(big(True), big(True), PLAIN).failures() == []


def test_material_ids_past_the_table_are_an_error() -> None:
    raster = hits(material=7)
    with pytest.raises(IndexError):
        compare_first_hits(raster, hits(), PLAIN)
