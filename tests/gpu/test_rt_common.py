"""Shared pieces of the ray-tracing tests (a numpy ray caster, a pinhole camera, a harness
that traces into three storage images through a PassDescriptorSet), and the tests of the
host-side layouts: TLAS instance packing against the C struct, SBT region layout."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from himalaya.rhi import vk
from himalaya.rhi.accel_instances import INSTANCE_DTYPE, instance_flags, pack_instances
from himalaya.rhi.sbt import SbtLayout, SbtLimits

SIZE = 16
IMAGE_USAGE = vk.VK_IMAGE_USAGE_STORAGE_BIT | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
PUSH = np.dtype([
    ("origin", "<f4", 4), ("lower_left", "<f4", 4), ("du", "<f4", 4), ("dv", "<f4", 4),
    ("light", "<f4", 4), ("ray_flags", "<u4"), ("cull_mask", "<u4"), ("pad", "<u4", 2),
])
# set 2 of every test raygen shader: the TLAS, then three rgba32f output images
TRACER_KINDS = ("acceleration_structure", "storage_image", "storage_image", "storage_image")


# -- numpy reference -----------------------------------------------------------------------


@dataclass
class Camera:
    origin: tuple[float, float, float]
    centre: tuple[float, float, float]  # centre of the image plane
    half_extent: float  # half the image plane's side (square, axis-aligned in x and y)

    def push(self, light: Sequence[float] = (0, 0, 1), shadows: bool = False,
             ray_flags: int = 0, cull_mask: int = 0xFF) -> np.ndarray:
        p = np.zeros(1, PUSH)
        c, h = np.asarray(self.centre, np.float32), np.float32(self.half_extent)
        p["origin"][0, :3] = self.origin
        p["lower_left"][0, :3] = c - np.array([h, h, 0], np.float32)
        p["du"][0, :3] = (2 * h / SIZE, 0, 0)
        p["dv"][0, :3] = (0, 2 * h / SIZE, 0)
        p["light"][0] = (*light, 1.0 if shadows else 0.0)
        p["ray_flags"], p["cull_mask"] = ray_flags, cull_mask
        return p

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        """(SIZE*SIZE, 3) origins and unit directions, row y then column x, as the
        raygen shader computes them."""
        p = self.push()[0]
        y, x = np.mgrid[0:SIZE, 0:SIZE].astype(np.float64) + 0.5
        targets = (p["lower_left"][:3] + x[..., None] * p["du"][:3]
                   + y[..., None] * p["dv"][:3]).reshape(-1, 3)
        dirs = targets - p["origin"][:3]
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        return np.broadcast_to(p["origin"][:3].astype(np.float64), dirs.shape), dirs


@dataclass
class Casts:
    """Every ray against every triangle: t (inf where missed), barycentrics, and how
    close each ray passes to any edge it might hit (for skipping ambiguous rays)."""

    t: np.ndarray  # (R, T)
    u: np.ndarray
    v: np.ndarray
    near_edge: np.ndarray  # (R,) bool


def cast(origins: np.ndarray, dirs: np.ndarray, tris: np.ndarray,
         tmin: float = 0.0, tmax: float = 100.0, edge: float = 2e-4) -> Casts:
    """Möller-Trumbore in float64; ``tris`` is (T, 3, 3)."""
    o, d = origins[:, None, :], dirs[:, None, :]
    v0, e1, e2 = tris[None, :, 0], tris[None, :, 1] - tris[None, :, 0], \
        tris[None, :, 2] - tris[None, :, 0]
    p = np.cross(d, e2)
    det = np.sum(e1 * p, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(np.abs(det) > 1e-12, 1.0 / det, np.nan)
        s = o - v0
        u = np.sum(s * p, axis=-1) * inv
        q = np.cross(s, e1)
        v = np.sum(d * q, axis=-1) * inv
        t = np.sum(e2 * q, axis=-1) * inv
    in_range = np.isfinite(t) & (t > tmin) & (t < tmax)
    margin = np.minimum(np.minimum(u, v), 1.0 - u - v)
    hit = in_range & (margin >= 0.0)
    near = (in_range & (np.abs(margin) < edge)).any(axis=1)
    return Casts(np.where(hit, t, np.inf), u, v, near)


def closest(c: Casts, usable: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(R,) index of the closest hit triangle (-1: miss) and its t, among ``usable``."""
    t = c.t if usable is None else np.where(usable[None, :], c.t, np.inf)
    best = np.argmin(t, axis=1)
    best_t = t[np.arange(len(t)), best]
    return np.where(np.isfinite(best_t), best, -1), best_t


def quad(x0: float, x1: float, y0: float, y1: float, z: float) -> np.ndarray:
    """Four corners, counter-clockwise seen from +z; triangles (0,1,2) and (0,2,3)."""
    return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], np.float64)


