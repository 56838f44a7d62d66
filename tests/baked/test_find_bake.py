"""Finding a scene's bake for the raster path (himalaya.app.baked_scene): the bake of
this scene, under this environment, laid out as this himalaya lays the scene out, or
none with a warning that says why; and the per-draw table the shader reads."""

from __future__ import annotations

import logging
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest

from himalaya.app.baked_scene import find_bake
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
from himalaya.scene.environment import environment_identity
from himalaya.scene.gpu.lightmap_draws import draw_lightmap_table
from himalaya.scene.lightmap.layout import prepare_lightmap_uvs
from himalaya.scene.lightmap.params import LightmapUVParams
from himalaya.scene.procedural import box, plane
from himalaya.scene.scene_data import Instance, Material, Mesh, SceneData

PARAMS = LightmapUVParams(texel_density=4.0, padding=2, page_size=64)
OPEN_TOP = (False, False, True, False, False, False)


def small_scene() -> SceneData:
    s = SceneData(name="small", materials=[Material()])
    s.meshes = [Mesh("floor", [plane(4.0)]), Mesh("box", [box(1.0)])]
    lift = np.eye(4)
    lift[1, 3] = 0.5
    s.instances = [Instance(0, np.eye(4)), Instance(1, lift)]
    return s


def write_fake_bake(folder: Path, scene: SceneData, env: str = "sky",
                    shift: int = 0) -> Path:
    """A whole bake folder of ``scene`` (texels of 1 W/m², one probe) as `himalaya bake`
    lays it out; ``shift`` moves the first placement (another layout)."""
    layout = prepare_lightmap_uvs(scene, PARAMS).scene.lightmap
    assert layout is not None and layout.pages == 1
    placements = [None if p is None else PlacementRecord(**asdict(p))
                  for p in layout.placements]
    placements[0] = placements[0].model_copy(update={"x": placements[0].x + shift})
    n = PARAMS.page_size
    page = {name: np.ones((n, n, 4), np.float32) for name in LIGHT_IMAGES}
    files = {page_files(0)[name]: float_ktx2([page[name]], "rgba16f") for name in page}
    cube = [np.full((6, s, s, 4), 0.5, np.float32) for s in (4, 2, 1)]
    files[probe_file(0)] = float_ktx2(cube, "rgba16f", faces=6)
    manifest = BakeManifest(
        scene_hash=scene_content_hash(scene), scene="small", environment=env,
        settings=BakeSettings(spp=1, texel_density=PARAMS.texel_density,
                              padding=PARAMS.padding, page_size=n, max_bounces=1, clamp=0.0,
                              dilate_radius=1, denoised=False),
        samples=1, seconds=0.1, device="test",
        pages=[PageRecord(index=0, files=page_files(0),
                          formats=dict.fromkeys(LIGHT_IMAGES, "rgba16f"),
                          covered_texels=1, valid_texels=1)],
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


def test_the_bake_of_the_scene_gives_its_layout_and_probes(tmp_path):
    scene = small_scene()
    found = find_bake(scene, "sky", write_fake_bake(tmp_path / "bake", scene))
    assert found is not None
    assert found.scene.lightmap == prepare_lightmap_uvs(scene, PARAMS).scene.lightmap
    (probe,) = found.scene.probes
    assert probe.box == ((-2.0, 0.0, -2.0), (2.0, 3.0, 2.0)) and probe.open_faces == OPEN_TOP
    assert found.settings() == {"probe_mips": 3}
    assert found.bake.pages[0]["irradiance"].shape == (64, 64, 4)


@pytest.mark.parametrize("case, phrase", [
    ("environment", "baked under environment sky, this render uses none"),
    ("layout", "atlas layout is not the one"),
    ("stale", "another version of the scene"),
])
def test_a_bake_that_does_not_fit_is_ignored_saying_why(tmp_path, caplog, case, phrase):
    scene = small_scene()
    folder = write_fake_bake(tmp_path / "bake", scene, shift=1 if case == "layout" else 0)
    looked_for = scene
    if case == "stale":  # the scene changed since: a box moved
        moved = np.array(scene.instances[1].transform)
        moved[0, 3] += 0.25
        looked_for = replace(scene, instances=[scene.instances[0],
                                               Instance(1, moved)])
    with caplog.at_level(logging.WARNING, logger="himalaya.bake"):
        found = find_bake(looked_for, "none" if case == "environment" else "sky", folder)
    assert found is None
    assert phrase in caplog.text, caplog.text


def test_a_named_folder_without_a_bake_is_said(tmp_path, caplog):
    scene = small_scene()
    with caplog.at_level(logging.WARNING, logger="himalaya.bake"):
        assert find_bake(scene, "sky", tmp_path / "missing") is None
    assert "no bake in" in caplog.text and "missing" in caplog.text


def test_environment_identity(tmp_path):
    hdr = tmp_path / "a.hdr"
    hdr.write_bytes(b"#?RADIANCE\n")
    copy = tmp_path / "b.hdr"
    copy.write_bytes(hdr.read_bytes())
    assert environment_identity(None) == environment_identity("none") == "none"
    assert environment_identity("sky") == "sky"
    assert environment_identity(hdr) == environment_identity(copy)  # content, not name
    assert environment_identity(hdr).startswith("hdr:")
    a = np.zeros((4, 8, 3), np.float32)
    assert environment_identity(a) != environment_identity(a + 1.0)
    with pytest.raises(ValueError, match="cannot read"):
        environment_identity(tmp_path / "absent.hdr")


def test_the_draw_table_has_a_row_per_draw():
    from himalaya.scene.gpu.build import build_arrays

    scene = small_scene()
    prepared = prepare_lightmap_uvs(scene, PARAMS).scene
    layout = prepared.lightmap
    draws = build_arrays(prepared).draws
    table = draw_lightmap_table(draws, layout)
    assert len(table) == len(draws)
    for row, d in zip(table, draws, strict=True):
        p = layout.placements[int(d["instance"])]
        assert row["lightmapped"] == 1 and row["page"] == p.page
        np.testing.assert_allclose(row["scale_offset"], p.scale_offset(layout.page_size))
    gone = replace(layout, placements=(None, *layout.placements[1:]))
    table = draw_lightmap_table(draws, gone)
    assert [int(r["lightmapped"]) for r, d in zip(table, draws, strict=True)
            if int(d["instance"]) == 0] == [0]
