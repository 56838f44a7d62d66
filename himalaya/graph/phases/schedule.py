"""Phase 4: schedule. A DAG of dependencies; its topological levels are the concurrency.

A resource name is followed like a variable of a program: the pass that creates it runs
first, passes that update it (a slot that loads and writes) follow in file order, and a
pass that reads it sees the value left by the updates listed before it in the file (and
runs before the next update). Each subresource piece of an image (see
``himalaya.graph.subresources``) is followed on its own, so a downsample chain that reads
mip i and writes mip i+1 of one image orders itself. Readers that need different layouts
of one image never share a level, since one image cannot be in two layouts at once: they
keep the order the data gives them, else file order. A read of ``.history`` sees last
frame's value and adds no edge within the frame, except between readers of that history
which need different layouts. A buffer the host writes (``host_uniform``) is written
before the frame is submitted, so it orders no pass. Passes recorded every frame run
after all the others.

Within a level passes keep file order, unless ``random_order_seed`` asks for a random
one: nothing in a level depends on another pass of it, so any order must give the same
frame, and a test that renders in several orders finds dependencies the graph missed.
"""

from __future__ import annotations

import itertools
import random

import networkx as nx

from himalaya.graph.plan import Segment, Wait
from himalaya.graph.state import GraphState, Node, Use
from himalaya.graph.usage import slot_access
from himalaya.rhi.formats import FORMATS


def use_layout(state: GraphState, node: Node, u: Use) -> str | None:
    decl = state.decls[u.resource]
    is_depth = decl.image is not None and FORMATS[decl.image.format].depth
    return slot_access(u.slot, node.kind, is_depth=is_depth).layout


def build_dag(state: GraphState) -> nx.DiGraph:
    active = state.active_nodes()
    dag = nx.DiGraph()
    for n in active:
        dag.add_node(n.name, index=n.index)

    def edge(a: str, b: str, kind: str, resource: str) -> None:
        if a == b:
            return
        if dag.has_edge(a, b):
            dag.edges[a, b]["why"].append((kind, resource))
        else:
            dag.add_edge(a, b, why=[(kind, resource)])

    # a history is an image of its own this frame: only its readers' layouts order them
    per_resource: dict[tuple[str, bool], list[tuple[Node, Use]]] = {}
    for n in active:
        for u in n.uses:
            per_resource.setdefault((u.resource, u.history), []).append((n, u))
    layout_pairs: list[tuple[str, str, str]] = []
    for (name, history), all_pairs in per_resource.items():
        if state.decls[name].host:
            continue  # written on the host before the frame is submitted: orders nothing
        resource = f"{name}.history" if history else name
        atoms = state.atoms(name)
        for atom in atoms:
            pairs = all_pairs if len(atoms) == 1 else [
                (n, u) for n, u in all_pairs if u.sub is None or u.sub.overlaps(atom)]
            _order_atom(pairs, resource, edge)
            readers = [(n, u) for n, u in pairs if not u.writes]
            readers.sort(key=lambda p: p[0].index)
            for (a, ua), (b, ub) in itertools.combinations(readers, 2):
                if use_layout(state, a, ua) != use_layout(state, b, ub):
                    layout_pairs.append((a.name, b.name, resource))
    # Readers in different layouts must not share a level: the data order decides which
    # goes first where it already relates them, file order where it does not.
    for a, b, resource in layout_pairs:
        if a != b and not nx.has_path(dag, b, a):
            edge(a, b, "layout order", resource)
    # A pass recorded every frame (the UI overlay) runs last, alone in its level, so that
    # the passes it could have shared a level with stay recorded once.
    dynamic = [n.name for n in active if n.cls.records_every_frame]
    for d in dynamic:
        for n in active:
            if n.name not in dynamic and not nx.has_path(dag, d, n.name):
                edge(n.name, d, "runs after every replayed pass", "")
    return dag


def _order_atom(pairs: list[tuple[Node, Use]], resource: str, edge) -> None:
    """Creators first, then updates in file order; each reader after the last of those
    listed before it (creators always), and before the update that follows."""
    writers = [(n, u) for n, u in pairs if u.writes]
    writers.sort(key=lambda p: (not p[1].creates, p[0].index))
    for (a, _), (b, _) in itertools.pairwise(writers):
        edge(a.name, b.name, "write-after-write", resource)
    if not writers:
        return
    creators = sum(1 for _, u in writers if u.creates) or 1
    for r, _ in ((n, u) for n, u in pairs if not u.writes):
        k = creators - 1
        while k + 1 < len(writers) and writers[k + 1][0].index < r.index:
            k += 1
        edge(writers[k][0].name, r.name, "read-after-write", resource)
        if k + 1 < len(writers):
            edge(r.name, writers[k + 1][0].name, "write-after-read", resource)


