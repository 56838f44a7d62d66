"""What a pipeline file asks of the scene before it can run, read from the features its
passes require: lightmap UVs and an atlas layout and reflection probes (a bake pipeline's,
with the knobs of its settings), or the scene's bake (a pipeline that reads one). The
Renderer and `himalaya bake` prepare the scene with these."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from himalaya.app.errors import UsageError
from himalaya.scene.scene_data import SceneData

# the feature a pass that reads a bake requires (forward_baked)
BAKE_FEATURE = "lightmapped"


def pipeline_reads_bake(pipeline: str | Path) -> bool:
    found = required_features(pipeline)
    return found is not None and BAKE_FEATURE in found[1]


def find_bake_for(scene: SceneData, pipeline: str | Path, env: Any, bake: str | Path) -> Any:
    """The scene's bake (BakedScene) where the pipeline reads one and ``bake`` allows it;
    a scene already laid out for lightmaps (the bake's own) keeps its layout."""
    if str(bake) == "none" or scene.lightmap is not None:
        return None
    from himalaya.app.baked_scene import find_bake

    if not pipeline_reads_bake(pipeline):
        return None
    from himalaya.scene.environment import HDRLoadError

    try:
        return find_bake(scene, env, None if str(bake) == "auto" else bake)
    except HDRLoadError as exc:  # an environment file that cannot be read
        raise UsageError(str(exc)) from None


def required_features(pipeline: str | Path) -> tuple[Any, frozenset[str]] | None:
    """The pipeline document and the features its passes require (None: a file that does
    not load, which the executor then reports)."""
    try:
        info = Path(pipeline).stat()
    except OSError:
        return None
    return _parsed(str(pipeline), info.st_mtime_ns, info.st_size)


@functools.lru_cache(maxsize=8)
def _parsed(pipeline: str, mtime_ns: int, size: int) -> tuple[Any, frozenset[str]] | None:
    """_required_features of a file as it is at (mtime_ns, size): each knob's lookup
    shares one parse of it."""
    from himalaya.graph.errors import GraphError
    from himalaya.graph.registry import REGISTRY
    from himalaya.graph.schema import load_pipeline

    try:
        doc = load_pipeline(pipeline)
    except (GraphError, OSError):
        return None
    return doc, frozenset(f for p in doc.spec.passes.values()
                          for f in getattr(REGISTRY.get(p.type), "requires", ()))


def _knobs(model: Any, doc: Any, settings: dict[str, Any] | None, prefix: str,
           names: dict[str, str], pipeline: str | Path,
           name_of: Callable[[str], str] | None) -> Any:
    """``model`` from the settings named ``prefix + names[field]``, the caller's over the
    file's over the defaults; a bad value is a UsageError naming the setting (or
    ``name_of``'s name for it)."""
    from pydantic import ValidationError

    merged = {**doc.spec.settings, **(settings or {})}
    knobs = {field: merged[prefix + setting] for field, setting in names.items()
             if merged.get(prefix + setting) is not None}
    try:
        return model(**knobs)
    except ValidationError as e:
        first = e.errors()[0]
        knob = names[str(first["loc"][0])]
        where = name_of(knob) if name_of else f"{pipeline}: setting {prefix}{knob}"
        raise UsageError(f"{where}: {first['msg']}") from None


def lightmap_uv_params(pipeline: str | Path, settings: dict[str, Any] | None,
                       name_of: Callable[[str], str] | None = None) -> Any:
    """The lightmap UV knobs (LightmapUVParams) when the pipeline has passes that place
    lightmap texels (pipelines/bake.yaml), else None: the settings
    ``lightmap_texel_density``, ``lightmap_padding`` and ``lightmap_page_size``, the
    caller's over the file's over the defaults. ``name_of`` names a knob in an error
    (default: the pipeline file's setting)."""
    found = required_features(pipeline)
    if found is None or "lightmap_uvs" not in found[1]:
        return None
    from himalaya.scene.lightmap.params import LightmapUVParams

    names = {name: name for name in ("texel_density", "padding", "page_size")}
    return _knobs(LightmapUVParams, found[0], settings, "lightmap_", names, pipeline, name_of)


def probe_placement_params(pipeline: str | Path, settings: dict[str, Any] | None,
                           name_of: Callable[[str], str] | None = None) -> Any:
    """The probe placement knobs (ProbePlacementParams) when the pipeline has passes
    that capture reflection probes, else None: the settings ``probe_spacing`` and
    ``probe_max``, like lightmap_uv_params."""
    found = required_features(pipeline)
    if found is None or "reflection_probes" not in found[1]:
        return None
    from himalaya.scene.probes.params import ProbePlacementParams

    names = {"spacing": "spacing", "max_probes": "max"}
    return _knobs(ProbePlacementParams, found[0], settings, "probe_", names, pipeline,
                  name_of)


def probe_capture_params(pipeline: str | Path, settings: dict[str, Any] | None,
                         name_of: Callable[[str], str] | None = None) -> Any:
    """The probe capture knobs (ProbeCaptureParams) when the pipeline captures
    reflection probes, else None: the settings ``probe_face_size``, ``probe_mips`` and
    ``probe_filter_samples``, like lightmap_uv_params."""
    found = required_features(pipeline)
    if found is None or "reflection_probes" not in found[1]:
        return None
    from himalaya.scene.probes.params import ProbeCaptureParams

    names = {"face_size": "face_size", "mips": "mips", "filter_samples": "filter_samples"}
    return _knobs(ProbeCaptureParams, found[0], settings, "probe_", names, pipeline,
                  name_of)


def with_lightmap_uvs(scene: SceneData, pipeline: str | Path,
                       settings: dict[str, Any] | None) -> SceneData:
    """The scene with lightmap UVs and an atlas layout when the pipeline needs them and
    the scene has none yet."""
    if scene.lightmap is not None:
        return scene
    params = lightmap_uv_params(pipeline, settings)
    if params is None:
        return scene
    from himalaya.scene.lightmap.layout import prepare_lightmap_uvs

    return prepare_lightmap_uvs(scene, params).scene


def with_probes(scene: SceneData, pipeline: str | Path,
                 settings: dict[str, Any] | None) -> SceneData:
    """The scene with reflection probes on the automatic grid when the pipeline captures
    probes and the scene has none yet."""
    if scene.probes:
        return scene
    params = probe_placement_params(pipeline, settings)
    if params is None:
        return scene
    from himalaya.scene.probes.placement import place_probes

    try:
        return replace(scene, probes=place_probes(scene, params))
    except ValueError as exc:
        raise UsageError(f"{scene.source or 'the scene'}: {exc}") from None
