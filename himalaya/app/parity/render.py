"""Both paths' first-hit AOVs of one scene and view, from one Renderer (one GPU scene,
so instance and material indices mean the same in both)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from himalaya.app.parity.compare import FirstHit, MaterialFlags
from himalaya.app.parity.compose import FirstHitImages, compose_path_tracer, compose_raster
from himalaya.graph.schema import PipelineDoc
from himalaya.scene.scene_data import SceneData

PIPELINES = Path(__file__).resolve().parents[3] / "pipelines"
RASTER = PIPELINES / "raster.yaml"
PATH_TRACER = PIPELINES / "reference_pt.yaml"


def _read(renderer: Any, images: FirstHitImages) -> FirstHit:
    ex = renderer.executor
    h, w = renderer.size[1], renderer.size[0]

    def image(name: str) -> np.ndarray:
        return ex.readback(name).reshape(h, w, -1)

    prepass = images.prepass_normal
    return FirstHit(
        surface=image(images.surface).astype(np.uint32),
        depth=image(images.depth)[..., 0].astype(np.float32),
        normal=image(images.normal)[..., :3].astype(np.float32),
        albedo=image(images.albedo)[..., :4].astype(np.float32),
        prepass_normal=None if prepass is None else image(prepass)[..., :3].astype(np.float32),
    )


def material_flags(scene: SceneData) -> MaterialFlags:
    """Per GPU material index (the default material last, as the GPU scene lays them out)."""
    materials = list(scene.materials)
    blend = [m.alpha_mode == "BLEND" for m in materials] + [False]
    normal_mapped = ["normal" in m.textures for m in materials] + [False]
    return MaterialFlags(np.array(blend, bool), np.array(normal_mapped, bool))


def render_first_hits(
    scene: str | Path | SceneData | None,
    *,
    size: tuple[int, int] = (128, 128),
    camera: int | None = None,
    raster: str | Path = RASTER,
    path_tracer: str | Path = PATH_TRACER,
    ctx: Any = None,
) -> tuple[FirstHit, FirstHit, MaterialFlags]:
    """(raster, path tracer) first hits and the materials' flags. The raster path runs
    single-sampled, so that it samples pixel centres as the tracer's unjittered camera
    rays do."""
    from himalaya.app.errors import UsageError
    from himalaya.app.renderer import Renderer

    composed: dict[str, FirstHitImages] = {}

    def compose(doc: PipelineDoc) -> PipelineDoc:
        if any(p.type == "reference_pt" for p in doc.spec.passes.values()):
            doc, composed["pt"] = compose_path_tracer(doc)
        else:
            doc, composed["raster"] = compose_raster(doc)
        return doc

    with Renderer(scene, raster, size=size, env=None, camera=camera, settings={"msaa": 1},
                  compose=compose, ctx=ctx) as r:
        if not r.ctx.caps.ray_tracing:
            raise UsageError("the parity check needs a device with ray tracing")
        r.executor.render(1)
        raster_hit = _read(r, composed["raster"])
        r.set_pipeline(path_tracer)
        r.executor.render(1)
        pt_hit = _read(r, composed["pt"])
        flags = material_flags(r.scene)
    return raster_hit, pt_hit, flags
