"""A ``VkPipelineCache`` persisted in ``$XDG_CACHE_HOME/himalaya/pipeline_cache.bin``.

The file is written and verified by ``cache_files`` (a header seal: only the driver reads
the data, through us), since drivers trust the blob they are given and a damaged one can
crash them rather than be refused. The data is then only fed to the driver when its own
header (VkPipelineCacheHeaderVersionOne) names this device: vendor, device id and
pipeline-cache UUID.
"""

from __future__ import annotations

import logging
import struct
from pathlib import Path
from typing import Any

from himalaya.rhi import vk
from himalaya.rhi.cache_files import cache_root, read_verified, write_atomic
from himalaya.rhi.caps import Caps

log = logging.getLogger("himalaya.vulkan")

_HEADER = struct.Struct("<IIII16s")


def default_path() -> Path:
    return cache_root("pipeline_cache.bin")


def header_matches(data: bytes, caps: Caps) -> bool:
    if len(data) < _HEADER.size:
        return False
    size, version, vendor, device, uuid = _HEADER.unpack_from(data)
    return (
        size >= _HEADER.size
        and version == vk.VK_PIPELINE_CACHE_HEADER_VERSION_ONE
        and vendor == caps.vendor_id
        and device == caps.device_id
        and uuid == caps.pipeline_cache_uuid
    )


class PersistentPipelineCache:
    def __init__(self, device: Any, caps: Caps, path: Path | None = None) -> None:
        self.device = device
        self.path = path or default_path()
        initial = b""
        data = read_verified(self.path)
        if data is not None and header_matches(data, caps):
            initial = data
        elif data is not None:
            log.info("ignoring pipeline cache %s: written for another device or driver", self.path)
        keep = vk.ffi.from_buffer(initial) if initial else vk.ffi.NULL
        info = vk.ffi.new("VkPipelineCacheCreateInfo*")
        info.sType = vk.VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO
        info.initialDataSize = len(initial)
        info.pInitialData = keep
        out = vk.ffi.new("VkPipelineCache*")
        vk.check(
            vk.lib.vkCreatePipelineCache(device, info, vk.ffi.NULL, out), "vkCreatePipelineCache"
        )
        self.handle = out[0]
        self.loaded_bytes = len(initial)

    def data(self) -> bytes:
        size = vk.ffi.new("size_t*")
        vk.check(
            vk.lib.vkGetPipelineCacheData(self.device, self.handle, size, vk.ffi.NULL),
            "vkGetPipelineCacheData",
        )
        buf = vk.ffi.new("char[]", size[0])
        result = vk.lib.vkGetPipelineCacheData(self.device, self.handle, size, buf)
        if result not in (vk.VK_SUCCESS, vk.VK_INCOMPLETE):
            vk.check(result, "vkGetPipelineCacheData")
        return bytes(vk.ffi.buffer(buf, size[0]))

    def save(self) -> None:
        try:
            write_atomic(self.path, self.data())
        except OSError as exc:
            log.warning("pipeline cache not saved to %s (%s)", self.path, exc)

    def destroy(self) -> None:
        if self.handle is not None:
            self.save()
            vk.lib.vkDestroyPipelineCache(self.device, self.handle, vk.ffi.NULL)
            self.handle = None
