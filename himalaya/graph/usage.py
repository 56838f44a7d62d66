"""Usages as synchronization2 terms: pipeline stages, accesses and image layouts.

Names are the Vulkan enum names without prefix and suffix (``COMPUTE_SHADER`` stands for
``VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT``), so plans stay pure data that print, compare
in tests and serialize to JSON; the executor maps them to flags once, at compile time.
"""

from __future__ import annotations

from dataclasses import dataclass

from himalaya.graph.slots import Slot, Usage

SHADER_STAGES = {
    "compute": ("COMPUTE_SHADER",),
    "graphics": ("FRAGMENT_SHADER",),
    "ray_tracing": ("RAY_TRACING_SHADER_KHR",),
    "transfer": ("COPY",),
}
DEPTH_TEST_STAGES = ("EARLY_FRAGMENT_TESTS", "LATE_FRAGMENT_TESTS")


@dataclass(frozen=True)
class Access:
    stages: frozenset[str]
    reads: frozenset[str]
    writes: frozenset[str]
    layout: str | None  # None for buffers

    @property
    def accesses(self) -> frozenset[str]:
        return self.reads | self.writes

    def merged(self, other: Access) -> Access:
        assert self.layout == other.layout
        return Access(
            self.stages | other.stages,
            self.reads | other.reads,
            self.writes | other.writes,
            self.layout,
        )


def _fs(*names: str) -> frozenset[str]:
    return frozenset(names)


def slot_access(slot: Slot, pass_kind: str, *, is_depth: bool, resolved: bool = False) -> Access:
    """The stages, accesses and layout of one slot of a pass of kind ``pass_kind``.

    ``resolved`` says an attachment is the source of a multisample resolve (a resolve reads it).
    """
    u = slot.usage
    shader = _fs(*(slot.stages or SHADER_STAGES[pass_kind]))
    if u is Usage.SAMPLED:
        layout = "DEPTH_READ_ONLY_OPTIMAL" if is_depth else "SHADER_READ_ONLY_OPTIMAL"
        return Access(shader, _fs("SHADER_SAMPLED_READ"), _fs(), layout)
    if u is Usage.STORAGE_READ:
        return Access(shader, _fs("SHADER_STORAGE_READ"), _fs(), "GENERAL")
    if u is Usage.STORAGE_WRITE:
        return Access(shader, _fs(), _fs("SHADER_STORAGE_WRITE"), "GENERAL")
    if u is Usage.STORAGE_READ_WRITE:
        return Access(shader, _fs("SHADER_STORAGE_READ"), _fs("SHADER_STORAGE_WRITE"), "GENERAL")
    if u is Usage.COLOR_ATTACHMENT:
        reads = _fs("COLOR_ATTACHMENT_READ") if slot.load == "load" or resolved else _fs()
        return Access(
            _fs("COLOR_ATTACHMENT_OUTPUT"),
            reads,
            _fs("COLOR_ATTACHMENT_WRITE"),
            "COLOR_ATTACHMENT_OPTIMAL",
        )
    if u is Usage.DEPTH_ATTACHMENT:
        # Depth testing reads the attachment even after a clear.
        stages = _fs(*DEPTH_TEST_STAGES)
        if resolved:
            stages |= _fs("COLOR_ATTACHMENT_OUTPUT")
        return Access(
            stages,
            _fs("DEPTH_STENCIL_ATTACHMENT_READ"),
            _fs("DEPTH_STENCIL_ATTACHMENT_WRITE"),
            "DEPTH_ATTACHMENT_OPTIMAL",
        )
    if u is Usage.DEPTH_READ:
        return Access(
            _fs(*DEPTH_TEST_STAGES),
            _fs("DEPTH_STENCIL_ATTACHMENT_READ"),
            _fs(),
            "DEPTH_READ_ONLY_OPTIMAL",
        )
    if u is Usage.RESOLVE:
        # Resolves run in COLOR_ATTACHMENT_OUTPUT and write as color attachment writes,
        # depth resolves included (Vulkan spec, "Render Pass Operations").
        if is_depth:
            return Access(
                _fs("COLOR_ATTACHMENT_OUTPUT", *DEPTH_TEST_STAGES),
                _fs(),
                _fs("COLOR_ATTACHMENT_WRITE", "DEPTH_STENCIL_ATTACHMENT_WRITE"),
                "DEPTH_ATTACHMENT_OPTIMAL",
            )
        return Access(
            _fs("COLOR_ATTACHMENT_OUTPUT"),
            _fs(),
            _fs("COLOR_ATTACHMENT_WRITE"),
            "COLOR_ATTACHMENT_OPTIMAL",
        )
    if u is Usage.TRANSFER_SRC:
        layout = None if slot.resource_type == "buffer" else "TRANSFER_SRC_OPTIMAL"
        return Access(_fs("COPY"), _fs("TRANSFER_READ"), _fs(), layout)
    if u is Usage.TRANSFER_DST:
        layout = None if slot.resource_type == "buffer" else "TRANSFER_DST_OPTIMAL"
        return Access(_fs("COPY", "CLEAR"), _fs(), _fs("TRANSFER_WRITE"), layout)
    if u is Usage.HOST_WRITE:  # the host writes; the device only reads
        return Access(shader, _fs("UNIFORM_READ"), _fs(), None)
    if u is Usage.UNIFORM:
        return Access(shader, _fs("UNIFORM_READ"), _fs(), None)
    if u is Usage.STORAGE_BUFFER_READ:
        return Access(shader, _fs("SHADER_STORAGE_READ"), _fs(), None)
    if u is Usage.STORAGE_BUFFER_WRITE:
        return Access(shader, _fs(), _fs("SHADER_STORAGE_WRITE"), None)
    if u is Usage.STORAGE_BUFFER_READ_WRITE:
        return Access(shader, _fs("SHADER_STORAGE_READ"), _fs("SHADER_STORAGE_WRITE"), None)
    if u is Usage.VERTEX:
        return Access(_fs("VERTEX_ATTRIBUTE_INPUT"), _fs("VERTEX_ATTRIBUTE_READ"), _fs(), None)
    if u is Usage.INDEX:
        return Access(_fs("INDEX_INPUT"), _fs("INDEX_READ"), _fs(), None)
    if u is Usage.INDIRECT:
        return Access(_fs("DRAW_INDIRECT"), _fs("INDIRECT_COMMAND_READ"), _fs(), None)
    if u is Usage.ACCELERATION_STRUCTURE:
        return Access(shader, _fs("ACCELERATION_STRUCTURE_READ_KHR"), _fs(), None)
    raise AssertionError(f"unhandled usage {u}")


