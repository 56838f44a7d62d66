"""Finding a scene's bake for a pipeline that reads one (pipelines/raster.yaml), and the
scene as the bake laid it out.

A bake is found by the scene's content hash ($XDG_CACHE_HOME/himalaya/bake/<hash>, or a
folder given) and used only when it is whole, of this scene (load_bake checks both),
baked under the environment the render uses, and laid out as this himalaya lays the
scene out from the bake's settings (the lightmap UVs come from the same cached unwrap;
another xatlas could place charts elsewhere). Anything else is said in a warning and the
render goes on without the bake: its passes are culled with their reason.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from himalaya.scene.bake_store import LoadedBake, default_bake_dir, load_bake
from himalaya.scene.scene_data import SceneData

log = logging.getLogger("himalaya.bake")


@dataclass(frozen=True)
class BakedScene:
    scene: SceneData  # with the bake's lightmap UVs and layout, and its kept probes
    bake: LoadedBake

    def settings(self) -> dict[str, Any]:
        """What the reading passes size themselves by."""
        probe = self.bake.manifest.probe_settings
        return {"probe_mips": probe.mips if probe is not None else 1}


def find_bake(scene: SceneData, env: Any, folder: str | Path | None = None
              ) -> BakedScene | None:
    """The scene's bake (in ``folder``, or the cache's folder for its content hash) laid
    onto the scene, or None, with a warning where one exists that cannot be used.
    ``env``: the render's environment, as Renderer takes it (its identity, which hashes
    an .hdr file's bytes, is taken only once a bake is there to compare it with)."""
    from himalaya.scene.content_hash import scene_content_hash
    from himalaya.scene.environment import environment_identity
    from himalaya.scene.lightmap.layout import prepare_lightmap_uvs
    from himalaya.scene.lightmap.params import LightmapUVParams
    from himalaya.scene.probes.probe import ReflectionProbe

    scene_hash = scene_content_hash(scene)
    where = Path(folder) if folder is not None else default_bake_dir(scene_hash)
    bake = load_bake(where, scene_hash)
    if bake is None:
        if folder is not None and not (where / "manifest.json").exists():
            log.warning("no bake in %s (no manifest.json): rendering without one", where)
        return None
    manifest = bake.manifest
    environment = environment_identity(env)
    if manifest.environment != environment:
        log.warning("bake in %s ignored: it was baked under environment %s, this render "
                    "uses %s; bake again with the same --env", where,
                    _short(manifest.environment), _short(environment))
        return None
    s = manifest.settings
    params = LightmapUVParams(texel_density=s.texel_density, padding=s.padding,
                              page_size=s.page_size)
    prepared = prepare_lightmap_uvs(scene, params).scene
    assert prepared.lightmap is not None
    laid = [None if p is None else asdict(p) for p in prepared.lightmap.placements]
    baked = [None if p is None else p.model_dump() for p in manifest.placements]
    if laid != baked or prepared.lightmap.pages != len(manifest.pages):
        log.warning("bake in %s ignored: its atlas layout is not the one this himalaya "
                    "lays out for the scene (another version of xatlas or of the layout); "
                    "bake again", where)
        return None
    from himalaya.scene.probes.irradiance import irradiance_sh9

    probes = tuple(ReflectionProbe(tuple(p.position), (tuple(p.box_min), tuple(p.box_max)),
                                   p.origin, tuple(p.open_faces),
                                   tuple(float(c) for c in irradiance_sh9(mips[0][..., :3])
                                         .ravel()))
                   for p, mips in zip(manifest.probes, bake.probes, strict=True))
    return BakedScene(replace(prepared, probes=probes), bake)


def _short(identity: str) -> str:
    kind, _, digest = identity.partition(":")
    return f"{kind} {digest[:12]}" if digest else kind
