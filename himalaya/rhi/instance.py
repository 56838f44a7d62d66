"""Vulkan 1.3 instance creation: layers, validation features, debug messenger."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from himalaya.rhi import vk
from himalaya.rhi.debug import DebugMessenger, ValidationLog

log = logging.getLogger("himalaya.vulkan")

VALIDATION_LAYER = "VK_LAYER_KHRONOS_validation"
DEBUG_UTILS = "VK_EXT_debug_utils"
PORTABILITY = "VK_KHR_portability_enumeration"


@dataclass
class InstanceBundle:
    handle: Any
    messenger: DebugMessenger | None
    debug_utils: bool
    validation: ValidationLog


def create_instance(
    *,
    app_name: str,
    validation: bool,
    sync_validation: bool,
    extensions: Sequence[str] = (),
) -> InstanceBundle:
    layers_available = {p.layerName for p in vk.vkEnumerateInstanceLayerProperties()}
    ext_available = {e.extensionName for e in vk.vkEnumerateInstanceExtensionProperties(None)}

    if validation and VALIDATION_LAYER not in layers_available:
        log.warning("validation requested but %s is not installed", VALIDATION_LAYER)
        validation = False
    debug_utils = DEBUG_UTILS in ext_available

    missing = [e for e in extensions if e not in ext_available]
    if missing:
        raise RuntimeError(f"instance extensions not available: {', '.join(missing)}")
    enabled_ext = list(dict.fromkeys(extensions))
    if debug_utils:
        enabled_ext.append(DEBUG_UTILS)
    flags = 0
    if PORTABILITY in ext_available:
        enabled_ext.append(PORTABILITY)
        flags |= vk.VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR

    sink = ValidationLog(enabled=validation)
    messenger = DebugMessenger(sink) if debug_utils else None

    next_ptr: Any = vk.ffi.NULL
    if messenger is not None:
        # Chained into the create info, the messenger also sees instance creation itself.
        next_ptr = messenger.create_info
    if validation and sync_validation:
        enables = vk.ffi.new(
            "VkValidationFeatureEnableEXT[]",
            [vk.VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT],
        )
        features = vk.ffi.new("VkValidationFeaturesEXT*")
        features.sType = vk.VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT
        features.pNext = next_ptr
        features.enabledValidationFeatureCount = 1
        features.pEnabledValidationFeatures = enables
        next_ptr = features

    app_name_c = vk.ffi.new("char[]", app_name.encode())
    engine_c = vk.ffi.new("char[]", b"himalaya")
    app = vk.ffi.new("VkApplicationInfo*")
    app.sType = vk.VK_STRUCTURE_TYPE_APPLICATION_INFO
    app.pApplicationName = app_name_c
    app.applicationVersion = 1
    app.pEngineName = engine_c
    app.engineVersion = 1
    app.apiVersion = vk.VK_API_VERSION_1_3

    layer_names = [VALIDATION_LAYER] if validation else []
    c_layers = [vk.ffi.new("char[]", n.encode()) for n in layer_names]
    c_exts = [vk.ffi.new("char[]", n.encode()) for n in enabled_ext]
    p_layers = vk.ffi.new("char*[]", c_layers) if c_layers else vk.ffi.NULL
    p_exts = vk.ffi.new("char*[]", c_exts) if c_exts else vk.ffi.NULL

    info = vk.ffi.new("VkInstanceCreateInfo*")
    info.sType = vk.VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO
    info.pNext = next_ptr
    info.flags = flags
    info.pApplicationInfo = app
    info.enabledLayerCount = len(c_layers)
    info.ppEnabledLayerNames = p_layers
    info.enabledExtensionCount = len(c_exts)
    info.ppEnabledExtensionNames = p_exts

    out = vk.ffi.new("VkInstance*")
    vk.check(vk.lib.vkCreateInstance(info, vk.ffi.NULL, out), "vkCreateInstance")
    instance = out[0]
    if messenger is not None:
        messenger.create(instance)
    log.debug(
        "instance created (validation=%s, sync=%s)", validation, validation and sync_validation
    )
    return InstanceBundle(instance, messenger, debug_utils, sink)
