"""What a pass declares about each resource it touches: slots, usages, descriptions.

Pure data. The compiler turns usages into stages, accesses and layouts
(``himalaya.graph.usage``); the executor turns slots into descriptors and attachments.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal


class Usage(StrEnum):
    SAMPLED = "sampled"
    STORAGE_READ = "storage_read"
    STORAGE_WRITE = "storage_write"
    STORAGE_READ_WRITE = "storage_read_write"
    COLOR_ATTACHMENT = "color_attachment"
    DEPTH_ATTACHMENT = "depth_attachment"
    DEPTH_READ = "depth_read"
    RESOLVE = "resolve"
    TRANSFER_SRC = "transfer_src"
    TRANSFER_DST = "transfer_dst"
    UNIFORM = "uniform"
    STORAGE_BUFFER_READ = "storage_buffer_read"
    STORAGE_BUFFER_WRITE = "storage_buffer_write"
    STORAGE_BUFFER_READ_WRITE = "storage_buffer_read_write"
    VERTEX = "vertex"
    INDEX = "index"
    INDIRECT = "indirect"
    ACCELERATION_STRUCTURE = "acceleration_structure"
    # a uniform buffer the pass fills on the host in ``frame_update``, once per frame in
    # flight, that the pass's shaders and other passes' read (see ``host_uniform``)
    HOST_WRITE = "host_write"


IMAGE_USAGES = frozenset(
    {
        Usage.SAMPLED,
        Usage.STORAGE_READ,
        Usage.STORAGE_WRITE,
        Usage.STORAGE_READ_WRITE,
        Usage.COLOR_ATTACHMENT,
        Usage.DEPTH_ATTACHMENT,
        Usage.DEPTH_READ,
        Usage.RESOLVE,
        Usage.TRANSFER_SRC,
        Usage.TRANSFER_DST,
    }
)
BUFFER_USAGES = frozenset(
    {
        Usage.UNIFORM,
        Usage.STORAGE_BUFFER_READ,
        Usage.STORAGE_BUFFER_WRITE,
        Usage.STORAGE_BUFFER_READ_WRITE,
        Usage.VERTEX,
        Usage.INDEX,
        Usage.INDIRECT,
        Usage.TRANSFER_SRC,
        Usage.TRANSFER_DST,
        Usage.ACCELERATION_STRUCTURE,
        Usage.HOST_WRITE,
    }
)
WRITING_USAGES = frozenset(
    {
        Usage.STORAGE_WRITE,
        Usage.STORAGE_READ_WRITE,
        Usage.COLOR_ATTACHMENT,
        Usage.DEPTH_ATTACHMENT,
        Usage.RESOLVE,
        Usage.TRANSFER_DST,
        Usage.STORAGE_BUFFER_WRITE,
        Usage.STORAGE_BUFFER_READ_WRITE,
        Usage.HOST_WRITE,
    }
)
# Usages that the executor binds through the pass's push-descriptor set, in slot order.
DESCRIPTOR_KIND: dict[Usage, str] = {
    Usage.SAMPLED: "sampled",
    Usage.STORAGE_READ: "storage_image",
    Usage.STORAGE_WRITE: "storage_image",
    Usage.STORAGE_READ_WRITE: "storage_image",
    Usage.UNIFORM: "uniform_buffer",
    Usage.STORAGE_BUFFER_READ: "storage_buffer",
    Usage.STORAGE_BUFFER_WRITE: "storage_buffer",
    Usage.STORAGE_BUFFER_READ_WRITE: "storage_buffer",
    Usage.ACCELERATION_STRUCTURE: "acceleration_structure",
    Usage.HOST_WRITE: "uniform_buffer",  # the writer's own shaders read it too
}


@dataclass(frozen=True)
class Size:
    """An image size: relative to the viewport (``scale``), relative to another graph
    image (``of`` and ``scale``: Granite's size classes), or absolute (``width``/``height``)."""

    scale: float | None = 1.0
    width: int | None = None
    height: int | None = None
    of: str | None = None  # the graph resource this size is a fraction of

    @staticmethod
    def relative(scale: float = 1.0) -> Size:
        return Size(scale=scale)

    @staticmethod
    def absolute(width: int, height: int) -> Size:
        return Size(scale=None, width=width, height=height)

    @staticmethod
    def of_resource(resource: str, scale: float = 1.0) -> Size:
        return Size(scale=scale, of=resource)

    @property
    def is_relative(self) -> bool:
        """Relative to the viewport, directly: a size relative to another image is as
        relative as that image (the resources phase follows the chain)."""
        return self.scale is not None and self.of is None

    def resolve(
        self, viewport: tuple[int, int], base: tuple[int, int] | None = None
    ) -> tuple[int, int]:
        """``base``: the resolved size of ``of``, for a size relative to another image."""
        if self.scale is not None:
            w, h = base if self.of is not None and base is not None else viewport
            return (max(1, round(w * self.scale)), max(1, round(h * self.scale)))
        assert self.width is not None and self.height is not None
        return (self.width, self.height)

    def describe(self) -> str:
        if self.scale is not None:
            base = self.of or "viewport"
            return base if self.scale == 1.0 else f"{base}*{self.scale:g}"
        return f"{self.width}x{self.height}"


# ``ImageSpec.mips`` value for a whole chain down to 1x1: floor(log2(max(w, h))) + 1
FULL_MIPS = 0


def mip_count(mips: int, width: int, height: int) -> int:
    """The number of mips ``mips`` means for an image of this size."""
    return max(width, height).bit_length() if mips == FULL_MIPS else mips


@dataclass(frozen=True)
class ImageSpec:
    """What a writing slot creates. ``mips`` may be ``FULL_MIPS`` (a whole chain);
    ``cube`` asks for a cube-compatible image (layers a multiple of 6, square)."""

    format: str
    size: Size = Size()
    samples: int = 1
    layers: int = 1
    mips: int = 1
    cube: bool = False


@dataclass(frozen=True)
class BufferDesc:
    """A buffer: ``size`` bytes, or sized from the viewport: ``bytes_per_pixel``, or
    ``bytes_per_tile`` for every ``tile`` x ``tile`` pixel tile (partial tiles count)."""

    size: int = 0
    bytes_per_pixel: int = 0
    bytes_per_tile: int = 0
    tile: int = 16

    @property
    def is_relative(self) -> bool:
        return self.bytes_per_pixel > 0 or self.bytes_per_tile > 0

    def resolve(self, viewport: tuple[int, int]) -> int:
        w, h = viewport
        if self.bytes_per_tile:
            return -(-w // self.tile) * -(-h // self.tile) * self.bytes_per_tile
        if self.bytes_per_pixel:
            return w * h * self.bytes_per_pixel
        return self.size

    def describe(self) -> str:
        if self.bytes_per_tile:
            return f"{self.bytes_per_tile} B/{self.tile}px tile"
        if self.bytes_per_pixel:
            return f"{self.bytes_per_pixel} B/pixel"
        return f"{self.size} B"


LoadOp = Literal["clear", "load", "dont_care"]


@dataclass(frozen=True)
class Slot:
    """One resource a pass reads and/or writes.

    ``image``/``buffer`` describe what a writing slot creates; a reading slot may restrict
    the formats it accepts. ``history`` marks a read of the previous frame's contents.
    For attachments, ``load`` says what happens to the old contents and ``clear`` the value.
    ``resolve_of`` names the multisampled attachment slot that a RESOLVE slot resolves.
    ``mips``/``layers`` restrict the slot to a subresource range (base, count; count None:
    to the last), within whatever range the pipeline file wires it to.
    ``internal`` makes it the pass's own scratch (Falcor's ``addInternal``): the graph
    creates, sizes and synchronizes it as resource ``PASS:SLOT``, the pipeline file never
    names it, and its contents do not outlive the pass (each frame starts it afresh).
    """

    name: str
    usage: Usage
    image: ImageSpec | None = None
    buffer: BufferDesc | None = None
    formats: tuple[str, ...] | None = None
    history: bool = False
    optional: bool = False
    # a named sampler ("linear_clamp", ...) or a himalaya.rhi.desc.SamplerDesc
    sampler: Any = "linear_clamp"
    load: LoadOp = "clear"
    clear: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    resolve_of: str | None = None
    stages: tuple[str, ...] | None = None
    mips: tuple[int, int | None] | None = None
    layers: tuple[int, int | None] | None = None
    internal: bool = False
    # "array": a sampled slot on layers sees them as a 2D array even where the image is a
    # cube (a shader reading faces as layers); "auto": a cube where it is one
    view: Literal["auto", "array"] = "auto"
    # Whether the slot writes / reads the old contents: derived from the usage once, as
    # plain attributes, since the compiler asks for every use in every phase.
    writes: bool = field(init=False, repr=False, compare=False)
    reads: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        attachment = self.usage in (Usage.COLOR_ATTACHMENT, Usage.DEPTH_ATTACHMENT)
        writes = attachment or self.usage in WRITING_USAGES
        if attachment:
            reads = self.load == "load"
        elif self.usage in (Usage.STORAGE_WRITE, Usage.STORAGE_BUFFER_WRITE, Usage.RESOLVE,
                            Usage.HOST_WRITE):
            reads = False
        else:
            reads = self.usage is not Usage.TRANSFER_DST
        object.__setattr__(self, "writes", writes)
        object.__setattr__(self, "reads", reads)

    @property
    def resource_type(self) -> Literal["image", "buffer", "any"]:
        """What kind of resource the slot can be wired to (transfers take either)."""
        if self.buffer is not None or self.usage not in IMAGE_USAGES:
            return "buffer"
        if self.image is not None or self.usage not in BUFFER_USAGES:
            return "image"
        return "any"

    @property
    def descriptor_kind(self) -> str | None:
        return DESCRIPTOR_KIND.get(self.usage)


# Small constructors so pass declarations read like sentences.
def sampled(name: str, **kw: object) -> Slot:
    return Slot(name, Usage.SAMPLED, **kw)  # type: ignore[arg-type]


def storage_read(name: str, **kw: object) -> Slot:
    return Slot(name, Usage.STORAGE_READ, **kw)  # type: ignore[arg-type]


def storage_write(name: str, image: ImageSpec | None = None, **kw: object) -> Slot:
    return Slot(name, Usage.STORAGE_WRITE, image=image, **kw)  # type: ignore[arg-type]


def storage_read_write(name: str, image: ImageSpec | None = None, **kw: object) -> Slot:
    return Slot(name, Usage.STORAGE_READ_WRITE, image=image, **kw)  # type: ignore[arg-type]


def color_attachment(name: str, image: ImageSpec | None = None, **kw: object) -> Slot:
    return Slot(name, Usage.COLOR_ATTACHMENT, image=image, **kw)  # type: ignore[arg-type]


def depth_attachment(name: str, image: ImageSpec | None = None, **kw: object) -> Slot:
    return Slot(name, Usage.DEPTH_ATTACHMENT, image=image, **kw)  # type: ignore[arg-type]


def depth_read(name: str, **kw: object) -> Slot:
    return Slot(name, Usage.DEPTH_READ, **kw)  # type: ignore[arg-type]


def resolve(name: str, of: str, image: ImageSpec | None = None, **kw: object) -> Slot:
    return Slot(name, Usage.RESOLVE, image=image, resolve_of=of, **kw)  # type: ignore[arg-type]


def internal(name: str, usage: Usage, image: ImageSpec | None = None,
             buffer: BufferDesc | None = None, **kw: object) -> Slot:
    """A scratch image or buffer of the pass alone (see ``Slot.internal``)."""
    return Slot(name, usage, image=image, buffer=buffer, internal=True,  # type: ignore[arg-type]
                **kw)


def host_uniform(name: str, size: int, **kw: object) -> Slot:
    """A uniform block of ``size`` bytes that the pass writes on the host every frame, in
    ``frame_update`` (``FrameUpdate.write``): data derived per frame that other passes
    read, such as shadow cascades fitted to the camera. The graph keeps one copy per frame
    in flight, so a frame's write never touches memory a frame still on the GPU reads.
    Since the host writes it before the frame is submitted, every pass of the frame sees
    it, wherever it stands in the file: it orders no pass and needs no barrier."""
    return Slot(name, Usage.HOST_WRITE, buffer=BufferDesc(size=size), **kw)  # type: ignore[arg-type]


def buffer_read(name: str, usage: Usage = Usage.STORAGE_BUFFER_READ, **kw: object) -> Slot:
    return Slot(name, usage, **kw)  # type: ignore[arg-type]


def buffer_write(
    name: str, buffer: BufferDesc | None = None, usage: Usage = Usage.STORAGE_BUFFER_WRITE,
    **kw: object,
) -> Slot:
    return Slot(name, usage, buffer=buffer, **kw)  # type: ignore[arg-type]