def schedule(state: GraphState) -> GraphState:
    dag = build_dag(state)
    if not nx.is_directed_acyclic_graph(dag):
        cycle = nx.find_cycle(dag)
        steps = []
        for a, b in cycle:
            kind, res = dag.edges[a, b]["why"][0]
            steps.append(f"'{b}' reads '{res}' from '{a}'" if kind == "read-after-write"
                         else f"'{b}' follows '{a}' ({kind} of '{res}')")
        first = cycle[0][0]
        raise state.doc.error(
            ("passes", first), "dependency cycle: " + "; ".join(steps)
            + ". Break it by writing a new resource or reading a .history"
        )
    seed = state.options.random_order_seed
    shuffle = random.Random(seed).shuffle if seed is not None else None
    levels = []
    for gen in nx.topological_generations(dag):
        level = sorted(gen, key=lambda name: dag.nodes[name]["index"])
        if shuffle is not None:
            shuffle(level)
        levels.append(tuple(level))
    nodes = state.node_map
    queues = _assign_queues(state, levels, nodes)
    dynamic = {p for p, n in nodes.items() if n.cls.records_every_frame}
    segments = _segments(dag, levels, queues, dynamic)
    return state.with_(dag=dag, levels=tuple(levels), queues=queues, segments=segments)


def _assign_queues(
    state: GraphState, levels: list[tuple[str, ...]], nodes: dict[str, Node]
) -> dict[str, str]:
    """Compute passes go to the async compute queue when the device has one and either the
    file asks for it or (``auto``) the level also has graphics work to overlap with."""
    use_async = state.options.async_compute and bool(state.settings.get("async_compute", True))
    presented = state.doc.spec.outputs[0] if state.options.present else None
    stored_or_kept = {name for name, d in state.decls.items() if d.store}
    queues: dict[str, str] = {}
    for level in levels:
        has_graphics = any(nodes[p].kind != "compute" for p in level)
        for p in level:
            n = nodes[p]
            on_async = (
                use_async
                and n.kind == "compute"
                and (n.queue_pref == "async_compute" or (n.queue_pref == "auto" and has_graphics))
                # the swapchain image is acquired and presented on the graphics queue, and
                # persistent images are handed over at the end of the frame there
                and not any(u.resource == presented or u.resource in stored_or_kept
                            for u in n.uses)
            )
            queues[p] = "async_compute" if on_async else "graphics"
    return queues


def _segments(
    dag: nx.DiGraph, levels: list[tuple[str, ...]], queues: dict[str, str],
    dynamic: frozenset[str] | set[str] = frozenset(),
) -> tuple[Segment, ...]:
    """Split the frame into per-queue runs of levels; a run ends where one of its passes
    must wait for another queue. Waits only point to runs that start at an earlier level,
    so the submissions cannot deadlock. A level holding a pass that records every frame
    is a run of its own, so that re-recording it leaves the rest of the frame replayed."""
    segments: list[dict] = []
    open_seg: dict[str, dict] = {}
    seg_of: dict[str, dict] = {}
    for li, level in enumerate(levels):
        for queue in ("graphics", "async_compute"):
            passes = [p for p in level if queues[p] == queue]
            if not passes:
                continue
            waits: dict[int, str] = {}
            for p in passes:
                for pred in dag.predecessors(p):
                    if queues[pred] != queue:
                        waits[seg_of[pred]["index"]] = "ALL_COMMANDS"
            is_dynamic = any(p in dynamic for p in passes)
            seg = open_seg.get(queue)
            if seg is None or waits or is_dynamic or seg["dynamic"]:
                seg = {"index": len(segments), "queue": queue, "levels": [], "passes": [],
                       "waits": waits, "dynamic": is_dynamic}
                segments.append(seg)
                open_seg[queue] = seg
            seg["levels"].append(li)
            seg["passes"].extend(passes)
            for p in passes:
                seg_of[p] = seg
    return tuple(
        Segment(
            s["index"], s["queue"], tuple(s["levels"]), tuple(s["passes"]),
            tuple(Wait(segments[i]["queue"], i, st) for i, st in sorted(s["waits"].items())),
            s["dynamic"],
        )
        for s in segments
    )
