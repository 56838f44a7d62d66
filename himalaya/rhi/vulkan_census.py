"""Live Vulkan objects by type, counted where the API is called: every create, allocate,
destroy and free that goes through ``himalaya.rhi.vk`` or the ``vulkan`` package. The
RHI's own registry sees only what the RHI tracks; a leak usually lives in what nobody
tracks. Used by ``himalaya bench soak``; it relies on the ``vulkan`` package keeping its
cffi library as the module attribute ``lib``.
"""

from __future__ import annotations

import re
import threading
from collections import Counter
from collections.abc import Callable
from typing import Any

_TRACKED = ("vkCreate", "vkDestroy", "vkAllocate", "vkFree", "vkResetDescriptorPool")
_HANDLE_TYPE = re.compile(r"Vk(\w+?)_T\b")


def _tracked(name: str) -> bool:
    return name.startswith(_TRACKED)


class _CountingLib:
    """Stands in for the cffi library: creation and destruction entry points come back
    wrapped, everything else is the library's own (cached on the instance, so a frame's
    hundreds of calls cost one attribute lookup each, as before)."""

    def __init__(self, raw: Any, wrap: Callable[[str, Any], Any]) -> None:
        self._raw = raw
        self._wrap = wrap

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._raw, name)
        if _tracked(name):
            value = self._wrap(name, value)
        setattr(self, name, value)
        return value


class VulkanCensus:
    """Live Vulkan objects by type, from the calls that make and end them.

    Installed before the context is created and removed after it is destroyed. The
    wrappers are cffi callbacks of the same C type, so the ``vulkan`` package's argument
    conversion and the RHI's raw calls both take them as they took the originals.
    Objects a pool owns (command buffers, descriptor sets) end with their pool or its
    reset. Handles made outside (GLFW's surface, swapchain images) are not counted.
    """

    def __init__(self) -> None:
        self._live: dict[int, str] = {}
        self._parent: dict[int, int] = {}  # pooled object -> its pool
        self._children: dict[int, set[int]] = {}
        self._lock = threading.Lock()
        self._patches: list[tuple[Any, str, Any]] = []
        self.errors: list[str] = []  # bookkeeping that failed (never raised into C)

    def counts(self) -> dict[str, int]:
        with self._lock:
            return dict(sorted(Counter(self._live.values()).items()))

    def __enter__(self) -> VulkanCensus:
        import vulkan
        import vulkan._vulkan as package

        from himalaya.rhi import vk

        if isinstance(vk.lib, _CountingLib):
            raise RuntimeError("a VulkanCensus is already installed")
        proxy = _CountingLib(vk.lib, self._wrap)
        for module in (package, vulkan, vk):
            self._patch(module, "lib", proxy)
        for name in ("device_proc", "instance_proc"):
            self._patch(vk, name, self._wrap_proc(getattr(vk, name)))
        return self

    def __exit__(self, *exc: object) -> None:
        while self._patches:
            owner, name, value = self._patches.pop()
            setattr(owner, name, value)

    def _patch(self, owner: Any, name: str, value: Any) -> None:
        self._patches.append((owner, name, getattr(owner, name)))
        setattr(owner, name, value)

    def _wrap_proc(self, proc: Callable[[Any, str], Any]) -> Callable[[Any, str], Any]:
        def wrapped(handle: Any, name: str) -> Any:
            fn = proc(handle, name)
            return self._wrap(name, fn) if _tracked(name) else fn

        return wrapped

    def _wrap(self, name: str, fn: Any) -> Any:
        from himalaya.rhi import vk

        def call(*args: Any) -> Any:
            result = fn(*args)
            try:
                with self._lock:
                    self._record(name, args, result)
            except Exception as exc:  # a C caller cannot take a Python exception
                self.errors.append(f"{name}: {exc!r}")
            return result

        return vk.ffi.callback(vk.ffi.typeof(fn), call)

    def _record(self, name: str, args: tuple[Any, ...], result: Any) -> None:
        from himalaya.rhi import vk

        ffi = vk.ffi
        if isinstance(result, int) and result != vk.VK_SUCCESS:
            return  # failed (or, for a free, not this pool's): nothing changed

        def key(handle: Any) -> int:
            return int(ffi.cast("uintptr_t", handle))

        if name.startswith("vkCreate"):
            # vkCreate*Pipelines make createInfoCount of them; every other one makes one
            count = int(args[-4]) if name.endswith(("Pipelines", "PipelinesKHR")) else 1
            self._add(args[-1], count, None)
        elif name in ("vkAllocateCommandBuffers", "vkAllocateDescriptorSets"):
            info = args[1]
            if name == "vkAllocateCommandBuffers":
                self._add(args[-1], info.commandBufferCount, key(info.commandPool))
            else:
                self._add(args[-1], info.descriptorSetCount, key(info.descriptorPool))
        elif name.startswith("vkAllocate"):
            self._add(args[-1], 1, None)
        elif name in ("vkDestroyInstance", "vkDestroyDevice"):
            self._drop(key(args[0]))
        elif name.startswith("vkDestroy"):
            self._drop(key(args[1]))
        elif name in ("vkFreeCommandBuffers", "vkFreeDescriptorSets"):
            for i in range(int(args[2])):
                self._drop(key(args[3][i]))
        elif name.startswith("vkFree"):
            self._drop(key(args[1]))
        elif name == "vkResetDescriptorPool":
            for child in self._children.pop(key(args[1]), set()):
                self._live.pop(child, None)
                self._parent.pop(child, None)

    def _add(self, out: Any, count: int, pool: int | None) -> None:
        from himalaya.rhi import vk

        ffi = vk.ffi
        match = _HANDLE_TYPE.search(ffi.typeof(out).item.cname)
        kind = match.group(1) if match else ffi.typeof(out).item.cname
        for i in range(count):
            handle = int(ffi.cast("uintptr_t", out[i]))
            if handle:
                self._live[handle] = kind
                if pool is not None:
                    self._parent[handle] = pool
                    self._children.setdefault(pool, set()).add(handle)

    def _drop(self, handle: int) -> None:
        if not handle:
            return  # destroying VK_NULL_HANDLE is allowed and does nothing
        self._live.pop(handle, None)
        pool = self._parent.pop(handle, None)
        if pool is not None:
            self._children.get(pool, set()).discard(handle)
        for child in self._children.pop(handle, set()):
            self._live.pop(child, None)
            self._parent.pop(child, None)
