"""Automatic probe placement (a grid over the scene's bounds, thinned where nothing is
near), probe files (a YAML file a user writes, its mistakes named by file and line) and
what the bake measures around a probe (its parallax box, whether it is inside geometry),
all on the CPU against hand-built scenes and closed-form hit distances."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from himalaya.graph.errors import GraphError
from himalaya.scene.default_scene import default_scene
from himalaya.scene.probes.params import ProbeCaptureParams, ProbePlacementParams
from himalaya.scene.probes.placement import place_probes
from himalaya.scene.probes.probe import ReflectionProbe
from himalaya.scene.probes.probe_file import read_probe_file
from himalaya.scene.probes.proxy import cube_texel_directions, measure_probes
from himalaya.scene.procedural import box, plane
from himalaya.scene.scene_data import Instance, Material, Mesh, Primitive, SceneData
from tests.transforms import at

from ..ibl.cube_reference import texel_directions


def scene_of(*placed: tuple[Primitive, np.ndarray]) -> SceneData:
    s = SceneData(name="probes")
    s.materials = [Material()]
    for prim, transform in placed:
        s.meshes.append(Mesh(f"mesh{len(s.meshes)}", [replace(prim, material=0)]))
        s.instances.append(Instance(len(s.meshes) - 1, transform))
    return s


def positions(probes) -> np.ndarray:
    return np.array([p.position for p in probes])


def test_default_scene_gets_a_grid_inside_its_bounds():
    scene = default_scene()
    probes = place_probes(scene)
    lo, hi = scene.bounds()
    p = positions(probes)
    assert 1 <= len(probes) <= 64
    assert (p >= lo - 1e-6).all() and (p <= hi + 1e-6).all()
    assert all(q.box is None and q.origin == "auto" for q in probes)
    assert len({tuple(q) for q in p}) == len(p)  # no probe twice


def test_empty_space_between_two_objects_is_thinned():
    """Two boxes 40 m apart on a line: the grid along it has cells far from both, and no
    probe is kept there."""
    cube = box(1.0)
    scene = scene_of((cube, at((-20.0, 0.0, 0.0))), (cube, at((20.0, 0.0, 0.0))))
    probes = place_probes(scene, ProbePlacementParams(spacing=2.0))
    p = positions(probes)
    assert len(p) > 0
    # within a cell and its neighbour (2 spacings) of one box or the other
    assert (np.minimum(np.abs(p[:, 0] + 20.0), np.abs(p[:, 0] - 20.0)) <= 4.0 + 1e-6).all()
    assert not (np.abs(p[:, 0]) < 10.0).any()


def test_a_flat_scene_gets_a_layer_on_either_side():
    scene = scene_of((plane(4.0), at((0.0, 0.0, 0.0))))
    probes = place_probes(scene, ProbePlacementParams(spacing=1.0))
    ys = sorted({round(q.position[1], 9) for q in probes})
    assert ys == [-0.5, 0.5]  # half a spacing below and above, none on the plane
    assert len(probes) == 2 * 4 * 4


def test_too_many_probes_widen_the_grid():
    scene = scene_of((box(10.0), at((0.0, 0.0, 0.0))))
    # 20^3 cells at 0.5 m: a surface near every one
    dense = place_probes(scene, ProbePlacementParams(spacing=0.5, max_probes=1024))
    assert 64 < len(dense) <= 1024
    assert 1 <= len(place_probes(scene, ProbePlacementParams(spacing=0.5))) <= 64
    capped = place_probes(scene, ProbePlacementParams(spacing=0.5, max_probes=20))
    assert 1 <= len(capped) <= 20


def test_a_scene_without_triangles_is_an_error():
    with pytest.raises(ValueError, match="no triangles"):
        place_probes(SceneData())


def test_huge_and_far_scenes_place_finite_probes():
    scene = scene_of((box(1.0e5), at((1.0e7, -1.0e7, 3.0e6))))
    probes = place_probes(scene)
    assert len(probes) > 0 and np.isfinite(positions(probes)).all()


def test_capture_params_need_a_power_of_two_and_cap_the_mips():
    with pytest.raises(ValueError, match="power of 2"):
        ProbeCaptureParams(face_size=48)
    assert ProbeCaptureParams(face_size=8, mips=6).chain_mips == 4
    assert ProbeCaptureParams(face_size=64, mips=6).chain_mips == 6
    for name, field in ProbeCaptureParams.model_fields.items():
        assert field.description and field.json_schema_extra["unit"], name
    for name, field in ProbePlacementParams.model_fields.items():
        assert field.description and field.json_schema_extra["unit"], name


def test_cube_texel_directions_follow_the_vulkan_table():
    np.testing.assert_allclose(cube_texel_directions(4), texel_directions(4), atol=1e-12)


# --- what the bake measures ---------------------------------------------------------------

ROOM = (np.array([-2.0, 0.0, -1.0]), np.array([3.0, 2.5, 1.5]))


def room_hits(p: np.ndarray, n: int, open_top: bool = False,
              back: float = 0.0) -> np.ndarray:
    """The hits image the probe pass would measure at ``p`` inside ROOM: distance to the
    nearest wall along every texel's direction."""
    d = cube_texel_directions(n)
    lo, hi = ROOM
    with np.errstate(divide="ignore"):
        t = np.where(d > 0, (hi - p) / d, (lo - p) / d)
    t = np.where(d == 0, np.inf, t)
    dist = t.min(axis=-1)
    axis = t.argmin(axis=-1)
    hit = np.ones_like(dist)
    if open_top:  # no ceiling: rays leaving through y = hi escape
        hit[(axis == 1) & (d[..., 1] > 0)] = 0.0
    out = np.zeros((6, n, n, 4))
    out[..., 0] = np.where(hit > 0, dist, 0.0)
    out[..., 1] = hit
    out[..., 2] = back
    out[..., 3] = 16.0
    return out


