"""The GPU scene as acceleration structures: one BLAS per mesh, one TLAS over the
instances, and the geometry-info records hit shaders read (shaders/common/rt_scene.glsl).

A mesh gets one BLAS for its single-sided primitives and one for its double-sided ones
(most meshes need only one of them), and a scene instance one TLAS instance per BLAS of
its mesh. Single-sided geometry is seen from its front only, as a rasterizer culls it:
rays are traced with gl_RayFlagsCullBackFacingTrianglesEXT, and TLAS instances of
double-sided BLASes carry the facing-cull-disable flag.

Indexing: TLAS instance k has ``instanceCustomIndex`` = the index of its first
geometry-info record, and geometry g of its BLAS (primitive order, empty primitives left
out) is record ``custom + g``. A hit shader reads
``geometry_infos[gl_InstanceCustomIndexEXT + gl_GeometryIndexEXT]`` and never needs the
SBT to tell geometries apart: one hit group serves them all (traces pass an SBT record
stride of 0).

Geometry of MASK and BLEND materials is built non-opaque, so any-hit shaders run on it
(alpha test, stochastic transparency); everything else is opaque and skips them.
Instances carry no flip-facing flag: a triangle counter-clockwise from the ray origin is
front-facing, as glTF wants, and ray tracing decides facing in object space, so
mirroring transforms need no flag either.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.accel import AccelBuilder, AccelerationStructure, TriangleGeometry
from himalaya.rhi.accel_instances import MAX_CUSTOM_INDEX, instance_flags, pack_instances
from himalaya.rhi.handles import BufferHandle
from himalaya.rhi.transfer import upload_buffer
from himalaya.scene.gpu.layout import ALPHA_MODES, VERTEX

if TYPE_CHECKING:
    from himalaya.rhi.context import Context
    from himalaya.scene.gpu.build import SceneArrays
    from himalaya.scene.scene_data import SceneData

log = logging.getLogger("himalaya.scene")

GEOMETRY_INFO = np.dtype({
    "names": ["vertex_address", "index_address", "first_index", "vertex_offset",
              "material", "instance"],
    "formats": ["<u8", "<u8", "<u4", "<i4", "<u4", "<u4"],
    "offsets": [0, 8, 16, 20, 24, 28],
    "itemsize": 32,
})

# What the GpuScene's merged vertex and index buffers need beyond their raster usages.
GEOMETRY_USAGE = (
    vk.VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT
    | vk.VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR
)
_INFO_USAGE = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
_OPAQUE = ALPHA_MODES["OPAQUE"]
_TWO_SIDED = instance_flags("facing_cull_disable")


class SceneGeometry(Protocol):
    """What SceneAccel reads of a GpuScene."""

    scene: SceneData
    arrays: SceneArrays
    vertex_buffer: BufferHandle
    index_buffer: BufferHandle


@dataclass(frozen=True)
class _Primitive:
    first_index: int
    index_count: int
    vertex_offset: int
    material: int


BlasKey = tuple[int, bool]  # (mesh index, double-sided)


def _mesh_primitives(arrays: SceneArrays, scene: SceneData) -> dict[BlasKey, list[_Primitive]]:
    """Per mesh and sidedness, its drawn primitives in primitive order (taken from the
    draw records of its first instance: primitives of one mesh are laid out in order)."""
    draws = arrays.draws
    if len(draws) == 0:
        return {}
    order = np.lexsort((draws["first_index"], draws["instance"]))
    by_instance = draws[order]
    instances, starts = np.unique(by_instance["instance"], return_index=True)
    ends = np.append(starts[1:], len(by_instance))
    double_sided = arrays.materials["double_sided"] != 0
    seen: set[int] = set()
    groups: dict[BlasKey, list[_Primitive]] = {}
    for inst, start, end in zip(instances, starts, ends, strict=True):
        mesh = scene.instances[int(inst)].mesh
        if mesh in seen:
            continue
        seen.add(mesh)
        for d in by_instance[start:end]:
            if d["index_count"] < 3:
                continue
            key = (mesh, bool(double_sided[d["material"]]))
            groups.setdefault(key, []).append(_Primitive(
                int(d["first_index"]), int(d["index_count"]), int(d["vertex_offset"]),
                int(d["material"])))
    return dict(sorted(groups.items()))


def _check_usage(ctx: Context, handle: BufferHandle, what: str) -> int:
    buf = ctx.resources.buffer(handle)
    if buf.usage & GEOMETRY_USAGE != GEOMETRY_USAGE:
        raise ValueError(
            f"{what} buffer '{buf.name}' lacks SHADER_DEVICE_ADDRESS and "
            "ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR usage: create it with "
            "himalaya.scene.gpu.accel.GEOMETRY_USAGE when ray tracing is available")
    return buf.address


@dataclass
class SceneAccel:
    builder: AccelBuilder
    blases: dict[BlasKey, AccelerationStructure]  # (mesh, double-sided) -> BLAS
    tlas: AccelerationStructure
    records: np.ndarray  # GEOMETRY_INFO, as uploaded
    geometry_info: BufferHandle  # the records as a storage buffer
    tlas_instances: np.ndarray  # TLAS instance (gl_InstanceID) -> scene instance index

    @classmethod
    def build(cls, ctx: Context, gpu_scene: SceneGeometry, *, compact: bool = True,
              static_only: bool = False) -> SceneAccel:
        """``static_only``: without the instances marked dynamic (a bake's view)."""
        arrays, scene = gpu_scene.arrays, gpu_scene.scene
        vertex_address = _check_usage(ctx, gpu_scene.vertex_buffer, "vertex")
        index_address = _check_usage(ctx, gpu_scene.index_buffer, "index")
        groups = _mesh_primitives(arrays, scene)
        alpha_modes = arrays.materials["alpha_mode"]
        indices = arrays.indices

        keys = list(groups)
        geometries = [
            [TriangleGeometry(
                vertex_address=vertex_address,
                vertex_stride=VERTEX.itemsize,
                max_vertex=p.vertex_offset + int(
                    indices[p.first_index:p.first_index + p.index_count].max()),
                index_address=index_address,
                first_index=p.first_index,
                triangle_count=p.index_count // 3,
                vertex_offset=p.vertex_offset,
                opaque=bool(alpha_modes[p.material] == _OPAQUE),
            ) for p in groups[key]]
            for key in keys
        ]
        builder = AccelBuilder(ctx)
        names = [f"{scene.meshes[m].name or f'mesh{m}'}{'.two_sided' if two else ''}"
                 for m, two in keys]
        built = builder.build_blases(geometries, names, compact=compact)
        blases = dict(zip(keys, built, strict=True))
        try:
            return cls._build_top(ctx, builder, blases, groups, scene,
                                  vertex_address, index_address, static_only)
        except BaseException:
            for blas in blases.values():
                blas.destroy()
            raise

    @classmethod
    def _build_top(
        cls, ctx: Context, builder: AccelBuilder, blases: dict[BlasKey, AccelerationStructure],
        groups: dict[BlasKey, list[_Primitive]], scene: SceneData,
        vertex_address: int, index_address: int, static_only: bool = False,
    ) -> SceneAccel:
        kept, transforms, addresses, customs, flags, rows = [], [], [], [], [], []
        first = 0
        for i, inst in enumerate(scene.instances):
            keys = [k for k in ((inst.mesh, False), (inst.mesh, True)) if k in groups]
            transform = np.asarray(inst.transform, np.float64)
            if not keys or (static_only and inst.dynamic):
                continue
            if not np.isfinite(transform).all():
                log.warning("instance %d (%s) has a non-finite transform: not ray traced",
                            i, inst.name)
                continue
            for key in keys:
                prims = groups[key]
                if first + len(prims) - 1 > MAX_CUSTOM_INDEX:
                    raise ValueError("more geometry records than a 24-bit custom index reaches")
                kept.append(i)
                transforms.append(transform)
                addresses.append(blases[key].address)
                customs.append(first)
                flags.append(_TWO_SIDED if key[1] else 0)
                rows += [(vertex_address, index_address, p.first_index, p.vertex_offset,
                          p.material, i) for p in prims]
                first += len(prims)
        records = np.array(rows, GEOMETRY_INFO) if rows else np.zeros(0, GEOMETRY_INFO)
        instances = pack_instances(
            np.array(transforms).reshape(-1, 4, 4), np.array(addresses, np.uint64),
            np.array(customs, np.int64), flags=np.array(flags, np.int64))
        res = ctx.resources
        info = res.create_buffer("scene.geometry_info", max(records.nbytes, GEOMETRY_INFO.itemsize),
                                 _INFO_USAGE, "device")
        try:
            if len(records):
                upload_buffer(ctx, info, records.view(np.uint8))
            tlas = builder.build_tlas(instances, "scene.tlas")
        except BaseException:
            res.destroy(info)
            raise
        return cls(builder, blases, tlas, records, info, np.array(kept, np.uint32))

    @property
    def geometry_info_address(self) -> int:
        """Device address of the records, for shaders that take them by buffer reference."""
        return self.builder.ctx.resources.buffer(self.geometry_info).address

    def stats(self) -> dict[str, int]:
        """Counts and bytes; ``instances`` counts TLAS instances (a scene instance whose
        mesh mixes single- and double-sided primitives has two)."""
        return {
            "blases": len(self.blases),
            "instances": len(self.tlas_instances),
            "geometries": len(self.records),
            "blas_bytes": sum(b.size for b in self.blases.values()),
            "blas_build_bytes": sum(b.build_size for b in self.blases.values()),
            "tlas_bytes": self.tlas.size,
        }

    def destroy(self) -> None:
        """Once the GPU no longer traces against it."""
        self.tlas.destroy()
        for blas in self.blases.values():
            blas.destroy()
        self.blases.clear()
        if self.geometry_info is not None:
            self.builder.ctx.resources.destroy(self.geometry_info)
            self.geometry_info = None  # type: ignore[assignment]


__all__ = ["GEOMETRY_INFO", "GEOMETRY_USAGE", "SceneAccel", "SceneGeometry"]
