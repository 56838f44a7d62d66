"""The Vulkan context: instance, device, queues and every per-device service."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from himalaya.rhi import vk
from himalaya.rhi.caps import Caps
from himalaya.rhi.commands import Commands
from himalaya.rhi.debug import DebugMessenger, DebugUtils, ValidationLog
from himalaya.rhi.descriptors import Descriptors
from himalaya.rhi.device import Queue, create_device, select_physical_device
from himalaya.rhi.instance import create_instance
from himalaya.rhi.memory import Allocator
from himalaya.rhi.pipelines import PipelineCache
from himalaya.rhi.resources import ResourcePool
from himalaya.rhi.samplers import SamplerCache
from himalaya.rhi.shaders import ShaderCompiler
from himalaya.rhi.staging import DEFAULT_STAGING_SIZE, StagingRing
from himalaya.rhi.sync import Timeline

__all__ = ["Caps", "Context", "Queue"]

log = logging.getLogger("himalaya.vulkan")


class Context:
    """Owns everything device-side; build it with ``Context.create()``.

    Attributes: ``instance``, ``physical_device``, ``device``, ``queues`` ("graphics",
    plus "compute"/"transfer" when the device has dedicated families), ``caps``,
    ``validation``, ``debug``, ``memory``, ``timeline``, ``commands``, ``staging``,
    ``resources``, ``shaders``, ``descriptors``, ``pipelines``.
    """

    instance: Any
    physical_device: Any
    device: Any
    queues: dict[str, Queue]
    caps: Caps
    validation: ValidationLog
    debug: DebugUtils
    memory: Allocator
    timeline: Timeline
    commands: Commands
    staging: StagingRing
    resources: ResourcePool
    shaders: ShaderCompiler
    descriptors: Descriptors
    pipelines: PipelineCache
    frames_in_flight: int

    def __init__(self) -> None:
        raise TypeError("use Context.create()")

    @classmethod
    def create(
        cls,
        *,
        validation: bool = True,
        sync_validation: bool = True,
        prefer: str | None = None,
        app_name: str = "himalaya",
        frames_in_flight: int = 2,
        instance_extensions: Sequence[str] = (),
        device_extensions: Sequence[str] = (),
        shader_root: Path | str | None = None,
        staging_size: int = DEFAULT_STAGING_SIZE,
    ) -> Context:
        self = cls.__new__(cls)
        self._destroyed = False
        self._messenger: DebugMessenger | None = None
        self.frames_in_flight = frames_in_flight
        bundle = create_instance(
            app_name=app_name,
            validation=validation,
            sync_validation=sync_validation,
            extensions=instance_extensions,
        )
        self.instance = bundle.handle
        self._messenger = bundle.messenger
        self.validation = bundle.validation
        self._stage = "instance"
        try:
            self._create_device_services(
                bundle.debug_utils, prefer, device_extensions, shader_root, staging_size
            )
        except BaseException:
            self.destroy()
            raise
        return self

    def _create_device_services(
        self,
        debug_utils: bool,
        prefer: str | None,
        device_extensions: Sequence[str],
        shader_root: Path | str | None,
        staging_size: int,
    ) -> None:
        candidate = select_physical_device(self.instance, prefer)
        dev = create_device(candidate, device_extensions)
        self.physical_device = candidate.handle
        self.device = dev.handle
        self.device_extensions = dev.extensions
        self.queues = dev.queues
        self.caps = dev.caps
        self._stage = "device"
        log.info(
            "Vulkan device: %s (%s, Vulkan %s)",
            self.caps.device_name,
            self.caps.device_type,
            self.caps.api_version,
        )
        if not self.caps.ray_tracing:
            log.info("ray tracing unavailable: PT and bake pipelines disabled")

        self.debug = DebugUtils(self.instance, self.device, debug_utils)
        self.memory = Allocator(
            self.device,
            self.physical_device,
            device_address=True,
            buffer_image_granularity=self.caps.buffer_image_granularity,
        )
        self.timeline = Timeline(self.device, "himalaya.timeline", self.debug)
        self.commands = Commands(self.device, self.queues, self.timeline, self.debug)
        self.staging = StagingRing(self.device, self.memory, self.timeline, staging_size)
        self.commands.on_submit.append(self.staging.mark)
        self.resources = ResourcePool(
            self.device,
            self.memory,
            self.debug,
            SamplerCache(
                self.device,
                self.debug,
                anisotropy=self.caps.sampler_anisotropy,
                max_anisotropy=self.caps.max_sampler_anisotropy,
            ),
            device_address=True,
            completed_value=self.timeline.completed,
        )
        self._stage = "resources"
        self.shaders = ShaderCompiler(shader_root)
        self.descriptors = Descriptors(self, self.frames_in_flight)
        self._stage = "descriptors"
        self.pipelines = PipelineCache(self, self.shaders)
        self._stage = "pipelines"

    # -- lifetime ------------------------------------------------------------------------

    def wait_idle(self) -> None:
        vk.check(vk.lib.vkDeviceWaitIdle(self.device), "vkDeviceWaitIdle")

    def destroy(self) -> None:
        """Tear down in dependency order; safe to call twice."""
        if self._destroyed:
            return
        self._destroyed = True
        stage = self._stage
        if stage != "instance":
            vk.lib.vkDeviceWaitIdle(self.device)
        if stage == "pipelines":
            self.pipelines.destroy()
        if stage in ("pipelines", "descriptors"):
            self.descriptors.destroy()
        if stage in ("pipelines", "descriptors", "resources"):
            self.resources.destroy_all()
        for name in ("staging", "commands", "timeline", "memory"):
            service = self.__dict__.get(name)
            if service is not None:
                service.destroy()
        if stage != "instance":
            vk.lib.vkDestroyDevice(self.device, vk.ffi.NULL)
        if self._messenger is not None:
            self._messenger.destroy()
        vk.lib.vkDestroyInstance(self.instance, vk.ffi.NULL)

    def __enter__(self) -> Context:
        return self

    def __exit__(self, *exc: object) -> None:
        self.destroy()

    def __repr__(self) -> str:
        name = getattr(getattr(self, "caps", None), "device_name", "?")
        return f"Context({name})"