QUAD_INDICES = np.array([0, 1, 2, 0, 2, 3], np.uint32)


def quad_triangles(corners: np.ndarray, transform: np.ndarray | None = None) -> np.ndarray:
    m = np.eye(4) if transform is None else transform
    world = corners @ m[:3, :3].T + m[:3, 3]
    return world[QUAD_INDICES].reshape(2, 3, 3)


# -- the GPU harness -----------------------------------------------------------------------


class Tracer:
    """Traces one ray per pixel into three rgba32f images bound, with the TLAS and any
    extra slots, through an ordinary set-2 descriptor set."""

    def __init__(self, ctx: Any, desc: Any) -> None:
        from himalaya.rhi.barriers import BarrierBatch, ImageBarrier
        from himalaya.rhi.desc import ImageDesc

        self.ctx = ctx
        self.kinds = desc.push_kinds
        assert self.kinds[:4] == TRACER_KINDS
        self.pipeline = ctx.pipelines.ray_tracing(desc)
        res = ctx.resources
        self.images = [res.create_image(f"rt_out{i}", ImageDesc("rgba32f", SIZE, SIZE,
                                                                usage=IMAGE_USAGE))
                       for i in range(3)]
        self.to_general = BarrierBatch(images=[
            ImageBarrier(res.image(h).vk, vk.VK_IMAGE_ASPECT_COLOR_BIT, "ALL_COMMANDS",
                         "NONE", "RAY_TRACING_SHADER_KHR", "SHADER_STORAGE_WRITE",
                         "UNDEFINED", "GENERAL")
            for h in self.images])

    def run(self, tlas: Any, push: np.ndarray, extra: Sequence[Any] = ()) -> list[np.ndarray]:
        from himalaya.rhi.commands import readback_image
        from himalaya.rhi.pass_descriptors import PassDescriptorSet
        from himalaya.rhi.push_constants import PushConstants

        ctx, p = self.ctx, self.pipeline
        res = ctx.resources
        sets = PassDescriptorSet(ctx, self.kinds,
                                 [tlas, *(res.image(h) for h in self.images), *extra])
        constants = PushConstants(p.layout, PUSH)
        constants.values[:] = push
        try:
            def record(cmd: Any) -> None:
                self.to_general.record(cmd)
                p.bind(cmd)
                ctx.descriptors.bind_standard_sets(cmd, p.bind_point, p.layout, 0)
                sets.push(cmd, p.bind_point, p.layout)
                constants.push(cmd)
                p.trace(cmd, SIZE, SIZE)

            ctx.commands.immediate(record)
            return [readback_image(ctx, h, "GENERAL") for h in self.images]
        finally:
            sets.destroy()

    def destroy(self) -> None:
        for h in self.images:
            self.ctx.resources.destroy(h)


# -- host-side layout tests ----------------------------------------------------------------


def test_instance_packing_matches_the_c_struct() -> None:
    m = np.arange(12, dtype=np.float64).reshape(3, 4) + 0.5
    packed = pack_instances(m[None], 0x123456789ABC, custom_index=0xABCDE, mask=0x5A,
                            sbt_offset=0x1234, flags=instance_flags(["force_opaque",
                                                                     "facing_cull_disable"]))
    s = vk.ffi.new("VkAccelerationStructureInstanceKHR*")
    for r in range(3):
        for c in range(4):
            s.transform.matrix[r][c] = m[r, c]
    s.instanceCustomIndex = 0xABCDE
    s.mask = 0x5A
    s.instanceShaderBindingTableRecordOffset = 0x1234
    s.flags = (vk.VK_GEOMETRY_INSTANCE_FORCE_OPAQUE_BIT_KHR
               | vk.VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR)
    s.accelerationStructureReference = 0x123456789ABC
    assert INSTANCE_DTYPE.itemsize == vk.ffi.sizeof("VkAccelerationStructureInstanceKHR")
    assert packed.tobytes() == bytes(vk.ffi.buffer(s))


def test_instance_packing_rejects_out_of_range_fields() -> None:
    with pytest.raises(ValueError, match="custom index"):
        pack_instances(np.eye(4)[None], 0, custom_index=1 << 24)
    with pytest.raises(ValueError, match="unknown instance flag"):
        instance_flags("opaque")
    assert instance_flags(["flip_facing", "force_no_opaque"]) == 0x2 | 0x8


def test_sbt_layout_aligns_records_and_regions() -> None:
    limits = SbtLimits(handle_size=32, handle_alignment=64, base_alignment=128,
                       max_stride=4096)
    layout = SbtLayout.create(limits, miss_count=2, hit_count=3)
    assert layout.stride == 64
    assert layout.miss_offset == 128 and layout.hit_offset == 256
    assert layout.record_offsets() == [0, 128, 192, 256, 320, 384]
    assert layout.size == 256 + 3 * 64
