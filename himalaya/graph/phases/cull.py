"""Phase 3: cull. Walk back from the outputs; passes whose results nobody needs are dropped.

Needs are per subresource: the writer of a mip (or layer) that no live pass reads is
dropped even where other mips of the image are read (a depth pyramid whose coarse levels
only a culled pass wanted)."""

from __future__ import annotations

from himalaya.graph.errors import GraphErrors
from himalaya.graph.phases.condition import why_not_produced
from himalaya.graph.state import GraphState, Use
from himalaya.graph.subresources import Subrange

# resource -> the ranges of it that live passes read (None: all of it)
Needs = dict[str, list[Subrange | None]]


def _need(needed: Needs, u: Use) -> None:
    needed.setdefault(u.resource, []).append(u.sub)


def _is_needed(needed: Needs, u: Use) -> bool:
    ranges = needed.get(u.resource)
    if ranges is None:
        return False
    return any(r is None or u.sub is None or r.overlaps(u.sub) for r in ranges)


def cull(state: GraphState) -> GraphState:
    culled = dict(state.culled)
    active = state.active_nodes()
    outputs = state.doc.spec.outputs

    errors = []
    produced = {u.resource for n in active for u in n.uses if u.writes} | state.stored
    for i, out in enumerate(outputs):
        if out not in produced:
            errors.append(state.doc.error(
                ("outputs", i),
                f"output '{out}' is not produced: {why_not_produced(state, out, culled)}"))
    if errors:
        raise GraphErrors(errors)

    needed: Needs = {out: [None] for out in outputs}
    live = {n.name for n in active if n.cls.side_effects}
    for n in active:
        if n.name in live:
            for u in n.uses:
                if not u.writes or u.slot.reads:
                    _need(needed, u)
    changed = True
    while changed:
        changed = False
        for n in active:
            if n.name in live:
                continue
            if any(u.writes and _is_needed(needed, u) for u in n.uses):
                live.add(n.name)
                for u in n.uses:
                    if not u.writes or u.slot.reads:
                        _need(needed, u)
                changed = True

    for n in active:
        if n.name not in live:
            culled[n.name] = "output unused: nothing reads " + ", ".join(
                sorted({_written(u, needed) for u in n.uses if u.writes}))
    return state.with_(culled=culled)


def _written(u: Use, needed: Needs) -> str:
    """What a dropped pass wrote, as its reason names it: the resource, and the range of
    it where other ranges of the image are read."""
    if u.resource in needed and u.sub is not None:
        return f"'{u.resource}' ({u.sub.describe()})"
    return repr(u.resource)
