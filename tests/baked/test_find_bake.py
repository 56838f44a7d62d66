"""Finding a scene's bake for the raster path (himalaya.app.baked_scene): the bake of
this scene, under this environment, laid out as this himalaya lays the scene out, or
none with a warning that says why; and the per-draw table the shader reads."""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np
import pytest

from himalaya.app.baked_scene import find_bake
from himalaya.scene.environment import environment_identity
from himalaya.scene.gpu.lightmap_draws import draw_lightmap_table
from himalaya.scene.lightmap.layout import prepare_lightmap_uvs
from himalaya.scene.scene_data import Instance
from tests.baked.fake_bake import OPEN_TOP, PARAMS, small_scene, write_fake_bake


def test_the_bake_of_the_scene_gives_its_layout_and_probes(tmp_path):
    scene = small_scene()
    found = find_bake(scene, "sky", write_fake_bake(tmp_path / "bake", scene))
    assert found is not None
    assert found.scene.lightmap == prepare_lightmap_uvs(scene, PARAMS).scene.lightmap
    (probe,) = found.scene.probes
    assert probe.box == ((-2.0, 0.0, -2.0), (2.0, 3.0, 2.0)) and probe.open_faces == OPEN_TOP
    assert found.settings() == {"probe_mips": 3}
    n = PARAMS.page_size
    assert found.bake.pages[0]["irradiance"].shape == (n, n, 4)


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
    with pytest.raises(ValueError, match="no such HDR file"):
        environment_identity(tmp_path / "absent.hdr")
    device = tmp_path / "zero.hdr"
    device.symlink_to("/dev/zero")
    with pytest.raises(ValueError, match="not a regular file"):  # never read: no end
        environment_identity(device)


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
