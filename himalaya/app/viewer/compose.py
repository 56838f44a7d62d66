"""What the viewer adds to a user's pipeline before compiling it: the ImGui overlay that
composites the display image into the swapchain image, and, when the graph picker shows
another image, the pass that turns that image into something displayable.

The user's file is not edited: the additions live in a derived document whose errors
still point into the user's file.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from typing import Any

from himalaya.graph.plan import Plan
from himalaya.graph.schema import PassSpec, PipelineDoc, split_history

SWAPCHAIN = "viewer_swapchain"
PICKED = "viewer_picked"
UI_PASS = "viewer_ui"
PICK_PASS = "viewer_pick"
VIEWER_PASSES = (UI_PASS, PICK_PASS)


@dataclass(frozen=True)
class Pick:
    """A graph image to show instead of the pipeline's output: ``resource`` (may end in
    ``.history``) and the image_view parameters that describe it."""

    resource: str
    params: tuple[tuple[str, Any], ...] = ()


def pick_for(plan: Plan, resource: str, params_of: Any = None, **view_params: Any) -> Pick:
    """A Pick of ``resource`` as the plan describes it (format, samples, layers, what it
    holds); ``params_of``: the executor's, so that exposure follows the frame's tonemap."""
    from himalaya.passes.ui.image_view import source_params

    params = {**source_params(plan, resource, params_of), **view_params}
    return Pick(resource, tuple(sorted(params.items())))


def displayable_images(plan: Plan) -> list[str]:
    """Images the picker offers: every image of the plan and the history of temporal ones,
    except the viewer's own."""
    out: list[str] = []
    for r in plan.resources:
        if r.type != "image" or r.name in (SWAPCHAIN, PICKED):
            continue
        out.append(r.name)
        if r.lifetime == "temporal":
            out.append(f"{r.name}.history")
    return out


def compose(doc: PipelineDoc, *, target_format: str, pick: Pick | None = None) -> PipelineDoc:
    """``doc`` with the viewer's passes appended; its first output becomes the swapchain
    image and the original outputs stay outputs (so nothing is culled differently)."""
    spec = doc.spec
    for name in (SWAPCHAIN, PICKED):
        if name in _resources(doc):
            raise doc.error(("passes",), f"'{name}' is reserved for the viewer")
    display = spec.outputs[0]
    passes = dict(spec.passes)
    if pick is not None:
        passes[PICK_PASS] = PassSpec(type="image_view", params=dict(pick.params),
                                     reads={"source": pick.resource}, writes={"out": PICKED})
        display = PICKED
    passes[UI_PASS] = PassSpec(type="imgui_overlay", params={"format": target_format},
                               reads={"background": display}, writes={"target": SWAPCHAIN})
    composed = spec.model_copy(update={"passes": passes,
                                       "outputs": [SWAPCHAIN, *spec.outputs]})
    key = f"{doc.content_hash}|{target_format}|{pick!r}".encode()
    return replace(doc, spec=composed,
                   content_hash=hashlib.blake2b(key, digest_size=16).hexdigest())


def _resources(doc: PipelineDoc) -> set[str]:
    names: set[str] = set()
    for p in doc.spec.passes.values():
        for res in (*p.reads.values(), *p.writes.values()):
            names.add(split_history(res)[0])
    return names
