"""The compiler's working state: what each phase reads and extends.

Every phase is a function ``GraphState -> GraphState``; the state prints itself with
`describe()` so a phase can be looked at on its own.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING, Any

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.schema import PipelineDoc
from himalaya.graph.slots import BufferDesc, ImageSpec, Slot
from himalaya.graph.subresources import Selection, Subrange
from himalaya.graph.subresources import atoms as split_atoms

if TYPE_CHECKING:
    import ast

    import networkx as nx

    from himalaya.graph.plan import Barrier, MemoryReport, Resource, Segment


@dataclass(frozen=True)
class CompileOptions:
    """What the compiler needs besides the pipeline file. No GPU handles."""

    viewport: tuple[int, int] = (1280, 720)
    features: frozenset[str] = frozenset()
    async_compute: bool = False  # the device has a compute-only queue family
    present: bool = False  # the first output is the swapchain image
    # pass name -> {param: value}, applied over the YAML's params (CLI --set, debug UI)
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    settings: Mapping[str, Any] = field(default_factory=dict)  # over the YAML's settings
    # AMD RPS's check: passes of one level run in an order drawn from this seed instead of
    # file order, so that work which only worked because of file order shows up
    random_order_seed: int | None = None
    # persistent images that exist already, by name (the executor's PersistentStore):
    # what `imports:` may read, and the content key each was made for
    stored: Mapping[str, StoredImage] = field(default_factory=dict)


@dataclass(frozen=True)
class StoredImage:
    """A persistent image as the compiler sees it: its description and content key."""

    image: ImageSpec
    key: str


@dataclass(frozen=True)
class Use:
    """One slot of one pass wired to a graph resource."""

    pass_name: str
    slot: Slot
    resource: str
    history: bool
    loc: tuple[str | int, ...]  # where in the YAML the wiring is, for errors
    # the range asked for (file, then slot)
    selection: Selection = field(default_factory=Selection)
    sub: Subrange | None = None  # that range in the image; None for buffers

    # ``writes``: the slot writes (not a history); ``creates``: it writes without reading
    # the old contents, starting the resource's value (a pass's internal scratch starts
    # afresh every time, whatever its usage). Plain attributes: asked for in every phase.
    writes: bool = field(init=False, repr=False, compare=False)
    creates: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        writes = self.slot.writes and not self.history
        object.__setattr__(self, "writes", writes)
        object.__setattr__(self, "creates",
                           writes and (self.slot.internal or not self.slot.reads))


@dataclass(frozen=True)
class Node:
    name: str
    type_name: str
    cls: type[Pass]
    params: PassParams
    uses: tuple[Use, ...]
    slots: tuple[Slot, ...]  # every declared slot, wired or not, in declaration order
    index: int  # position in the file
    when: ast.Expression | None
    queue_pref: str

    @property
    def kind(self) -> str:
        return self.cls.kind


@dataclass(frozen=True)
class ResourceDecl:
    """A graph resource as the file describes it: created by one pass, maybe overridden."""

    name: str
    type: str  # "image" | "buffer"
    image: ImageSpec | None
    buffer: BufferDesc | None
    creator: str  # the pass whose slot description was used ("" for an import)
    # "persistent" (made here, kept across plans), "stored" (made before, in the store
    # and up to date: read only) or "" (an ordinary frame resource)
    store: str = ""
    key: str = ""  # a persistent resource's content key
    host: bool = False  # written by a pass on the host (Usage.HOST_WRITE), per frame


@dataclass(frozen=True)
class Extent:
    """An image's resolved size at the compile's viewport."""

    width: int
    height: int
    mips: int
    layers: int
    viewport_relative: bool  # it follows the viewport (directly or through ``of``)

    @cached_property
    def whole(self) -> Subrange:
        return Subrange(0, self.mips, 0, self.layers)


@dataclass(frozen=True)
class GraphState:
    doc: PipelineDoc
    options: CompileOptions
    settings: Mapping[str, Any]
    nodes: tuple[Node, ...] = ()
    decls: Mapping[str, ResourceDecl] = field(default_factory=dict)
    extents: Mapping[str, Extent] = field(default_factory=dict)  # images only
    culled: Mapping[str, str] = field(default_factory=dict)  # pass -> reason
    dag: nx.DiGraph | None = None
    levels: tuple[tuple[str, ...], ...] = ()
    queues: Mapping[str, str] = field(default_factory=dict)
    resources: Mapping[str, Resource] = field(default_factory=dict)
    barriers: tuple[Barrier, ...] = ()
    segments: tuple[Segment, ...] = ()
    memory: MemoryReport | None = None

    def with_(self, **changes: Any) -> GraphState:
        return replace(self, **changes)

    @property
    def node_map(self) -> dict[str, Node]:
        return {n.name: n for n in self.nodes}

    @property
    def stored(self) -> frozenset[str]:
        """Resources read from the persistent store this frame (imports, and persistent
        resources whose content is up to date): nothing here writes them."""
        return frozenset(n for n, d in self.decls.items() if d.store == "stored")

    def active_nodes(self) -> list[Node]:
        return [n for n in self.nodes if n.name not in self.culled]

    def atoms(self, name: str) -> list[Subrange | None]:
        """The pieces of image ``name`` that the active passes use separately (one piece,
        the whole image, where every use takes all of it); ``[None]`` for a buffer."""
        ext = self.extents.get(name)
        if ext is None:
            return [None]
        parts = self._partial_uses.get(name)
        return [ext.whole] if not parts else split_atoms(ext.whole, parts)

    @cached_property
    def _partial_uses(self) -> dict[str, list[Subrange]]:
        """Resource -> the ranges of its active uses that do not take the whole image."""
        out: dict[str, list[Subrange]] = {}
        for n in self.active_nodes():
            for u in n.uses:
                if u.sub is not None and u.sub is not self.extents[u.resource].whole:
                    out.setdefault(u.resource, []).append(u.sub)
        return out

    def describe(self) -> str:
        lines = [f"pipeline {self.doc.spec.pipeline} ({self.doc.file})"]
        for n in self.nodes:
            status = f"culled: {self.culled[n.name]}" if n.name in self.culled else "active"
            lines.append(f"  pass {n.name} [{n.type_name}] {status}")
        for i, level in enumerate(self.levels):
            lines.append(f"  level {i}: {', '.join(level)}")
        for r in self.resources.values():
            lines.append(f"  resource {r.name}: {r.lifetime} {r.format or 'buffer'}")
        lines.extend(f"  barrier {b.describe()}" for b in self.barriers)
        return "\n".join(lines)
