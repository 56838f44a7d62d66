"""What the device can make, checked against a plan before anything is created: errors
name the YAML line of the resource override, or of the pass that declares the image."""

from __future__ import annotations

from typing import TYPE_CHECKING

from himalaya.graph.errors import GraphError
from himalaya.graph.plan import Plan
from himalaya.graph.state import GraphState

if TYPE_CHECKING:
    from himalaya.rhi.caps import Caps


def check_device_limits(caps: Caps, plan: Plan, state: GraphState) -> None:
    doc = state.doc
    for r in plan.resources:
        if r.type != "image":
            continue
        decl = state.decls.get(r.name)
        loc: tuple[str, ...] = (("resources", r.name) if r.name in doc.spec.resources
                                else ("passes", decl.creator) if decl and decl.creator
                                else ("passes",))
        if max(r.width, r.height) > caps.max_image_dimension_2d:
            raise doc.error(loc, f"'{r.name}' is {r.width}x{r.height}, but "
                            f"{caps.device_name} makes images of at most "
                            f"{caps.max_image_dimension_2d} on a side")
        if r.layers > caps.max_image_array_layers:
            raise doc.error(loc, f"'{r.name}' has {r.layers} layers, but "
                            f"{caps.device_name} allows at most {caps.max_image_array_layers}")
    supported = caps.msaa_sample_counts
    for r in plan.resources:
        if r.samples not in supported:
            raise GraphError(
                f"'{r.name}' needs {r.samples} samples, which {caps.device_name} "
                f"cannot render (it supports {', '.join(map(str, supported))}); "
                "set settings.msaa to one of those", file=doc.file)
