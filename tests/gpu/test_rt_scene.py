"""SceneAccel over a small procedural scene, traced and compared with numpy.

The closest-hit shader reads its geometry-info record (set 2) and fetches the hit
triangle through the record's device addresses, so a wrong record layout, index
scheme, first index or vertex offset shows up as a wrong hit position or id. The
scene has an opaque box, a MASK sphere instanced twice, a two-primitive mesh with the
default material, and a mesh without triangles whose instance comes first (so TLAS
instance and scene instance numbers differ).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from himalaya.rhi import vk
from himalaya.rhi.commands import upload_buffer
from himalaya.rhi.handles import BufferHandle
from himalaya.rhi.rt_pipeline import HitGroup, RayTracingDesc
from himalaya.scene import procedural
from himalaya.scene.gpu.accel import GEOMETRY_INFO, GEOMETRY_USAGE, SceneAccel
from himalaya.scene.gpu.build import SceneArrays, build_arrays
from himalaya.scene.scene_data import Instance, Material, Mesh, SceneData
from tests.gpu.test_rt_common import PUSH, TRACER_KINDS, Camera, Tracer, cast, closest

pytestmark = pytest.mark.gpu

DESC = RayTracingDesc(
    raygen="tests/rt_scene.rgen",
    miss=("tests/rt_scene.rmiss",),
    hit_groups=(HitGroup("tests/rt_scene.rchit", "tests/rt_scene.rahit"),),
    push_kinds=(*TRACER_KINDS, "storage_buffer"),
    push_constant_size=PUSH.itemsize,
    name="rt_scene",
)
CAMERA = Camera(origin=(0.0, 0.0, 6.0), centre=(0.0, 0.0, 5.0), half_extent=0.45)
# what the GpuScene's merged buffers need for ray tracing, on top of their raster usages
SCENE_USAGE = (
    vk.VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | vk.VK_BUFFER_USAGE_INDEX_BUFFER_BIT
    | vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
    | GEOMETRY_USAGE
)


def _translate(x: float, y: float, z: float, scale: float = 1.0,
               yaw_degrees: float = 0.0) -> np.ndarray:
    a = np.radians(yaw_degrees)
    m = np.eye(4)
    m[:3, :3] = scale * np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0],
                                  [-np.sin(a), 0, np.cos(a)]])
    m[:3, 3] = (x, y, z)
    return m


def _scene() -> SceneData:
    ball = procedural.uv_sphere(0.6, rings=6, segments=10, material=1)
    side = procedural.uv_sphere(0.3, rings=4, segments=8)
    side.positions = side.positions + np.float32([0.7, 0.0, 0.0])
    empty = procedural.box(0.2)
    empty.indices = np.zeros(0, np.uint32)
    return SceneData(
        meshes=[Mesh("empty", [empty]), Mesh("box", [procedural.box(1.0, material=0)]),
                Mesh("ball", [ball]), Mesh("pair", [procedural.box(0.5), side])],
        materials=[Material("red", base_color=(1, 0, 0, 1)),
                   Material("leaves", alpha_mode="MASK")],
        instances=[Instance(0, np.eye(4), "nothing"),
                   Instance(1, _translate(-1.3, 0.6, 0.0, yaw_degrees=30), "box"),
                   Instance(2, _translate(1.0, 0.7, 0.0), "ball"),
                   Instance(2, _translate(0.3, -1.1, -1.0, scale=0.7), "small ball"),
                   Instance(3, _translate(-1.2, -1.2, 0.5, yaw_degrees=-20), "pair")],
    )


@dataclass
class RtGpuScene:
    """The part of a GpuScene SceneAccel reads, with ray-tracing usages on the buffers."""

    scene: SceneData
    arrays: SceneArrays
    vertex_buffer: BufferHandle
    index_buffer: BufferHandle


def _upload(ctx: Any, name: str, data: np.ndarray, usage: int) -> BufferHandle:
    raw = np.ascontiguousarray(data).view(np.uint8).reshape(-1)
    if raw.size == 0:
        raw = np.zeros(16, np.uint8)  # as GpuScene does: an empty array still gets a buffer
    handle = ctx.resources.create_buffer(name, raw.size, usage)
    upload_buffer(ctx, handle, raw)
    return handle


@pytest.fixture(scope="module")
def rt_scene(vk_ctx: Any) -> Iterator[RtGpuScene]:
    if not vk_ctx.caps.ray_tracing:
        pytest.skip("no ray tracing on this device")
    scene = _scene()
    arrays = build_arrays(scene)
    gpu = RtGpuScene(scene, arrays,
                     _upload(vk_ctx, "rt.scene.vertices", arrays.vertices, SCENE_USAGE),
                     _upload(vk_ctx, "rt.scene.indices", arrays.indices, SCENE_USAGE))
    yield gpu
    vk_ctx.resources.destroy(gpu.vertex_buffer)
    vk_ctx.resources.destroy(gpu.index_buffer)


def _reference(scene: SceneData) -> dict[str, np.ndarray]:
    """World triangles straight from SceneData, with the ids the shader must report."""
    cols: dict[str, list[Any]] = {k: [] for k in
                                  ("tris", "instance", "tlas", "geometry", "prim", "material")}
    tlas = 0
    for i, inst in enumerate(scene.instances):
        prims = [p for p in scene.meshes[inst.mesh].primitives if len(p.indices) >= 3]
        if not prims:
            continue
        for g, p in enumerate(prims):
            world = p.positions @ inst.transform[:3, :3].T + inst.transform[:3, 3]
            tris = world[p.indices].reshape(-1, 3, 3)
            n = len(tris)
            cols["tris"].append(tris)
            cols["instance"] += [i] * n
            cols["tlas"] += [tlas] * n
            cols["geometry"] += [g] * n
            cols["prim"] += list(range(n))
            cols["material"] += [p.material if p.material >= 0 else len(scene.materials)] * n
        tlas += 1
    return {k: np.concatenate(v) if k == "tris" else np.array(v) for k, v in cols.items()}


def test_scene_accel_traces_like_numpy(vk_ctx: Any, rt_scene: RtGpuScene) -> None:
    accel = SceneAccel.build(vk_ctx, rt_scene)
    tracer = Tracer(vk_ctx, DESC)
    try:
        stats = accel.stats()
        assert stats["blases"] == 3 and stats["instances"] == 4 and stats["geometries"] == 5
        assert stats["blas_bytes"] <= stats["blas_build_bytes"]
        assert accel.records.dtype == GEOMETRY_INFO and GEOMETRY_INFO.itemsize == 32
        np.testing.assert_array_equal(accel.tlas_instances, [1, 2, 3, 4])
        position, record, ids = (o.reshape(-1, 4) for o in tracer.run(
            accel.tlas, CAMERA.push(), [vk_ctx.resources.buffer(accel.geometry_info)]))
    finally:
        tracer.destroy()
        accel.destroy()

    ref = _reference(rt_scene.scene)
    origins, dirs = CAMERA.rays()
    c = cast(origins, dirs, ref["tris"])
    best, best_t = closest(c)
    ok = ~c.near_edge
    assert ok.sum() > 0.8 * len(ok)
    assert np.array_equal(position[ok, 3] < 0, best[ok] < 0)
    h = ok & (best >= 0)
    k = best[h]
    assert len(np.unique(ref["instance"][k])) == 4, "every traced instance should be seen"
    np.testing.assert_allclose(position[h, 3], best_t[h], rtol=1e-5, atol=1e-5)
    # the position from fetched vertices is where the ray says the hit is
    np.testing.assert_allclose(position[h, :3], origins[h] + best_t[h, None] * dirs[h],
                               atol=1e-4)
    assert np.array_equal(record[h, 0], ref["material"][k])
    assert np.array_equal(record[h, 1], ref["instance"][k])
    assert np.array_equal(ids[h, 1], ref["tlas"][k])
    assert np.array_equal(ids[h, 2], ref["geometry"][k])
    assert np.array_equal(ids[h, 3], ref["prim"][k])
    rec = accel.records[record[h, 2].astype(int)]
    assert np.array_equal(rec["instance"], ref["instance"][k])
    assert np.array_equal(record[h, 3], rec["first_index"])

    # MASK geometry is not opaque: any-hit ran wherever it was the closest hit, and
    # never for rays that met opaque geometry only
    mask = np.array([m.alpha_mode == "MASK" for m in rt_scene.scene.materials] + [False])
    on_mask = mask[ref["material"][k]]
    assert on_mask.any() and (ids[h][on_mask, 0] >= 1).all()
    meets_mask = (np.isfinite(c.t) & mask[ref["material"]][None, :]).any(axis=1)
    assert (ids[ok & ~meets_mask, 0] == 0).all()


def test_scene_accel_needs_ray_tracing_usages(vk_ctx: Any, rt_scene: RtGpuScene) -> None:
    plain = _upload(vk_ctx, "rt.scene.plain", rt_scene.arrays.vertices,
                    vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT)
    try:
        bad = RtGpuScene(rt_scene.scene, rt_scene.arrays, plain, rt_scene.index_buffer)
        with pytest.raises(ValueError, match="ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY"):
            SceneAccel.build(vk_ctx, bad)
    finally:
        vk_ctx.resources.destroy(plain)


def test_scene_without_triangles_gets_an_empty_tlas(vk_ctx: Any,
                                                     rt_scene: RtGpuScene) -> None:
    scene = SceneData(meshes=[rt_scene.scene.meshes[0]], instances=[Instance(0, np.eye(4))])
    arrays = build_arrays(scene)
    gpu = RtGpuScene(scene, arrays,
                     _upload(vk_ctx, "rt.empty.vertices", arrays.vertices, SCENE_USAGE),
                     _upload(vk_ctx, "rt.empty.indices", arrays.indices, SCENE_USAGE))
    try:
        accel = SceneAccel.build(vk_ctx, gpu)
        assert accel.stats()["instances"] == 0 and not accel.blases and len(accel.records) == 0
        accel.destroy()
    finally:
        vk_ctx.resources.destroy(gpu.vertex_buffer)
        vk_ctx.resources.destroy(gpu.index_buffer)
