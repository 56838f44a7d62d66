"""Context creation, capabilities, symbolic Vulkan names and validation capture."""

from __future__ import annotations

import logging

import pytest

from himalaya.rhi import vk
from himalaya.rhi.context import Context

pytestmark = pytest.mark.gpu


def test_context_reports_device_and_caps(vk_ctx: Context) -> None:
    caps = vk_ctx.caps
    assert caps.device_name
    assert caps.api_version.startswith("1.")
    assert tuple(int(x) for x in caps.api_version.split(".")[:2]) >= (1, 3)
    assert caps.timestamp_period_ns > 0
    assert caps.max_push_constants >= 128
    assert caps.max_push_descriptors >= 32
    assert caps.async_compute == ("compute" in vk_ctx.queues)
    assert caps.transfer_queue == ("transfer" in vk_ctx.queues)
    graphics = vk_ctx.queues["graphics"]
    assert graphics.index == 0 and graphics.handle is not None
    assert (
        vk_ctx.device is not None
        and vk_ctx.instance is not None
        and vk_ctx.physical_device is not None
    )
    for service in ("memory", "resources", "descriptors", "pipelines", "shaders", "commands"):
        assert getattr(vk_ctx, service) is not None


def test_lavapipe_has_ray_tracing(vk_ctx: Context) -> None:
    if "llvmpipe" not in vk_ctx.caps.device_name:
        pytest.skip("expectation specific to Mesa lavapipe")
    assert vk_ctx.caps.ray_tracing
    assert vk_ctx.caps.shader_group_handle_size > 0


def test_symbolic_names() -> None:
    assert vk.stage2("COMPUTE_SHADER") == vk.VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT
    assert vk.stage2(["COMPUTE_SHADER", "FRAGMENT_SHADER"]) == (
        vk.VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | vk.VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT
    )
    assert (
        vk.stage2("COLOR_ATTACHMENT_OUTPUT") == vk.VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT
    )
    assert vk.stage2("RAY_TRACING_SHADER") == vk.VK_PIPELINE_STAGE_2_RAY_TRACING_SHADER_BIT_KHR
    assert vk.stage2("NONE") == 0
    assert vk.access2("SHADER_STORAGE_WRITE") == vk.VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT
    assert vk.access2(("SHADER_SAMPLED_READ", "SHADER_STORAGE_READ")) == (
        vk.VK_ACCESS_2_SHADER_SAMPLED_READ_BIT | vk.VK_ACCESS_2_SHADER_STORAGE_READ_BIT
    )
    assert (
        vk.access2("ACCELERATION_STRUCTURE_READ")
        == vk.VK_ACCESS_2_ACCELERATION_STRUCTURE_READ_BIT_KHR
    )
    assert vk.access2([]) == 0
    assert vk.layout("GENERAL") == vk.VK_IMAGE_LAYOUT_GENERAL
    assert vk.layout("SHADER_READ_ONLY_OPTIMAL") == vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL
    assert vk.layout("PRESENT_SRC_KHR") == vk.VK_IMAGE_LAYOUT_PRESENT_SRC_KHR
    assert vk.layout("UNDEFINED") == 0 and vk.layout("NONE") == 0
    assert vk.VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT == 0x20000
    assert vk.VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT == 0x2


# every name the graph compiler's barrier phase emits today
COMPILER_STAGES = [
    "COLOR_ATTACHMENT_OUTPUT",
    "COMPUTE_SHADER",
    "COPY",
    "CLEAR",
    "DRAW_INDIRECT",
    "EARLY_FRAGMENT_TESTS",
    "FRAGMENT_SHADER",
    "INDEX_INPUT",
    "LATE_FRAGMENT_TESTS",
    "RAY_TRACING_SHADER_KHR",
    "VERTEX_ATTRIBUTE_INPUT",
    "ACCELERATION_STRUCTURE_BUILD_KHR",
    "NONE",
]
COMPILER_ACCESSES = [
    "ACCELERATION_STRUCTURE_READ_KHR",
    "COLOR_ATTACHMENT_READ",
    "COLOR_ATTACHMENT_WRITE",
    "DEPTH_STENCIL_ATTACHMENT_READ",
    "DEPTH_STENCIL_ATTACHMENT_WRITE",
    "INDEX_READ",
    "INDIRECT_COMMAND_READ",
    "SHADER_SAMPLED_READ",
    "SHADER_STORAGE_READ",
    "SHADER_STORAGE_WRITE",
    "TRANSFER_READ",
    "TRANSFER_WRITE",
    "UNIFORM_READ",
    "VERTEX_ATTRIBUTE_READ",
    "NONE",
]
COMPILER_LAYOUTS = [
    "COLOR_ATTACHMENT_OPTIMAL",
    "DEPTH_ATTACHMENT_OPTIMAL",
    "DEPTH_READ_ONLY_OPTIMAL",
    "GENERAL",
    "PRESENT_SRC_KHR",
    "SHADER_READ_ONLY_OPTIMAL",
    "TRANSFER_DST_OPTIMAL",
    "TRANSFER_SRC_OPTIMAL",
    "UNDEFINED",
]


def test_every_compiler_name_maps() -> None:
    stages = [vk.stage2(n) for n in COMPILER_STAGES]
    accesses = [vk.access2(n) for n in COMPILER_ACCESSES]
    layouts = [vk.layout(n) for n in COMPILER_LAYOUTS]
    # distinct names, distinct flags: no two names collapse onto one bit by accident
    assert len(set(stages)) == len(stages) and len(set(accesses)) == len(accesses)
    assert len(set(layouts)) == len(layouts)
    assert vk.stage2(frozenset(COMPILER_STAGES)) == sum(stages)


@pytest.mark.parametrize(
    ("fn", "name"),
    [(vk.stage2, "COMPUTE_SHADERS"), (vk.access2, "SHADER_WRITE_STORAGE"), (vk.layout, "GENERIC")],
)
def test_unknown_names_fail_loudly(fn, name: str) -> None:
    with pytest.raises(vk.UnknownVulkanNameError, match=name):
        fn(name)


def test_validation_messages_are_captured(
    vk_ctx: Context, caplog: pytest.LogCaptureFixture
) -> None:
    # A second context, so the deliberate error cannot leak into the session's log.
    with (
        caplog.at_level(logging.ERROR, logger="himalaya.vulkan"),
        Context.create(validation=True) as ctx,
    ):
        assert ctx.validation.enabled
        info = vk.ffi.new("VkBufferCreateInfo*")
        info.sType = vk.VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO
        info.size = 16
        info.usage = 0  # invalid: usage must not be empty
        out = vk.ffi.new("VkBuffer*")
        result = vk.lib.vkCreateBuffer(ctx.device, info, vk.ffi.NULL, out)
        if result == vk.VK_SUCCESS:
            vk.lib.vkDestroyBuffer(ctx.device, out[0], vk.ffi.NULL)
        assert ctx.validation.count >= 1
        assert any("VUID-VkBufferCreateInfo-usage" in m for m in ctx.validation.messages)
        assert all(m.startswith(("ERROR:", "WARNING:")) for m in ctx.validation.messages)
        ctx.validation.clear()
        assert ctx.validation.count == 0
    assert any("VUID-VkBufferCreateInfo-usage" in r.getMessage() for r in caplog.records)
    # each context has its own callback: the session context heard nothing
    assert vk_ctx.validation.count == 0


def test_device_preference_by_name() -> None:
    with pytest.raises(RuntimeError, match="no Vulkan device matches"):
        Context.create(validation=False, prefer="no-such-gpu-anywhere")
