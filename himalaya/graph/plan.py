"""The compiled plan: pure data (no Vulkan handles) that prints as text, JSON and DOT."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

# the set-2 binding after the slots of a pass with uniform_params: its Params block
PARAMS_SLOT = "params"


def evolve(obj: Any, **changes: Any) -> Any:
    """``dataclasses.replace`` for the plan's frozen records, without re-running
    ``__init__``: the compiler copies hundreds of them per compile (they have no
    ``__post_init__`` to skip)."""
    new = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    new.__dict__.update(changes)
    return new


@dataclass(frozen=True)
class PlannedSlot:
    slot: str
    resource: str | None  # None: an optional slot left unwired (bound to a default)
    usage: str
    history: bool
    descriptor: str | None  # push-descriptor kind, None for attachments/vertex/...
    binding: int | None  # binding in the pass's push-descriptor set
    # the subresources wired, (base, count); None: all of them
    mips: tuple[int, int] | None = None
    layers: tuple[int, int] | None = None


@dataclass(frozen=True)
class PlannedPass:
    name: str
    type: str
    kind: str
    level: int
    queue: str
    order: int  # position in execution order
    slots: tuple[PlannedSlot, ...]
    # (role, resource) for each role of the pass type (Pass.roles) whose slot is wired
    roles: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class CulledPass:
    name: str
    type: str
    reason: str


@dataclass(frozen=True)
class Resource:
    name: str
    type: str  # image | buffer
    # how long it lives: imported | persistent | managed | temporal | fixed
    lifetime: str
    format: str | None
    size: str  # the size class as written: viewport, viewport*0.5, 256x256, 4096 B
    width: int
    height: int
    samples: int
    layers: int
    mips: int
    bytes: int  # buffers
    usage: tuple[str, ...]  # VK_IMAGE_USAGE_*/VK_BUFFER_USAGE_* names
    final_layout: str | None
    writers: tuple[str, ...]
    readers: tuple[str, ...]
    # "concurrent" when passes on two queue families use it within one level
    sharing: str = "exclusive"
    # the queue of its last use in a frame (what owns an exclusive resource afterwards)
    final_queue: str | None = None
    # layout at the start of a frame of the image in the current role and, for temporal
    # resources, in the history role: where the executor puts images before frame 0
    entry_layouts: tuple[str | None, str | None] = (None, None)
    cube: bool = False
    # where the frame uses its mips/layers apart: each piece's entry layouts (current,
    # history) and final layout; empty when the image is used whole
    pieces: tuple[PieceLayout, ...] = ()
    # the memory it shares with other images whose lifetimes do not overlap (an index
    # into Plan.memory.groups), and its (first, last) level in the frame
    alias_group: int | None = None
    levels: tuple[int, int] | None = None
    # "persistent": kept in the executor's PersistentStore across plans (written this
    # frame), "stored": read from it; with the content key it was made for
    store: str = ""
    key: str = ""


@dataclass(frozen=True)
class MemoryReport:
    """Estimated bytes of the plan's images (format x extent; the device adds alignment),
    without and with aliasing, and the groups of images that share memory."""

    image_bytes: int = 0
    image_bytes_aliased: int = 0
    groups: tuple[tuple[str, ...], ...] = ()


@dataclass(frozen=True)
class PieceLayout:
    mips: tuple[int, int]  # (base, count)
    layers: tuple[int, int]
    entry_layouts: tuple[str | None, str | None]
    final_layout: str | None


@dataclass(frozen=True)
class Barrier:
    """One image or buffer barrier (synchronization2).

    ``level``/``queue`` place it in the batch recorded before that level's passes on that
    queue (``release`` barriers go after the level instead; ``level`` -1 means after the
    last level, as for the swapchain's transition to PRESENT_SRC_KHR). ``before`` names the
    pass whose use needs it; ``history`` says which of a temporal pair it applies to.
    """

    level: int
    queue: str
    before: str | None
    resource: str
    history: bool
    src_stage: str
    dst_stage: str
    src_access: str
    dst_access: str
    old_layout: str | None
    new_layout: str | None
    # a queue-family ownership transfer's half: none | release | acquire
    ownership: str = "none"
    src_queue: str | None = None
    dst_queue: str | None = None
    # the subresources it covers, (base, count); None: every mip / every layer
    mips: tuple[int, int] | None = None
    layers: tuple[int, int] | None = None

    def describe(self) -> str:
        res = self.resource + (".history" if self.history else "")
        for name, span in (("mip", self.mips), ("layer", self.layers)):
            if span is not None:
                base, count = span
                res += f" {name} {base}" if count == 1 else \
                    f" {name}s {base}-{base + count - 1}"
        lay = f" {self.old_layout}->{self.new_layout}" if self.new_layout else ""
        q = (f" {self.ownership} {self.src_queue}->{self.dst_queue}"
             if self.ownership != "none" else "")
        return (
            f"before {self.before or '(end of frame)'}: {res}{lay} "
            f"[{self.src_stage}/{self.src_access} -> {self.dst_stage}/{self.dst_access}]{q}"
        )


@dataclass(frozen=True)
class Wait:
    queue: str
    segment: int
    stage: str


@dataclass(frozen=True)
class Segment:
    """A run of levels on one queue, submitted together; waits on other queues' segments."""

    index: int
    queue: str
    levels: tuple[int, ...]
    passes: tuple[str, ...]
    waits: tuple[Wait, ...] = ()
    # recorded anew every frame (it holds a pass with ``records_every_frame``)
    dynamic: bool = False


@dataclass(frozen=True)
class Plan:
    pipeline: str
    file: str
    viewport: tuple[int, int]
    features: tuple[str, ...]
    passes: tuple[PlannedPass, ...]
    culled: tuple[CulledPass, ...]
    resources: tuple[Resource, ...]
    barriers: tuple[Barrier, ...]
    segments: tuple[Segment, ...]
    outputs: tuple[str, ...]
    present: bool
    levels: tuple[tuple[str, ...], ...] = field(default=())
    memory: MemoryReport = field(default_factory=MemoryReport)

    def overwritten_later(self, name: str) -> str | None:
        """The image that reuses ``name``'s memory after its last use in the frame (so
        reading ``name`` back after the frame would read that one), or None."""
        r = self.resource(name)
        if r.alias_group is None or r.levels is None:
            return None
        for other in self.memory.groups[r.alias_group]:
            o = self.resource(other)
            if o.levels is not None and o.levels[0] > r.levels[1]:
                return other
        return None

    def resource(self, name: str) -> Resource:
        for r in self.resources:
            if r.name == name:
                return r
        raise KeyError(name)

    def pass_(self, name: str) -> PlannedPass:
        for p in self.passes:
            if p.name == name:
                return p
        raise KeyError(name)

    def pass_with_role(self, role: str) -> PlannedPass | None:
        """The first pass in execution order that plays ``role`` (see Pass.roles)."""
        return next((p for p in self.passes if any(r == role for r, _ in p.roles)), None)

    def role_resource(self, role: str) -> str | None:
        """The resource wired to the slot that plays ``role``, or None."""
        p = self.pass_with_role(role)
        return None if p is None else dict(p.roles)[role]

    def barriers_before(self, level: int, queue: str = "graphics") -> list[Barrier]:
        return [
            b for b in self.barriers
            if b.level == level and b.queue == queue and b.ownership != "release"
        ]

    def _ranges(self, b: Barrier) -> dict[str, list[int] | None]:
        """A barrier's mips and layers as [base, count] (null for buffers)."""
        r = self.resource(b.resource)
        if r.type != "image":
            return {"mips": None, "layers": None}
        return {"mips": list(b.mips or (0, r.mips)), "layers": list(b.layers or (0, r.layers))}

    def to_dict(self) -> dict[str, Any]:
        return {
            "pipeline": self.pipeline,
            "file": self.file,
            "viewport": list(self.viewport),
            "features": list(self.features),
            "outputs": list(self.outputs),
            "passes": [
                {
                    "name": p.name,
                    "type": p.type,
                    "kind": p.kind,
                    "level": p.level,
                    "queue": p.queue,
                    "slots": [asdict(s) for s in p.slots],
                }
                for p in self.passes
            ],
            "culled": [{"name": c.name, "type": c.type, "reason": c.reason} for c in self.culled],
            "resources": [
                {
                    "name": r.name,
                    "type": r.type,
                    "lifetime": r.lifetime,
                    "format": r.format,
                    "size": [r.width, r.height] if r.type == "image" else r.bytes,
                    "size_class": r.size,
                    "samples": r.samples,
                    "layers": r.layers,
                    "mips": r.mips,
                    "cube": r.cube,
                    "usage": list(r.usage),
                    "alias_group": r.alias_group,
                    "store": r.store or None,
                }
                for r in self.resources
            ],
            "barriers": [
                {
                    "before": b.before,
                    "level": b.level,
                    "queue": b.queue,
                    "resource": b.resource,
                    "history": b.history,
                    "src_stage": b.src_stage,
                    "dst_stage": b.dst_stage,
                    "src_access": b.src_access,
                    "dst_access": b.dst_access,
                    "old_layout": b.old_layout,
                    "new_layout": b.new_layout,
                    "ownership": b.ownership,
                    "src_queue": b.src_queue,
                    "dst_queue": b.dst_queue,
                    **self._ranges(b),
                }
                for b in self.barriers
            ],
            "memory": {
                "image_bytes": self.memory.image_bytes,
                "image_bytes_aliased": self.memory.image_bytes_aliased,
                "alias_groups": [list(g) for g in self.memory.groups],
            },
            "segments": [
                {
                    "queue": s.queue,
                    "levels": list(s.levels),
                    "passes": list(s.passes),
                    "waits": [asdict(w) for w in s.waits],
                }
                for s in self.segments
            ],
        }
