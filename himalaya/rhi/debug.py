"""VK_EXT_debug_utils: validation messages into Python logging, object names, labels."""

from __future__ import annotations

import logging
from typing import Any

from himalaya.rhi import vk

log = logging.getLogger("himalaya.vulkan")

_SEVERITY_WARNING = vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT
_SEVERITY_ERROR = vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT
_ALL_TYPES = (
    vk.VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT
    | vk.VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT
    | vk.VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT
)


class ValidationLog:
    """Every WARNING/ERROR message the driver or validation layer reported."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.messages: list[str] = []

    @property
    def count(self) -> int:
        return len(self.messages)

    def clear(self) -> None:
        self.messages.clear()

    def record(self, severity: int, text: str) -> None:
        if severity & _SEVERITY_ERROR:
            log.error("%s", text)
            self.messages.append(f"ERROR: {text}")
        elif severity & _SEVERITY_WARNING:
            log.warning("%s", text)
            self.messages.append(f"WARNING: {text}")


class DebugMessenger:
    """A debug-utils messenger with its own cffi callback.

    The ``vulkan`` package routes ``pfnUserCallback`` through one module-global slot, so
    a second context would steal the first one's messages; building the create info with
    ``ffi`` directly gives every messenger its own callback, kept alive here.
    """

    def __init__(self, sink: ValidationLog) -> None:
        self.sink = sink
        self.handle: Any = None
        self._destroy_fn: Any = None
        self._instance: Any = None
        self._callback = vk.ffi.callback("PFN_vkDebugUtilsMessengerCallbackEXT", self._on_message)
        self.create_info = vk.ffi.new("VkDebugUtilsMessengerCreateInfoEXT*")
        self.create_info.sType = vk.VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT
        self.create_info.messageSeverity = _SEVERITY_WARNING | _SEVERITY_ERROR
        self.create_info.messageType = _ALL_TYPES
        self.create_info.pfnUserCallback = self._callback

    def _on_message(self, severity: int, types: int, data: Any, user: Any) -> int:
        try:
            ident = vk.ffi.string(data.pMessageIdName).decode() if data.pMessageIdName else ""
            text = vk.ffi.string(data.pMessage).decode(errors="replace") if data.pMessage else ""
            self.sink.record(severity, f"[{ident}] {text}" if ident else text)
        except Exception:  # an exception must never unwind into the driver
            log.exception("debug messenger callback failed")
        return vk.VK_FALSE

    def create(self, instance: Any) -> None:
        create = vk.instance_proc(instance, "vkCreateDebugUtilsMessengerEXT")
        self._destroy_fn = vk.instance_proc(instance, "vkDestroyDebugUtilsMessengerEXT")
        out = vk.ffi.new("VkDebugUtilsMessengerEXT*")
        vk.check(
            create(instance, self.create_info, vk.ffi.NULL, out), "vkCreateDebugUtilsMessengerEXT"
        )
        self.handle = out[0]
        self._instance = instance

    def destroy(self) -> None:
        if self.handle is not None:
            self._destroy_fn(self._instance, self.handle, vk.ffi.NULL)
            self.handle = None


class DebugUtils:
    """Object names and command-buffer labels; every call is a no-op without the extension."""

    def __init__(self, instance: Any, device: Any, available: bool) -> None:
        self.device = device
        self.available = available
        self._set_name: Any = None
        self._begin: Any = None
        self._end: Any = None
        # (label struct, its name string): both must outlive every recorded use
        self._labels: dict[tuple[str, tuple[float, ...]], tuple[Any, Any]] = {}
        self._name_info = vk.ffi.new("VkDebugUtilsObjectNameInfoEXT*")
        self._name_info.sType = vk.VK_STRUCTURE_TYPE_DEBUG_UTILS_OBJECT_NAME_INFO_EXT
        if available:
            self._set_name = vk.instance_proc(instance, "vkSetDebugUtilsObjectNameEXT")
            self._begin = vk.instance_proc(instance, "vkCmdBeginDebugUtilsLabelEXT")
            self._end = vk.instance_proc(instance, "vkCmdEndDebugUtilsLabelEXT")

    def set_name(self, handle: Any, object_type: int, name: str) -> None:
        if self._set_name is None or handle is None:
            return
        raw = name.encode()
        self._name_info.objectType = object_type
        self._name_info.objectHandle = int(vk.ffi.cast("uint64_t", handle))
        keep = vk.ffi.new("char[]", raw)
        self._name_info.pObjectName = keep
        self._set_name(self.device, self._name_info)
        self._name_info.pObjectName = vk.ffi.NULL

    def label(self, name: str, color: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)) -> Any:
        """A label struct built once per (name, color) and reused every frame."""
        key = (name, tuple(color))
        entry = self._labels.get(key)
        if entry is None:
            text = vk.ffi.new("char[]", name.encode())
            info = vk.ffi.new("VkDebugUtilsLabelEXT*")
            info.sType = vk.VK_STRUCTURE_TYPE_DEBUG_UTILS_LABEL_EXT
            info.pLabelName = text
            padded = (*tuple(color), 1.0, 1.0, 1.0, 1.0)[:4]
            for i in range(4):
                info.color[i] = padded[i]
            entry = self._labels[key] = (info, text)
        return entry[0]

    def begin_label(
        self, cmd: Any, name: str, color: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    ) -> None:
        if self._begin is not None:
            self._begin(cmd, self.label(name, color))

    def end_label(self, cmd: Any) -> None:
        if self._end is not None:
            self._end(cmd)
