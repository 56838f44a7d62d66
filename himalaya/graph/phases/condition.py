"""Phase 2: condition. `requires` and `when:` against the scene's features and settings.

A pass whose required input is no longer produced is dropped too, with the chain of
reasons, so a user reads why ("input 'mask' is not produced: pass 'alpha' was culled:
the scene has no alpha-masked materials").
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from himalaya.graph.errors import GraphErrors
from himalaya.graph.expr import ExpressionError, evaluate
from himalaya.graph.features import missing_reason
from himalaya.graph.state import GraphState, Node, Use


def condition(state: GraphState) -> GraphState:
    features = state.options.features
    culled: dict[str, str] = {}
    stored = state.stored
    for n in state.nodes:
        missing = [f for f in n.cls.requires if f not in features]
        made = [u.resource for u in n.uses if u.writes and u.resource in stored]
        if missing:
            culled[n.name] = f"requires {missing[0]}: {missing_reason(missing[0])}"
        elif (off := n.cls.disabled_reason(n.params)) is not None:
            culled[n.name] = off
        elif n.when is not None and not _when(state, n):
            culled[n.name] = f"when: {state.doc.spec.passes[n.name].when} is false"
        elif made:
            culled[n.name] = (f"persistent '{made[0]}' is up to date (made before for this "
                              "content)")

    nodes = list(state.nodes)
    changed = True
    while changed:
        changed = False
        creators: dict[str, list[Node]] = {}
        for n in nodes:
            if n.name in culled:
                continue
            for u in n.uses:
                if u.creates:
                    creators.setdefault(u.resource, []).append(n)
        for i, n in enumerate(nodes):
            if n.name in culled:
                continue
            kept: list[Use] = []
            for u in n.uses:
                # A use that reads (including an update of a resource) needs a creator.
                needs_input = u.history or not u.creates
                if not needs_input or u.resource in creators or u.resource in stored:
                    kept.append(u)
                    continue
                if u.slot.optional:
                    changed = True
                    continue
                culled[n.name] = (
                    f"input '{u.slot.name}' ({u.resource}) is not produced: "
                    + why_not_produced(state, u.resource, culled)
                )
                changed = True
                break
            else:
                if len(kept) != len(n.uses):
                    nodes[i] = replace(n, uses=tuple(kept))

    errors = []
    # resource -> (pass, subresources) of each creator; creators of distinct mips or
    # layers of one image (the levels of a chain) do not clash
    creators: dict[str, list[tuple[str, Any]]] = {}
    for n in nodes:
        if n.name in culled:
            continue
        for u in n.uses:
            if u.creates:
                for other, sub in creators.get(u.resource, []):
                    if sub is None or u.sub is None or sub.overlaps(u.sub):
                        where = f" ({u.sub.describe()})" if u.sub is not None else ""
                        errors.append(state.doc.error(
                            u.loc, f"resource '{u.resource}'{where} is written from scratch "
                            f"by both '{other}' and '{n.name}'; the second must load it "
                            "(update) or write another resource, or use when: to keep one"))
                        break
                creators.setdefault(u.resource, []).append((n.name, u.sub))
    if errors:
        raise GraphErrors(errors)
    return state.with_(nodes=tuple(nodes), culled=culled)


def switched_off(n: Node, features: frozenset[str], settings: Any) -> bool:
    """Whether the pass's ``requires`` or ``when:`` turns it off whatever the graph
    holds (a malformed ``when:`` counts as on: condition reports it)."""
    if any(f not in features for f in n.cls.requires):
        return True
    if n.cls.disabled_reason(n.params) is not None:
        return True
    if n.when is None:
        return False
    try:
        return not evaluate(n.when, features, settings)
    except ExpressionError:
        return False


def _when(state: GraphState, n: Node) -> bool:
    assert n.when is not None
    try:
        return evaluate(n.when, state.options.features, state.settings)
    except ExpressionError as exc:
        raise state.doc.error(("passes", n.name, "when"), str(exc)) from None


def why_not_produced(state: GraphState, resource: str, culled: dict[str, str]) -> str:
    writers = [
        n for n in state.nodes if any(u.resource == resource and u.writes for u in n.uses)
    ]
    reasons = [
        f"pass '{w.name}' was culled ({culled[w.name]})" for w in writers if w.name in culled
    ]
    return "; ".join(reasons) or "no active pass creates it"
