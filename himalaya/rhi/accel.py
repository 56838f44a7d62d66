"""Acceleration structures: BLAS from triangle geometries, TLAS from instances.

Builds run on the device (``vkCmdBuildAccelerationStructuresKHR``) through
``ctx.commands.immediate``. Bottom levels are built in batches that share one scratch
buffer (each build's region aligned to ``minAccelerationStructureScratchOffsetAlignment``)
and are then compacted: their compacted sizes are read from a query pool and each is
copied into a right-sized structure, the original destroyed.

Synchronization (every build is one-time work, so its barriers are global and broad):
before a build, all earlier writes (uploads of its inputs, BLAS builds a TLAS refers
to) are made visible to the build stage; between a build and the compaction queries and
copies, and after the last write, ACCELERATION_STRUCTURE_WRITE -> ACCELERATION_STRUCTURE_READ
at the build and ray-tracing shader stages, so later traces and TLAS builds need nothing
more.

Structures are destroyed explicitly (``destroy()``), once the GPU no longer uses them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.accel_instances import INSTANCE_DTYPE, instance_flags, pack_instances
from himalaya.rhi.accel_structs import (
    AccelLimits,
    AccelProcs,
    BuildInput,
    TriangleGeometry,
    align_up,
    instances_input,
    query_limits,
    triangles_input,
)
from himalaya.rhi.barriers import BarrierBatch, MemoryBarrier
from himalaya.rhi.handles import BufferHandle
from himalaya.rhi.transfer import upload_buffer

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

__all__ = [
    "INSTANCE_DTYPE",
    "AccelBuilder",
    "AccelerationStructure",
    "TlasInstance",
    "TriangleGeometry",
    "pack_instances",
]

MiB = 1024 * 1024
DEFAULT_SCRATCH_BUDGET = 256 * MiB
INSTANCE_ALIGNMENT = 16  # instance data's device address

_STORAGE_USAGE = vk.VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_STORAGE_BIT_KHR
_SCRATCH_USAGE = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
_INSTANCE_USAGE = (
    vk.VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR
    | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
)
_BOTTOM = vk.VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR
_TOP = vk.VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR
_FAST_TRACE = vk.VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR
_FAST_BUILD = vk.VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_BUILD_BIT_KHR
_ALLOW_COMPACTION = vk.VK_BUILD_ACCELERATION_STRUCTURE_ALLOW_COMPACTION_BIT_KHR
_LEVEL_NAME = {_BOTTOM: "bottom", _TOP: "top"}


class AccelerationStructure:
    """A built BLAS or TLAS. ``vk`` is the ``VkAccelerationStructureKHR`` (what an
    ``acceleration_structure`` descriptor takes), ``address`` its device address (what a
    TLAS instance refers to), ``size`` its storage in bytes and ``build_size`` the size
    it had before compaction (equal when it was not compacted)."""

    __slots__ = ("_owner", "address", "buffer", "build_size", "level", "name", "size", "vk")

    def __init__(
        self, owner: AccelBuilder, name: str, level: int, handle: Any,
        buffer: BufferHandle, size: int, address: int,
    ) -> None:
        self._owner = owner
        self.name = name
        self.level = _LEVEL_NAME[level]
        self.vk: Any = handle
        self.buffer = buffer
        self.size = size
        self.build_size = size
        self.address = address

    @property
    def alive(self) -> bool:
        return self.vk is not None

    def destroy(self) -> None:
        """Destroy now: the caller makes sure no GPU work still uses it. Idempotent."""
        self._owner.destroy(self)

    def __repr__(self) -> str:
        state = f"{self.size} bytes" if self.alive else "destroyed"
        return f"AccelerationStructure('{self.name}', {self.level}, {state})"


@dataclass(frozen=True)
class TlasInstance:
    """One TLAS instance; ``transform`` maps object to world (column vectors, 4x4 or 3x4)."""

    blas: AccelerationStructure
    transform: np.ndarray = field(default_factory=lambda: np.eye(4))
    custom_index: int = 0
    mask: int = 0xFF
    sbt_offset: int = 0
    flags: int | str | tuple[str, ...] = 0


def _instances_array(instances: Iterable[TlasInstance]) -> np.ndarray:
    items = list(instances)
    for inst in items:
        if not inst.blas.alive:
            raise ValueError(f"TLAS instance refers to destroyed {inst.blas.name!r}")
    if not items:
        return np.zeros(0, INSTANCE_DTYPE)
    return pack_instances(
        np.stack([np.asarray(i.transform, np.float64)[:3, :4] for i in items]),
        np.array([i.blas.address for i in items], np.uint64),
        np.array([i.custom_index for i in items]),
        np.array([i.mask for i in items]),
        np.array([i.sbt_offset for i in items]),
        np.array([instance_flags(i.flags) for i in items]),
    )


@dataclass
class _Pending:
    """A build in flight: its input, destination and scratch region."""

    input: BuildInput
    target: AccelerationStructure
    scratch_size: int
    scratch_offset: int = 0


class AccelBuilder:
    """Builds, compacts and destroys acceleration structures on one context."""

    def __init__(self, ctx: Context, *, scratch_budget: int = DEFAULT_SCRATCH_BUDGET) -> None:
        if not ctx.caps.ray_tracing:
            raise RuntimeError("acceleration structures need ray tracing, which this device lacks")
        self.ctx = ctx
        self.device = ctx.device
        self.procs = AccelProcs(ctx.device)
        self.limits: AccelLimits = query_limits(ctx.physical_device)
        self.scratch_budget = scratch_budget
        self._address_info = vk.ffi.new("VkAccelerationStructureDeviceAddressInfoKHR*")
        self._address_info.sType = (
            vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_DEVICE_ADDRESS_INFO_KHR
        )
        as_read, as_write = "ACCELERATION_STRUCTURE_READ_KHR", "ACCELERATION_STRUCTURE_WRITE_KHR"
        build = "ACCELERATION_STRUCTURE_BUILD_KHR"
        self._before_build = BarrierBatch(memory=[MemoryBarrier(
            "ALL_COMMANDS", "MEMORY_WRITE", build, ("SHADER_READ", as_read, as_write))])
        # one barrier after every build or copy serves the compaction queries and copies
        # (build stage) as well as later TLAS builds and traces
        self._built = BarrierBatch(memory=[MemoryBarrier(
            build, as_write, (build, "RAY_TRACING_SHADER_KHR"), as_read)])

    # -- public API ----------------------------------------------------------------------

    def build_blas(
        self, geometries: Sequence[TriangleGeometry], name: str = "blas", *,
        compact: bool = True, fast_build: bool = False,
    ) -> AccelerationStructure:
        return self.build_blases([geometries], [name], compact=compact, fast_build=fast_build)[0]

    def build_blases(
        self, meshes: Sequence[Sequence[TriangleGeometry]], names: Sequence[str] | None = None,
        *, compact: bool = True, fast_build: bool = False,
    ) -> list[AccelerationStructure]:
        """One BLAS per entry of ``meshes``, one geometry per ``TriangleGeometry``."""
        names = list(names) if names is not None else [f"blas{i}" for i in range(len(meshes))]
        if len(names) != len(meshes):
            raise ValueError(f"{len(meshes)} meshes but {len(names)} names")
        flags = (_FAST_BUILD if fast_build else _FAST_TRACE) | (_ALLOW_COMPACTION if compact else 0)
        out: list[AccelerationStructure] = []
        batch: list[tuple[BuildInput, str, int, int]] = []
        scratch_used = 0
        for geometries, name in zip(meshes, names, strict=True):
            if len(geometries) > self.limits.max_geometry_count:
                raise ValueError(f"{name}: {len(geometries)} geometries exceed the device limit")
            build_input = triangles_input(geometries, flags)
            size, scratch = build_input.sizes(self.device, self.procs)
            scratch = align_up(scratch, self.limits.scratch_alignment)
            if batch and scratch_used + scratch > self.scratch_budget:
                out += self._build_bottom_batch(batch, compact)
                batch, scratch_used = [], 0
            batch.append((build_input, name, size, scratch))
            scratch_used += scratch
        if batch:
            out += self._build_bottom_batch(batch, compact)
        return out

    def build_tlas(
        self, instances: np.ndarray | Iterable[TlasInstance], name: str = "tlas", *,
        fast_build: bool = False,
    ) -> AccelerationStructure:
        """A TLAS over ``INSTANCE_DTYPE`` records (see ``pack_instances``) or TlasInstances."""
        records = (
            np.ascontiguousarray(instances)
            if isinstance(instances, np.ndarray) else _instances_array(instances)
        )
        if records.dtype != INSTANCE_DTYPE:
            raise TypeError(f"TLAS instances must have INSTANCE_DTYPE, got {records.dtype}")
        n = len(records)
        if n > self.limits.max_instance_count:
            raise ValueError(f"{name}: {n} instances exceed the device limit")
        res = self.ctx.resources
        pad = INSTANCE_ALIGNMENT
        # build input only: the TLAS keeps no reference to it once built
        instance_buffer = res.create_buffer(
            f"{name}.instances", max(records.nbytes, INSTANCE_DTYPE.itemsize) + pad,
            _INSTANCE_USAGE, "device")
        try:
            buf = res.buffer(instance_buffer)
            start = align_up(buf.address, pad) - buf.address
            if n:
                upload_buffer(self.ctx, instance_buffer, records.view(np.uint8), start)
            build_input = instances_input(buf.address + start, n,
                                          _FAST_BUILD if fast_build else _FAST_TRACE)
            size, scratch = build_input.sizes(self.device, self.procs)
            tlas = self._create(name, _TOP, size)
            try:
                self._record_builds([_Pending(build_input, tlas, scratch)], compact_pool=None)
            except BaseException:
                self.destroy(tlas)
                raise
            return tlas
        finally:
            res.destroy(instance_buffer)

    def destroy(self, accel: AccelerationStructure) -> None:
        if accel.vk is None:
            return
        self.procs.destroy(self.device, accel.vk, vk.ffi.NULL)
        self.ctx.resources.destroy(accel.buffer)
        accel.vk = None
        accel.address = 0

    # -- internals -----------------------------------------------------------------------

    def _create(self, name: str, level: int, size: int) -> AccelerationStructure:
        res = self.ctx.resources
        buffer = res.create_buffer(f"{name}.storage", size, _STORAGE_USAGE, "device")
        try:
            info = vk.ffi.new("VkAccelerationStructureCreateInfoKHR*")
            info.sType = vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_CREATE_INFO_KHR
            info.buffer = res.buffer(buffer).vk
            info.offset = 0
            info.size = size
            info.type = level
            out = vk.ffi.new("VkAccelerationStructureKHR*")
            vk.check(self.procs.create(self.device, info, vk.ffi.NULL, out),
                     "vkCreateAccelerationStructureKHR")
        except BaseException:
            res.destroy(buffer)
            raise
        handle = out[0]
        self._address_info.accelerationStructure = handle
        address = int(self.procs.device_address(self.device, self._address_info))
        self.ctx.debug.set_name(handle, vk.VK_OBJECT_TYPE_ACCELERATION_STRUCTURE_KHR, name)
        return AccelerationStructure(self, name, level, handle, buffer, size, address)

    def _build_bottom_batch(
        self, batch: list[tuple[BuildInput, str, int, int]], compact: bool
    ) -> list[AccelerationStructure]:
        pending: list[_Pending] = []
        try:
            for build_input, name, size, scratch in batch:
                pending.append(_Pending(build_input, self._create(name, _BOTTOM, size), scratch))
            if not compact:
                self._record_builds(pending, compact_pool=None)
                return [p.target for p in pending]
            pool = self._query_pool(len(pending))
            try:
                self._record_builds(pending, compact_pool=pool)
                compacted = self._query_results(pool, len(pending))
            finally:
                vk.lib.vkDestroyQueryPool(self.device, pool, vk.ffi.NULL)
            return self._compact([p.target for p in pending], compacted)
        except BaseException:
            for p in pending:
                self.destroy(p.target)
            raise

    def _record_builds(self, pending: list[_Pending], compact_pool: Any) -> None:
        """Build every pending structure in one command; with ``compact_pool``, also
        write their compacted sizes to its queries 0..n-1."""
        ffi = vk.ffi
        alignment = self.limits.scratch_alignment
        total = 0
        for p in pending:
            p.scratch_offset = total
            total = align_up(total + p.scratch_size, alignment)
        res = self.ctx.resources
        scratch = res.create_buffer("accel.scratch", max(total, 4) + alignment,
                                    _SCRATCH_USAGE, "device")
        try:
            base = align_up(res.buffer(scratch).address, alignment)
            n = len(pending)
            infos = ffi.new("VkAccelerationStructureBuildGeometryInfoKHR[]", n)
            for i, p in enumerate(pending):
                p.input.fill_info(infos[i])
                infos[i].dstAccelerationStructure = p.target.vk
                infos[i].scratchData.deviceAddress = base + p.scratch_offset
            ranges = ffi.new("VkAccelerationStructureBuildRangeInfoKHR*[]",
                             [p.input.ranges for p in pending])
            handles = ffi.new("VkAccelerationStructureKHR[]", [p.target.vk for p in pending])

            def record(cmd: Any) -> None:
                self._before_build.record(cmd)
                self.procs.cmd_build(cmd, n, infos, ranges)
                self._built.record(cmd)
                if compact_pool is not None:
                    self.procs.cmd_write_properties(
                        cmd, n, handles,
                        vk.VK_QUERY_TYPE_ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR,
                        compact_pool, 0)

            self.ctx.commands.immediate(record)
        finally:
            res.destroy(scratch)

    def _query_pool(self, count: int) -> Any:
        info = vk.ffi.new("VkQueryPoolCreateInfo*")
        info.sType = vk.VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO
        info.queryType = vk.VK_QUERY_TYPE_ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR
        info.queryCount = count
        out = vk.ffi.new("VkQueryPool*")
        vk.check(vk.lib.vkCreateQueryPool(self.device, info, vk.ffi.NULL, out),
                 "vkCreateQueryPool")
        vk.lib.vkResetQueryPool(self.device, out[0], 0, count)  # hostQueryReset is enabled
        return out[0]

    def _query_results(self, pool: Any, count: int) -> list[int]:
        data = vk.ffi.new("uint64_t[]", count)
        flags = vk.VK_QUERY_RESULT_64_BIT | vk.VK_QUERY_RESULT_WAIT_BIT
        vk.check(vk.lib.vkGetQueryPoolResults(
            self.device, pool, 0, count, 8 * count, data, 8, flags), "vkGetQueryPoolResults")
        return [int(v) for v in data]

    def _compact(
        self, originals: list[AccelerationStructure], sizes: list[int]
    ) -> list[AccelerationStructure]:
        """Copy each original into a structure of its compacted size. One whose reported
        size would not fit its original is kept as it is; an equal size is still copied
        (lavapipe reports those), so every driver runs the same path."""
        ffi = vk.ffi
        out = list(originals)
        copied = [i for i, (a, s) in enumerate(zip(originals, sizes, strict=True))
                  if 0 < s <= a.size]
        if not copied:
            return out
        copies = ffi.new("VkCopyAccelerationStructureInfoKHR[]", len(copied))
        targets: list[AccelerationStructure] = []
        try:
            for j, i in enumerate(copied):
                target = self._create(originals[i].name, _BOTTOM, sizes[i])
                target.build_size = originals[i].size
                targets.append(target)
                c = copies[j]
                c.sType = vk.VK_STRUCTURE_TYPE_COPY_ACCELERATION_STRUCTURE_INFO_KHR
                c.src = originals[i].vk
                c.dst = target.vk
                c.mode = vk.VK_COPY_ACCELERATION_STRUCTURE_MODE_COMPACT_KHR

            def record(cmd: Any) -> None:
                for j in range(len(copied)):
                    self.procs.cmd_copy(cmd, ffi.addressof(copies, j))
                self._built.record(cmd)

            self.ctx.commands.immediate(record)
        except BaseException:
            for t in targets:
                self.destroy(t)
            raise
        for i, target in zip(copied, targets, strict=True):
            self.destroy(originals[i])
            out[i] = target
        return out
