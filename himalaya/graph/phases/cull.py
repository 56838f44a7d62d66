"""Phase 3: cull. Walk back from the outputs; passes whose results nobody needs are dropped."""

from __future__ import annotations

from himalaya.graph.errors import GraphErrors
from himalaya.graph.phases.condition import why_not_produced
from himalaya.graph.state import GraphState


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

    needed = set(outputs)
    live = {n.name for n in active if n.cls.side_effects}
    for n in active:
        if n.name in live:
            needed.update(u.resource for u in n.uses if not u.writes or u.slot.reads)
    changed = True
    while changed:
        changed = False
        for n in active:
            if n.name in live:
                continue
            if any(u.writes and u.resource in needed for u in n.uses):
                live.add(n.name)
                needed.update(u.resource for u in n.uses if not u.writes or u.slot.reads)
                changed = True

    for n in active:
        if n.name not in live:
            written = sorted({u.resource for u in n.uses if u.writes})
            culled[n.name] = f"output unused: nothing reads {', '.join(repr(w) for w in written)}"
    return state.with_(culled=culled)