def test_the_box_of_a_probe_in_a_room_is_the_room():
    p = np.array([0.5, 1.0, 0.2])
    probe = ReflectionProbe(tuple(p))
    scene_bounds = (ROOM[0] - 5.0, ROOM[1] + 5.0)
    (m,) = measure_probes((probe,), room_hits(p, 16)[None], scene_bounds, 0.1)
    assert m.valid and m.backface_share == 0.0
    np.testing.assert_allclose(m.probe.box[0], ROOM[0], atol=1e-9)
    np.testing.assert_allclose(m.probe.box[1], ROOM[1], atol=1e-9)
    assert m.probe.position == probe.position
    assert m.probe.open_faces == (False,) * 6


def test_a_face_whose_rays_escape_gets_the_scene_bounds_and_is_open():
    """Open: the raster path's lookups project no parallax through it (the sky is far)."""
    p = np.array([0.5, 1.0, 0.2])
    scene_bounds = (ROOM[0] - 5.0, ROOM[1] + 5.0)
    (m,) = measure_probes((ReflectionProbe(tuple(p)),), room_hits(p, 16, open_top=True)[None],
                          scene_bounds, 0.1)
    assert m.probe.box[1][1] == pytest.approx(scene_bounds[1][1])
    assert m.probe.box[1][0] == pytest.approx(ROOM[1][0])
    assert m.probe.open_faces == (False, False, True, False, False, False)  # +Y


def test_a_probe_seeing_back_faces_is_left_out_and_a_given_box_is_kept():
    p = np.array([0.5, 1.0, 0.2])
    given = ((-1.0, 0.0, -1.0), (1.0, 2.0, 1.0))
    probes = (ReflectionProbe(tuple(p)), ReflectionProbe(tuple(p), given, "probes.yaml"))
    hits = np.stack([room_hits(p, 8, back=0.6), room_hits(p, 8)])
    inside, kept = measure_probes(probes, hits, ROOM, 0.1)
    assert not inside.valid and inside.backface_share == pytest.approx(0.6)
    assert kept.valid and kept.probe.box == given and kept.probe.origin == "probes.yaml"


