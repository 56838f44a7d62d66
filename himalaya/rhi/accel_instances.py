"""TLAS instances as a numpy array laid out like ``VkAccelerationStructureInstanceKHR``.

The struct's two bitfield pairs (24-bit custom index + 8-bit mask, 24-bit SBT record
offset + 8-bit flags) are packed into one little-endian uint32 each, low field in the
low bits as the C ABI lays them out, so thousands of instances are written by numpy in
a few vectorized operations instead of cffi attribute stores.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from himalaya.rhi import vk

INSTANCE_DTYPE = np.dtype({
    "names": ["transform", "custom_index_mask", "sbt_offset_flags", "blas_address"],
    "formats": [("<f4", (3, 4)), "<u4", "<u4", "<u8"],
    "offsets": [0, 48, 52, 56],
    "itemsize": 64,
})

MAX_CUSTOM_INDEX = (1 << 24) - 1
MAX_SBT_OFFSET = (1 << 24) - 1

# Short names for VkGeometryInstanceFlagBitsKHR. Without flip_facing a triangle whose
# vertices appear counter-clockwise from the ray origin (right-handed, as glTF's front
# faces do from outside) is front-facing. The binding's
# VK_GEOMETRY_INSTANCE_TRIANGLE_FRONT_COUNTERCLOCKWISE_BIT_KHR is wrong (0x8, which is
# FORCE_NO_OPAQUE; the registry aliases it to FLIP_FACING, 0x2): never use it.
INSTANCE_FLAGS: dict[str, int] = {
    "facing_cull_disable": vk.VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR,
    "flip_facing": vk.VK_GEOMETRY_INSTANCE_TRIANGLE_FLIP_FACING_BIT_KHR,
    "force_opaque": vk.VK_GEOMETRY_INSTANCE_FORCE_OPAQUE_BIT_KHR,
    "force_no_opaque": vk.VK_GEOMETRY_INSTANCE_FORCE_NO_OPAQUE_BIT_KHR,
}


def instance_flags(names: int | str | Iterable[str]) -> int:
    """``"force_opaque"`` or ``["force_no_opaque", "facing_cull_disable"]`` -> flag bits."""
    if isinstance(names, int):
        return names
    if isinstance(names, str):
        names = [names]
    value = 0
    for n in names:
        try:
            value |= INSTANCE_FLAGS[n]
        except KeyError:
            raise ValueError(
                f"unknown instance flag '{n}' (known: {', '.join(INSTANCE_FLAGS)})"
            ) from None
    return value


def _column(values: int | np.ndarray, n: int, limit: int, what: str) -> np.ndarray:
    out = np.broadcast_to(np.asarray(values, dtype=np.int64), (n,))
    if n and (out.min() < 0 or out.max() > limit):
        raise ValueError(f"instance {what} must be in 0..{limit}")
    return out.astype(np.uint32)


def pack_instances(
    transforms: np.ndarray,
    blas_addresses: int | np.ndarray,
    custom_index: int | np.ndarray = 0,
    mask: int | np.ndarray = 0xFF,
    sbt_offset: int | np.ndarray = 0,
    flags: int | np.ndarray = 0,
) -> np.ndarray:
    """``INSTANCE_DTYPE`` records from (N, 4, 4) or (N, 3, 4) object-to-world matrices
    (column vectors, ``p' = M @ p``: Vulkan's 3x4 row-major layout is their top rows);
    the other arguments are scalars or length-N arrays."""
    m = np.asarray(transforms, dtype=np.float64)
    if m.ndim != 3 or m.shape[1:] not in ((4, 4), (3, 4)):
        raise ValueError(f"instance transforms must be (N, 4, 4) or (N, 3, 4), got {m.shape}")
    n = len(m)
    out = np.zeros(n, INSTANCE_DTYPE)
    out["transform"] = m[:, :3, :4]
    custom = _column(custom_index, n, MAX_CUSTOM_INDEX, "custom index")
    out["custom_index_mask"] = custom | (_column(mask, n, 0xFF, "mask") << np.uint32(24))
    offset = _column(sbt_offset, n, MAX_SBT_OFFSET, "SBT record offset")
    out["sbt_offset_flags"] = offset | (_column(flags, n, 0xFF, "flags") << np.uint32(24))
    out["blas_address"] = np.broadcast_to(np.asarray(blas_addresses, dtype=np.uint64), (n,))
    return out
