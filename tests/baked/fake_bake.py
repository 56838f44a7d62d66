"""A bake folder written without baking: a small scene's layout as `himalaya bake` lays it
out, uniform texels and one probe, for the tests of reading a bake."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from himalaya.scene.bake_store import (
    LIGHT_IMAGES,
    BakeManifest,
    BakeSettings,
    PageRecord,
    PlacementRecord,
    ProbeRecord,
    ProbeSettings,
    float_ktx2,
    page_files,
    probe_file,
    write_bake,
)
from himalaya.scene.content_hash import scene_content_hash
from himalaya.scene.lightmap.layout import prepare_lightmap_uvs
from himalaya.scene.lightmap.params import LightmapUVParams
from himalaya.scene.procedural import box, plane
from himalaya.scene.scene_data import Instance, Material, Mesh, SceneData

PARAMS = LightmapUVParams(texel_density=4.0, padding=2, page_size=256)
OPEN_TOP = (False, False, True, False, False, False)


def small_scene() -> SceneData:
    s = SceneData(name="small", materials=[Material()])
    s.meshes = [Mesh("floor", [plane(4.0)]), Mesh("box", [box(1.0)])]
    lift = np.eye(4)
    lift[1, 3] = 0.5
    s.instances = [Instance(0, np.eye(4)), Instance(1, lift)]
    return s


def write_fake_bake(folder: Path, scene: SceneData, env: str = "sky",
                    shift: int = 0, texels: dict[str, float] | None = None,
                    radiance: float = 0.5) -> Path:
    """A whole bake folder of ``scene`` (texels of 1 W/m², one probe of ``radiance``) as
    `himalaya bake` lays it out; ``shift`` moves the first placement (another layout);
    ``texels``: another value for every texel of the images named."""
    layout = prepare_lightmap_uvs(scene, PARAMS).scene.lightmap
    assert layout is not None
    placements = [None if p is None else PlacementRecord(**asdict(p))
                  for p in layout.placements]
    if shift:
        placements[0] = placements[0].model_copy(update={"x": placements[0].x + shift})
    n = PARAMS.page_size
    page = {name: np.full((n, n, 4), (texels or {}).get(name, 1.0), np.float32)
            for name in LIGHT_IMAGES}
    files = {page_files(i)[name]: float_ktx2([page[name]], "rgba16f")
             for i in range(layout.pages) for name in page}
    cube = [np.full((6, s, s, 4), radiance, np.float32) for s in (4, 2, 1)]
    files[probe_file(0)] = float_ktx2(cube, "rgba16f", faces=6)
    manifest = BakeManifest(
        scene_hash=scene_content_hash(scene), scene="small", environment=env,
        settings=BakeSettings(spp=1, texel_density=PARAMS.texel_density,
                              padding=PARAMS.padding, page_size=n, max_bounces=1, clamp=0.0,
                              dilate_radius=1, denoised=False),
        samples=1, seconds=0.1, device="test",
        pages=[PageRecord(index=i, files=page_files(i),
                          formats=dict.fromkeys(LIGHT_IMAGES, "rgba16f"),
                          covered_texels=1, valid_texels=1) for i in range(layout.pages)],
        placements=placements,
        probes=[ProbeRecord(index=0, file=probe_file(0), format="rgba16f",
                            position=(0.0, 1.0, 0.0), box_min=(-2.0, 0.0, -2.0),
                            box_max=(2.0, 3.0, 2.0), origin="auto", backface_share=0.0,
                            open_faces=OPEN_TOP)],
        probe_settings=ProbeSettings(face_size=4, mips=3, filter_samples=1, max_bounces=1,
                                     clamp=0.0, backface_threshold=0.1, placed=1,
                                     left_out=0))
    write_bake(folder, manifest, files)
    return folder
