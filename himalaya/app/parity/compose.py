"""The pipeline files as the parity check compiles them: the user's passes unchanged, with
the first-hit outputs added and made outputs (so nothing they need is culled).

The raster file gets a ``surface_ids`` pass fed by the camera's culled draws (those its
depth prepass draws) and keeps the resolved depth and normal; the path tracer's pass
writes its ``surface_aov`` slots, one sample per pixel through the pixel centre.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace

from himalaya.graph.schema import PassSpec, PipelineDoc

SURFACE_PASS = "parity_surface_ids"
SURFACE, ALBEDO, NORMAL, DEPTH = ("parity_surface", "parity_albedo", "parity_normal",
                                  "parity_depth")


@dataclass(frozen=True)
class FirstHitImages:
    """Which graph images hold one path's first-hit AOVs; ``prepass_normal``: the raster
    path's own normal (its normal maps mip-filtered), None for the path tracer."""

    surface: str
    depth: str
    normal: str
    albedo: str
    prepass_normal: str | None = None

    @property
    def names(self) -> list[str]:
        return [n for n in (self.surface, self.depth, self.normal, self.albedo,
                            self.prepass_normal) if n is not None]


def _first(doc: PipelineDoc, type_name: str) -> tuple[str, PassSpec] | None:
    return next(((n, p) for n, p in doc.spec.passes.items() if p.type == type_name), None)


def _derived(doc: PipelineDoc, passes: dict[str, PassSpec], outputs: list[str]) -> PipelineDoc:
    spec = doc.spec.model_copy(update={"passes": passes,
                                       "outputs": list(dict.fromkeys(outputs))})
    key = f"{doc.content_hash}|parity".encode()
    return replace(doc, spec=spec, content_hash=hashlib.blake2b(key, digest_size=16).hexdigest())


def compose_raster(doc: PipelineDoc) -> tuple[PipelineDoc, FirstHitImages]:
    prepass = _first(doc, "depth_prepass")
    resolve = _first(doc, "depth_resolve")
    if prepass is None or resolve is None or "normal" not in resolve[1].writes:
        raise doc.error(("passes",), "the parity check needs a raster pipeline with a "
                        "depth_prepass and a depth_resolve that writes depth and normal")
    commands = prepass[1].reads.get("commands")
    if commands is None:
        raise doc.error(("passes", prepass[0]), "the depth prepass reads no 'commands'")
    passes = dict(doc.spec.passes)
    for name in (SURFACE_PASS,):
        if name in passes:
            raise doc.error(("passes", name), f"'{name}' is reserved for the parity check")
    passes[SURFACE_PASS] = PassSpec(
        type="surface_ids", reads={"commands": commands},
        writes={"surface": SURFACE, "albedo": ALBEDO, "normal": NORMAL,
                "depth": f"{SURFACE_PASS}_depth"})
    images = FirstHitImages(SURFACE, resolve[1].writes["depth"], NORMAL, ALBEDO,
                            resolve[1].writes["normal"])
    outputs = [*doc.spec.outputs, *images.names]
    return _derived(doc, passes, outputs), images


def compose_path_tracer(doc: PipelineDoc) -> tuple[PipelineDoc, FirstHitImages]:
    found = _first(doc, "reference_pt")
    if found is None:
        raise doc.error(("passes",), "the parity check needs a reference_pt pass")
    name, spec = found
    passes = dict(doc.spec.passes)
    passes[name] = spec.model_copy(update={
        # the first hit alone, through pixel centres: no bounces, no jitter
        "params": {**spec.params, "surface_aov": True, "jitter": False, "max_bounces": 0},
        "writes": {**spec.writes, "surface": SURFACE, "depth": DEPTH}})
    images = FirstHitImages(SURFACE, DEPTH, spec.writes["normal"], spec.writes["albedo"])
    outputs = [*doc.spec.outputs, *images.names]
    return _derived(doc, passes, outputs), images