# Vulkan image usage flags (names without VK_IMAGE_USAGE_ and _BIT) each usage needs.
IMAGE_USAGE_FLAGS: dict[Usage, str] = {
    Usage.SAMPLED: "SAMPLED",
    Usage.STORAGE_READ: "STORAGE",
    Usage.STORAGE_WRITE: "STORAGE",
    Usage.STORAGE_READ_WRITE: "STORAGE",
    Usage.COLOR_ATTACHMENT: "COLOR_ATTACHMENT",
    Usage.DEPTH_ATTACHMENT: "DEPTH_STENCIL_ATTACHMENT",
    Usage.DEPTH_READ: "DEPTH_STENCIL_ATTACHMENT",
    Usage.RESOLVE: "COLOR_ATTACHMENT",
    Usage.TRANSFER_SRC: "TRANSFER_SRC",
    Usage.TRANSFER_DST: "TRANSFER_DST",
}
BUFFER_USAGE_FLAGS: dict[Usage, str] = {
    Usage.UNIFORM: "UNIFORM_BUFFER",
    Usage.HOST_WRITE: "UNIFORM_BUFFER",
    Usage.STORAGE_BUFFER_READ: "STORAGE_BUFFER",
    Usage.STORAGE_BUFFER_WRITE: "STORAGE_BUFFER",
    Usage.STORAGE_BUFFER_READ_WRITE: "STORAGE_BUFFER",
    Usage.VERTEX: "VERTEX_BUFFER",
    Usage.INDEX: "INDEX_BUFFER",
    Usage.INDIRECT: "INDIRECT_BUFFER",
    Usage.TRANSFER_SRC: "TRANSFER_SRC",
    Usage.TRANSFER_DST: "TRANSFER_DST",
    Usage.ACCELERATION_STRUCTURE: "ACCELERATION_STRUCTURE_STORAGE_KHR",
}