def test_a_probe_outside_the_bounds_is_inside_its_box():
    """A probe of the layer above a flat scene: its box still holds it."""
    p = np.array([0.0, 5.0, 0.0])
    hits = np.zeros((1, 6, 4, 4, 4))
    hits[..., 3] = 4.0  # every ray escapes
    (m,) = measure_probes((ReflectionProbe(tuple(p)),), hits, ROOM, 0.1)
    lo, hi = (np.array(b) for b in m.probe.box)
    assert (lo < p).all() and (p < hi).all() and m.valid


def test_a_probe_with_no_rays_is_left_out():
    hits = np.zeros((1, 6, 4, 4, 4))
    (m,) = measure_probes((ReflectionProbe((0.0, 1.0, 0.0)),), hits, ROOM, 0.1)
    assert not m.valid and np.isfinite(m.probe.box).all()


# --- probe files ----------------------------------------------------------------------------

def write(tmp_path, text: str):
    path = tmp_path / "probes.yaml"
    path.write_text(text)
    return path


def test_a_probe_file_is_read_with_its_boxes(tmp_path):
    path = write(tmp_path, """probes:
  - position: [0.0, 1.5, 0.0]
    box: {min: [-4, 0, -3], max: [4, 3, 3]}
  - position: [6, 1.5, 0]
""")
    a, b = read_probe_file(path)
    assert a.position == (0.0, 1.5, 0.0) and a.box == ((-4.0, 0.0, -3.0), (4.0, 3.0, 3.0))
    assert b.box is None and a.origin == b.origin == str(path)


@pytest.mark.parametrize(("text", "line", "message"), [
    ("probes:\n  - position: [0, 1, 0]\n    colour: red\n", 3, "unknown field 'colour'"),
    ("probes:\n  - {position: [0, 1]}\n", 2, "position: needs three numbers"),
    ("probes:\n  - {position: [0, 1, 2, 3]}\n", 2, "position: needs three numbers"),
    ("probes:\n  - position: [0, .nan, 0]\n", 2, "finite"),
    ("probes:\n  - position: [0, 1, 0]\n    box: {min: [1, 0, 0], max: [0, 2, 2]}\n", 3,
     "below"),
    ("probes:\n  - position: [9, 1, 0]\n    box: {min: [0, 0, 0], max: [2, 2, 2]}\n", 2,
     "inside its box"),
    ("probes: []\n", 1, "at least 1"),
    ("- [0, 1, 0]\n", 1, "mapping"),
], ids=["unknown_field", "short_vector", "long_vector", "nan", "inverted_box",
        "outside_box", "empty", "not_a_mapping"])
def test_probe_file_mistakes_name_file_and_line(tmp_path, text, line, message):
    path = write(tmp_path, text)
    with pytest.raises(GraphError) as info:
        read_probe_file(path)
    err = info.value
    assert str(path) in str(err) and message in str(err)
    assert err.line == line


def test_a_missing_probe_file_says_so(tmp_path):
    with pytest.raises(GraphError, match="cannot read probe file"):
        read_probe_file(tmp_path / "nowhere.yaml")


def test_one_probe_over_a_floor_is_the_one_above_it():
    scene = scene_of((plane(4.0), at((0.0, 0.0, 0.0))))
    (probe,) = place_probes(scene, ProbePlacementParams(max_probes=1))
    assert probe.position[1] > 0.0


def test_the_probe_table_holds_the_open_faces_as_bits():
    from himalaya.scene.gpu.probe_table import probe_table

    probe = ReflectionProbe((1.0, 2.0, 3.0), ((0.0, 0.0, 0.0), (4.0, 4.0, 4.0)),
                            open_faces=(False, False, True, False, False, True))
    row = probe_table((probe,))[0]
    assert tuple(row["position"]) == (1.0, 2.0, 3.0, float(4 + 32))
    assert tuple(row["box_max"][:3]) == (4.0, 4.0, 4.0)
