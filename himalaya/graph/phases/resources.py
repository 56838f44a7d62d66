"""Phase 5: resources. Each image's lifetime, size and usage, derived from the declarations.

- imported: owned outside the graph (the swapchain image when presenting, or a
  persistent image from the store, up to date: read only);
- persistent: made here and kept in the store across plans, for this content;
- temporal: some pass reads its ``.history``: two images, swapped every frame;
- managed: sized relative to the viewport (directly or through the image its size is a
  fraction of), so recreated on resize;
- per_frame: a buffer the host writes every frame (``host_uniform``): one host-visible
  copy per frame in flight, the one of the frame being filled;
- fixed: an absolute size, the same whatever the viewport (persistent or not, any
  image used up within a frame may share memory: see the aliasing phase).
"""

from __future__ import annotations

from himalaya.graph.plan import Resource
from himalaya.graph.state import GraphState
from himalaya.graph.usage import BUFFER_USAGE_FLAGS, IMAGE_USAGE_FLAGS


def resources(state: GraphState) -> GraphState:
    active = state.active_nodes()
    order = {name: i for i, level in enumerate(state.levels) for name in level}
    active.sort(key=lambda n: (order[n.name], n.index))
    presented = state.doc.spec.outputs[0] if state.options.present else None
    out: dict[str, Resource] = {}
    for name, decl in state.decls.items():
        uses = [(n, u) for n in active for u in n.uses if u.resource == name]
        if not uses:
            continue
        temporal = any(u.history for _, u in uses)
        # active is in level order: the first and last levels that use it
        levels = (order[uses[0][0].name], order[uses[-1][0].name])
        writers = tuple(dict.fromkeys(n.name for n, u in uses if u.writes))
        readers = tuple(dict.fromkeys(n.name for n, u in uses if not u.writes))
        if decl.image is not None:
            img = decl.image
            ext = state.extents[name]
            # any image can be read back (outputs, debug views, tests) or blitted
            flags = {IMAGE_USAGE_FLAGS[u.slot.usage] for _, u in uses} | {"TRANSFER_SRC"}
            if temporal:
                flags.add("TRANSFER_DST")  # history is cleared before its first frame
            if name == presented or decl.store == "stored":
                lifetime = "imported"
            elif decl.store == "persistent":
                lifetime = "persistent"
            elif temporal:
                lifetime = "temporal"
            elif ext.viewport_relative:
                lifetime = "managed"
            else:
                lifetime = "fixed"
            out[name] = Resource(
                name, "image", lifetime, img.format, img.size.describe(), ext.width, ext.height,
                img.samples, ext.layers, ext.mips, 0, tuple(sorted(flags)), None, writers,
                readers, cube=img.cube, levels=levels, store=decl.store, key=decl.key,
            )
        else:
            buf = decl.buffer
            assert buf is not None
            flags = {BUFFER_USAGE_FLAGS[u.slot.usage] for _, u in uses}
            if name in state.doc.spec.outputs:
                flags.add("TRANSFER_SRC")
            if temporal:
                flags.add("TRANSFER_DST")
            if decl.host:
                lifetime = "per_frame"
            elif temporal:
                lifetime = "temporal"
            else:
                lifetime = "managed" if buf.is_relative else "fixed"
            size = buf.describe()
            out[name] = Resource(
                name, "buffer", lifetime, None, size, 0, 0, 1, 1, 1,
                buf.resolve(state.options.viewport), tuple(sorted(flags)), None, writers, readers,
                levels=levels,
            )
    return state.with_(resources=out)
