"""Phase 7: plan. Freeze the state into pure data the executor and the CLI read."""

from __future__ import annotations

from himalaya.graph.plan import PARAMS_SLOT, CulledPass, Plan, PlannedPass, PlannedSlot
from himalaya.graph.state import GraphState


def plan(state: GraphState) -> Plan:
    nodes = state.node_map
    passes = []
    order = 0
    for li, level in enumerate(state.levels):
        for name in level:
            n = nodes[name]
            wired = {u.slot.name: u for u in n.uses}
            slots = []
            binding = 0
            for slot in n.slots:
                u = wired.get(slot.name)
                kind = slot.descriptor_kind
                mips = layers = None
                if u is not None and u.sub is not None:
                    ext = state.extents[u.resource]
                    if u.sub.mips != ext.mips:
                        mips = (u.sub.mip, u.sub.mips)
                    if u.sub.layers != ext.layers:
                        layers = (u.sub.layer, u.sub.layers)
                slots.append(PlannedSlot(
                    slot.name, u.resource if u else None, slot.usage.value,
                    bool(u and u.history), kind, binding if kind else None, mips, layers))
                if kind:
                    binding += 1
            if n.cls.uniform_params:
                # the Params block, owned by the executor (himalaya.graph.uniforms)
                slots.append(PlannedSlot(PARAMS_SLOT, None, "uniform", False,
                                         "uniform_buffer", binding))
                binding += 1
            roles = tuple((role, wired[slot].resource) for role, slot in n.cls.roles.items()
                          if slot in wired)
            passes.append(PlannedPass(
                name, n.type_name, n.kind, li, state.queues[name], order, tuple(slots), roles))
            order += 1
    culled = tuple(
        CulledPass(n.name, n.type_name, state.culled[n.name])
        for n in state.nodes if n.name in state.culled
    )
    return Plan(
        pipeline=state.doc.spec.pipeline,
        file=state.doc.file,
        viewport=state.options.viewport,
        features=tuple(sorted(state.options.features)),
        passes=tuple(passes),
        culled=culled,
        resources=tuple(state.resources.values()),
        barriers=state.barriers,
        segments=state.segments,
        outputs=tuple(state.doc.spec.outputs),
        present=state.options.present,
        levels=state.levels,
        **({"memory": state.memory} if state.memory is not None else {}),
    )
