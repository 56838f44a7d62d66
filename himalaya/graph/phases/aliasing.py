"""Phase 5b: aliasing. Images whose lifetimes in a frame do not overlap share memory.

A candidate is an image made and used up within one frame: fixed or managed (not
temporal, not imported, not an output, which is read after the frame), used whole, only
on the graphics queue, and started afresh by its first use (so it never needs what was
in its memory before). Candidates are placed, largest first, into the first group none of
whose members is alive in any level where it is; depth and colour images stay apart (some
devices keep them in different memory types). A group is one allocation as large as its
largest member.

The barriers phase then makes each member's first use wait for the previous member's
last use, in the frame and, for the first member, in the frame before: the hazard on the
shared memory that no per-image state machine sees. The pipeline setting ``aliasing``
(default true) turns it off, e.g. to read intermediate images back after a frame.
"""

from __future__ import annotations

from himalaya.graph.plan import MemoryReport, Resource, evolve
from himalaya.graph.state import GraphState, Use
from himalaya.rhi.formats import FORMATS


def image_bytes(r: Resource) -> int:
    """The image's size estimated from its format and extent (the device adds alignment)."""
    fmt = FORMATS[r.format or ""]
    texels = sum(max(1, r.width >> m) * max(1, r.height >> m) for m in range(r.mips))
    return texels * fmt.bytes_per_texel * r.samples * r.layers


def _candidate(
    state: GraphState, r: Resource, presented: str | None, uses: list[tuple[int, str, Use]]
) -> bool:
    """``uses``: (level, queue, use) of every use of ``r``."""
    if r.type != "image" or r.lifetime not in ("fixed", "managed") or r.name == presented:
        return False
    if r.name in state.doc.spec.outputs or len(state.atoms(r.name)) > 1:
        return False
    if any(queue != "graphics" for _, queue, _ in uses):
        return False
    first = min(li for li, _, _ in uses)
    # every use in its first level must start it afresh
    return all(u.creates for li, _, u in uses if li == first)


def aliasing(state: GraphState) -> GraphState:
    resources = dict(state.resources)
    images = [r for r in resources.values() if r.type == "image"]
    size = {r.name: image_bytes(r) for r in images}
    total = sum(size.values())
    enabled = bool(state.settings.get("aliasing", True))
    presented = state.doc.spec.outputs[0] if state.options.present else None
    life = {r.name: r.levels or (0, 0) for r in images}
    level = {name: i for i, names in enumerate(state.levels) for name in names}
    uses: dict[str, list[tuple[int, str, Use]]] = {}
    for n in state.active_nodes():
        for u in n.uses:
            uses.setdefault(u.resource, []).append((level[n.name], state.queues[n.name], u))
    candidates = [r for r in images if _candidate(state, r, presented, uses[r.name])] \
        if enabled else []
    candidates.sort(key=lambda r: (-size[r.name], r.name))
    groups: list[list[Resource]] = []
    for r in candidates:
        first, last = life[r.name]
        depth = FORMATS[r.format or ""].depth
        for g in groups:
            if FORMATS[g[0].format or ""].depth != depth:
                continue
            if all(life[o.name][1] < first or last < life[o.name][0] for o in g):
                g.append(r)
                break
        else:
            groups.append([r])
    shared = [g for g in groups if len(g) > 1]
    saved = 0
    for gi, g in enumerate(shared):
        g.sort(key=lambda r: life[r.name][0])
        saved += sum(size[r.name] for r in g) - max(size[r.name] for r in g)
        for r in g:
            resources[r.name] = evolve(r, alias_group=gi)
    report = MemoryReport(
        image_bytes=total, image_bytes_aliased=total - saved,
        groups=tuple(tuple(r.name for r in g) for g in shared))
    return state.with_(resources=resources, memory=report)
