"""Acceleration structures and the ray-tracing pipeline against a numpy ray caster.

Scene: two quads of one BLAS. Geometry 0 (opaque) lies at z = 0, geometry 1 (not
opaque) behind it at z = -1, overlapping it in part. Both sit at non-zero first index
and vertex offset in buffers that start with junk, so ignoring either offset shows.
The any-hit shader counts its calls and ignores odd primitives (alpha-test style).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from himalaya.rhi import vk
from himalaya.rhi.accel import AccelBuilder, TlasInstance, TriangleGeometry
from himalaya.rhi.commands import upload_buffer
from himalaya.rhi.rt_pipeline import HitGroup, RayTracingDesc
from himalaya.scene.gpu.layout import VERTEX
from tests.gpu.test_rt_common import (
    PUSH,
    TRACER_KINDS,
    Camera,
    Tracer,
    cast,
    closest,
    quad,
    quad_triangles,
)

pytestmark = pytest.mark.gpu

DESC = RayTracingDesc(
    raygen="tests/rt_basic.rgen",
    miss=("tests/rt_basic.rmiss", "tests/rt_shadow.rmiss"),
    hit_groups=(HitGroup("tests/rt_basic.rchit", "tests/rt_alpha.rahit"),
                HitGroup("tests/rt_offset.rchit")),
    push_kinds=TRACER_KINDS,
    push_constant_size=PUSH.itemsize,
    name="rt_basic",
)
GEOMETRY_USAGE = (
    vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
    | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
    | vk.VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR
)
CORNERS = [quad(-1.3, 0.2, -1.1, 0.9, 0.0), quad(-0.45, 1.2, -0.8, 1.3, -1.0)]
OPAQUE = [True, False]
CAMERA = Camera(origin=(0.05, 0.03, 4.0), centre=(0.05, 0.03, 3.0), half_extent=0.36)
LIGHT = (-0.4, 0.1, 1.0)  # the front quad shadows part of the visible back quad


@dataclass
class Quads:
    builder: AccelBuilder
    geometries: list[TriangleGeometry]
    blas: Any  # compacted, shared by the tests
    tracer: Tracer


@pytest.fixture(scope="module")
def quads(vk_ctx: Any) -> Iterator[Quads]:
    if not vk_ctx.caps.ray_tracing:
        pytest.skip("no ray tracing on this device")
    res = vk_ctx.resources
    vertices = np.zeros(2 + 8, VERTEX)
    vertices["position"][:2] = [[50, 50, 1], [-50, 50, 1]]  # junk a dropped offset would hit
    vertices["position"][2:6], vertices["position"][6:] = CORNERS
    indices = np.concatenate([[0, 1, 0], np.tile([0, 1, 2, 0, 2, 3], 2)]).astype(np.uint32)
    vb = res.create_buffer("rt.vertices", vertices.nbytes, GEOMETRY_USAGE)
    ib = res.create_buffer("rt.indices", indices.nbytes, GEOMETRY_USAGE)
    upload_buffer(vk_ctx, vb, vertices.view(np.uint8))
    upload_buffer(vk_ctx, ib, indices.view(np.uint8))
    va, ia = res.buffer(vb).address, res.buffer(ib).address
    geometries = [
        TriangleGeometry(va, VERTEX.itemsize, max_vertex=5, index_address=ia, first_index=3,
                         triangle_count=2, vertex_offset=2, opaque=OPAQUE[0]),
        TriangleGeometry(va, VERTEX.itemsize, max_vertex=9, index_address=ia, first_index=9,
                         triangle_count=2, vertex_offset=6, opaque=OPAQUE[1]),
    ]
    tracer = Tracer(vk_ctx, DESC)
    builder = AccelBuilder(vk_ctx)
    blas = builder.build_blas(geometries, "quads")
    yield Quads(builder, geometries, blas, tracer)
    blas.destroy()
    tracer.destroy()
    res.destroy(vb)
    res.destroy(ib)


def _scene(transforms: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """World triangles of every instance, with their instance, geometry and primitive."""
    tris, inst, geom, prim = [], [], [], []
    for k, m in enumerate(transforms):
        for g, corners in enumerate(CORNERS):
            tris.append(quad_triangles(corners, m))
            inst += [k, k]
            geom += [g, g]
            prim += [0, 1]
    return np.concatenate(tris), np.array(inst), np.array(geom), np.array(prim)


def _trace(quads: Quads, instances: list[TlasInstance], push: np.ndarray) -> list[np.ndarray]:
    tlas = quads.builder.build_tlas(instances)
    try:
        return quads.tracer.run(tlas, push)
    finally:
        tlas.destroy()


def _check_primary(out: list[np.ndarray], transforms: list[np.ndarray], customs: list[int],
                   camera: Camera, transparent: np.ndarray) -> np.ndarray:
    """Compare hit, primitive, custom index, geometry, barycentrics and instance with
    numpy; ``transparent`` marks triangles the any-hit shader ignores. Returns the
    (SIZE*SIZE,) closest triangle per ray (-1: miss) and leaves out ambiguous rays."""
    tris, inst, geom, prim = _scene(transforms)
    origins, dirs = camera.rays()
    c = cast(origins, dirs, tris)
    best, best_t = closest(c, ~transparent)
    ok = ~c.near_edge
    assert ok.sum() > 0.8 * len(ok), "too many rays graze an edge: move the camera"
    hit, surface, extra = (o.reshape(-1, 4) for o in out)
    missed = best < 0
    assert np.array_equal(hit[ok, 0] < 0, missed[ok])
    h = ok & ~missed
    rows, cols = np.nonzero(h)[0], best[h]
    np.testing.assert_allclose(hit[h, 0], best_t[h], rtol=1e-5, atol=1e-5)
    assert np.array_equal(hit[h, 1], prim[cols])
    assert np.array_equal(hit[h, 2], np.array(customs)[inst[cols]])
    assert np.array_equal(hit[h, 3], geom[cols])
    assert np.array_equal(extra[h, 1], inst[cols])
    np.testing.assert_allclose(surface[h, 0], c.u[rows, cols], atol=1e-4)
    np.testing.assert_allclose(surface[h, 1], c.v[rows, cols], atol=1e-4)
    return np.where(ok, best, -2)


def test_primary_rays_shadows_and_any_hit(quads: Quads) -> None:
    identity = [np.eye(4)]
    light = LIGHT
    out = _trace(quads, [TlasInstance(quads.blas, custom_index=7)],
                 CAMERA.push(light=light, shadows=True))
    tris, _, geom, prim = _scene(identity)
    transparent = ~np.array(OPAQUE)[geom] & (prim == 1)
    best = _check_primary(out, identity, [7], CAMERA, transparent)
    hit, surface, extra = (o.reshape(-1, 4) for o in out)
    hits = best >= 0
    # counter-clockwise seen from the ray origin (glTF's front faces) is front-facing
    assert (surface[hits, 2] == 1).all()

    # any-hit: never for rays that meet opaque triangles only, at least once for rays
    # whose closest hit is on the non-opaque quad
    origins, dirs = CAMERA.rays()
    c = cast(origins, dirs, tris)
    meets = np.isfinite(c.t)
    opaque_only = (best != -2) & ~(meets & ~np.array(OPAQUE)[geom][None, :]).any(axis=1)
    assert (surface[opaque_only, 3] == 0).all()
    on_alpha = (best >= 0) & ~np.array(OPAQUE)[geom][np.maximum(best, 0)]
    assert on_alpha.any() and (surface[on_alpha, 3] >= 1).all()
    # rays through an ignored triangle with nothing behind it miss, after any-hit ran
    through = (best == -1) & (meets & transparent[None, :]).any(axis=1)
    assert through.any() and (surface[through, 3] >= 1).all()

    # shadow rays: every triangle occludes them (they are traced opaque)
    points = origins + hit[:, :1] * dirs
    direction = np.asarray(light) / np.linalg.norm(light)
    s = cast(points, np.broadcast_to(direction, points.shape), tris, tmin=1e-3)
    shadowed = np.isfinite(s.t).any(axis=1)
    check = hits & ~s.near_edge
    assert np.array_equal(extra[check, 0], shadowed[check].astype(np.float32))
    assert shadowed[check].any() and (~shadowed[check]).any()
    assert (extra[~hits & (best == -1), 0] == -1).all()


def test_instance_flags_switch_any_hit(quads: Quads) -> None:
    blas = quads.blas
    _, _, geom, prim = _scene([np.eye(4)])
    forced = _trace(quads, [TlasInstance(blas, flags="force_opaque")], CAMERA.push())
    best = _check_primary(forced, [np.eye(4)], [0], CAMERA, np.zeros(len(geom), bool))
    assert (forced[1].reshape(-1, 4)[best != -2, 3] == 0).all()

    no_opaque = _trace(quads, [TlasInstance(blas, flags="force_no_opaque")], CAMERA.push())
    best = _check_primary(no_opaque, [np.eye(4)], [0], CAMERA, prim == 1)
    surface = no_opaque[1].reshape(-1, 4)
    assert (surface[best >= 0, 3] >= 1).all()
    # the opaque quad's odd triangle is now alpha-tested away too
    assert not (no_opaque[0].reshape(-1, 4)[best >= 0, 1] == 1).any()


def test_facing_follows_the_flip_flag(quads: Quads) -> None:
    blas = quads.blas
    back_culled = CAMERA.push(ray_flags=0x10)  # gl_RayFlagsCullBackFacingTrianglesEXT
    kept = _trace(quads, [TlasInstance(blas, flags="force_opaque")], back_culled)
    assert (kept[0][..., 0] >= 0).sum() == (kept[1][..., 2] == 1).sum() > 0
    flipped = _trace(quads, [TlasInstance(blas, flags=("force_opaque", "flip_facing"))],
                     CAMERA.push())
    hit, surface = flipped[0].reshape(-1, 4), flipped[1].reshape(-1, 4)
    assert (hit[:, 0] >= 0).any() and (surface[hit[:, 0] >= 0, 2] == 0).all()
    culled = _trace(quads, [TlasInstance(blas, flags=("force_opaque", "flip_facing"))],
                    back_culled)
    assert (culled[0][..., 0] < 0).all()
    # facing_cull_disable keeps them despite the cull flag
    disabled = _trace(quads, [TlasInstance(
        blas, flags=("force_opaque", "flip_facing", "facing_cull_disable"))], back_culled)
    np.testing.assert_array_equal(disabled[0], flipped[0])


def test_instance_transforms_and_sbt_offsets(quads: Quads) -> None:
    translated = np.eye(4)
    translated[:3, 3] = (-1.4, 0.6, -0.5)
    a = np.radians(35.0)
    rotated = np.array([[np.cos(a), 0, np.sin(a), 1.3], [0, 1, 0, -1.2],
                        [-np.sin(a), 0, np.cos(a), 0.3], [0, 0, 0, 1]])
    mirrored = np.diag([-1.0, 1.0, 1.0, 1.0])
    mirrored[:3, 3] = (-1.2, -1.6, -2.0)
    transforms = [translated, rotated, mirrored]
    camera = Camera(origin=(0.0, 0.0, 5.0), centre=(0.0, 0.0, 4.0), half_extent=0.6)
    # the third instance's SBT record offset selects the second hit group
    instances = [TlasInstance(quads.blas, m, custom_index=c, sbt_offset=o, flags="force_opaque")
                 for m, c, o in zip(transforms, (3, 11, 20), (0, 0, 1), strict=True)]
    out = _trace(quads, instances, camera.push())
    best = _check_primary(out, transforms, [3, 11, 1020], camera, np.zeros(12, bool))
    tlas_instance = out[2].reshape(-1, 4)[:, 1]
    assert set(tlas_instance[best >= 0].astype(int)) == {0, 1, 2}
    # facing is decided in object space: the mirrored instance still shows front faces
    facing = out[1].reshape(-1, 4)[:, 2]
    assert (facing[best >= 0] == 1).all()


def test_compaction_shrinks_and_renders_the_same(quads: Quads) -> None:
    full = quads.builder.build_blas(quads.geometries, "full", compact=False)
    compact = quads.builder.build_blas(quads.geometries, "compact")
    try:
        assert full.size == full.build_size
        assert compact.size <= compact.build_size == full.size
        # a distinct, copied structure (lavapipe compacts to the same size)
        assert compact.buffer != full.buffer and compact.address != full.address
        push = CAMERA.push(light=LIGHT, shadows=True)
        a = _trace(quads, [TlasInstance(full, custom_index=5)], push)
        b = _trace(quads, [TlasInstance(compact, custom_index=5)], push)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
    finally:
        full.destroy()
        compact.destroy()
    assert not compact.alive and compact.address == 0
    compact.destroy()  # idempotent


def test_empty_tlas_misses_everywhere(quads: Quads) -> None:
    out = _trace(quads, [], CAMERA.push())
    assert (out[0][..., 0] == -1).all() and (out[1][..., 3] == 0).all()



def test_bottom_levels_split_into_scratch_batches(vk_ctx: Any, quads: Quads) -> None:
    tiny = AccelBuilder(vk_ctx, scratch_budget=1)  # every BLAS gets a batch of its own
    blases = tiny.build_blases([quads.geometries, quads.geometries[:1], quads.geometries[1:]],
                               ["both", "front", "back"])
    try:
        assert [b.name for b in blases] == ["both", "front", "back"]
        assert len({b.address for b in blases}) == 3
        out = _trace(quads, [TlasInstance(blases[1], custom_index=1),
                             TlasInstance(blases[2], custom_index=2, flags="force_opaque")],
                     CAMERA.push())
        seen = set(out[0][..., 2][out[0][..., 0] >= 0].astype(int))
        assert seen == {1, 2}
    finally:
        for b in blases:
            b.destroy()


def test_hot_reload_rewrites_the_sbt(vk_ctx: Any, quads: Quads, tmp_path: Path) -> None:
    miss = tmp_path / "rt_reload.rmiss"
    template = (
        "#version 460\n#extension GL_EXT_ray_tracing : require\n"
        "struct Primary {{ float t; int primitive; int custom; int geometry; vec2 bary;\n"
        "    uint front; uint any_hits; int instance; }};\n"
        "layout(location = 0) rayPayloadInEXT Primary hit;\n"
        "void main() {{ hit.t = {value}; }}\n"
    )
    miss.write_text(template.format(value="-3.0"))
    desc = dataclasses.replace(DESC, miss=(str(miss), DESC.miss[1]), name="rt_reload")
    tracer = Tracer(vk_ctx, desc)
    try:
        pipeline = tracer.pipeline
        assert vk_ctx.pipelines.ray_tracing(desc) is pipeline
        assert miss.resolve() in pipeline.sources
        tlas = quads.builder.build_tlas([])
        try:
            assert (tracer.run(tlas, CAMERA.push())[0][..., 0] == -3.0).all()
            miss.write_text(template.format(value="-4.0"))
            vk_ctx.shaders.on_change(miss)
            assert pipeline.stale
            original = pipeline.vk
            # (other tests may leave broken pipelines stale in the shared cache)
            errors = vk_ctx.pipelines.reload_stale()
            assert all(e.file != miss.resolve() for e in errors)
            assert pipeline.vk != original and not pipeline.stale
            assert (tracer.run(tlas, CAMERA.push())[0][..., 0] == -4.0).all()
        finally:
            tlas.destroy()
    finally:
        tracer.destroy()
