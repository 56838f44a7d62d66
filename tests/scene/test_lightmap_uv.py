"""Lightmap UVs: xatlas unwraps that keep charts apart, density in texels per metre,
the file's TEXCOORD_1 kept where it is a lightmap set, and instance rectangles packed on
pages without overlap. Checked with numpy geometry written here, not with the unwrapper."""

from __future__ import annotations

import itertools
import logging
from dataclasses import replace

import networkx as nx
import numpy as np
import pytest

from himalaya.scene.lightmap import unwrap as unwrap_module
from himalaya.scene.lightmap.layout import prepare_lightmap_uvs
from himalaya.scene.lightmap.params import LightmapUVParams
from himalaya.scene.lightmap.unwrap import unwrap_mesh
from himalaya.scene.procedural import box, plane, uv_sphere
from himalaya.scene.scene_data import Instance, Mesh, SceneData


def translate_scale(t=(0.0, 0.0, 0.0), s=1.0) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] *= s
    m[:3, 3] = t
    return m


def scene_of(*meshes_and_transforms) -> SceneData:
    scene = SceneData(name="t")
    index = {}
    for mesh, transform in meshes_and_transforms:
        if id(mesh) not in index:
            index[id(mesh)] = len(scene.meshes)
            scene.meshes.append(mesh)
        scene.instances.append(Instance(index[id(mesh)], transform))
    return scene


def area2d(tri: np.ndarray) -> np.ndarray:
    a, b = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    return 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])


def charts(indices: np.ndarray) -> list[np.ndarray]:
    """Triangles grouped by shared vertices: xatlas splits vertices at chart seams, so
    these connected groups are its charts (or pieces of them)."""
    tris = indices.reshape(-1, 3)
    g = nx.Graph()
    g.add_nodes_from(range(len(tris)))
    by_vertex: dict[int, list[int]] = {}
    for t, tri in enumerate(tris):
        for v in tri:
            by_vertex.setdefault(int(v), []).append(t)
    for ts in by_vertex.values():
        g.add_edges_from(itertools.pairwise(ts))
    return [np.array(sorted(c)) for c in nx.connected_components(g)]


def covered_texels(tri_uv: np.ndarray, width: int, height: int) -> set[tuple[int, int]]:
    """Texels whose square a triangle touches (separating axis test in texel units)."""
    out: set[tuple[int, int]] = set()
    for tri in tri_uv * np.array([width, height]):
        lo = np.floor(tri.min(axis=0)).astype(int)
        hi = np.floor(tri.max(axis=0)).astype(int)
        edges = np.roll(tri, -1, axis=0) - tri
        normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
        for x in range(lo[0], hi[0] + 1):
            for y in range(lo[1], hi[1] + 1):
                square = np.array([[x, y], [x + 1, y], [x, y + 1], [x + 1, y + 1]], float)
                if all(_overlap(n, tri, square) for n in normals):
                    out.add((x, y))
    return out


def _overlap(axis: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    pa, pb = a @ axis, b @ axis
    return bool(pa.max() > pb.min() + 1e-9 and pb.max() > pa.min() + 1e-9)


@pytest.fixture
def cache(tmp_path):
    return tmp_path / "uv2"


def test_unwrapped_charts_keep_padding_between_them(cache):
    sphere, cube = uv_sphere(1.0, rings=8, segments=12), box(1.0)
    u = unwrap_mesh([sphere, cube], texels_per_unit=12.0, padding=2, cache_dir=cache)
    assert u.width > 0 and u.height > 0
    texel_sets = []
    for p in u.primitives:
        assert p.uv.min() >= 0.0 and p.uv.max() <= 1.0
        tri_uv = p.uv[p.indices.reshape(-1, 3)]
        for chart in charts(p.indices):
            texel_sets.append(covered_texels(tri_uv[chart], u.width, u.height))
    assert len(texel_sets) > 6  # the cube alone has several charts
    # padding 2: texels two charts touch, grown by one texel, never meet (so neither the
    # conservative G-buffer raster nor a bilinear lookup mixes two charts)
    grown = [{(x + dx, y + dy) for x, y in s for dx in (-1, 0, 1) for dy in (-1, 0, 1)}
             for s in texel_sets]
    for i in range(len(texel_sets)):
        for j in range(i + 1, len(texel_sets)):
            assert not (grown[i] & texel_sets[j]), (i, j)


def test_unwrap_keeps_triangles_and_attributes(cache):
    sphere = uv_sphere(0.5, rings=6, segments=10)
    u = unwrap_mesh([sphere], texels_per_unit=20.0, padding=2, cache_dir=cache)
    p = u.primitives[0]
    old = sphere.positions[sphere.indices.reshape(-1, 3)]
    new = sphere.positions[p.vertex_map[p.indices.reshape(-1, 3)]]
    np.testing.assert_array_equal(old, new)  # the same triangles, in the same order
    tri_uv = p.uv[p.indices.reshape(-1, 3)] * np.array([u.width, u.height])
    uv_area = area2d(tri_uv)
    assert (uv_area > 0).all()  # no triangle collapses in the atlas


def test_density_is_texels_per_metre_of_the_largest_instance(cache):
    cube = Mesh("cube", [box(1.0)])
    params = LightmapUVParams(texel_density=10.0, padding=2, page_size=512)
    prepared = prepare_lightmap_uvs(
        scene_of((cube, translate_scale()), (cube, translate_scale((5, 0, 0), 2.0))),
        params, cache)
    small, large = prepared.layout.placements
    assert small is not None and large is not None
    assert (small.width, small.height) == (large.width, large.height)
    p = prepared.scene.meshes[0].primitives[0]
    tri_uv = p.uv1[p.indices.reshape(-1, 3)] * np.array([large.width, large.height])
    texels = area2d(tri_uv)
    world_area_large = 6 * 2.0 ** 2
    assert texels.sum() == pytest.approx(world_area_large * 10.0 ** 2, rel=0.02)
    assert prepared.density[0] == pytest.approx(10.0)
    assert prepared.unwrapped == (0,)
    assert prepared.scene.lightmap is prepared.layout


def test_rectangles_never_overlap_and_stay_on_their_page(cache):
    cube, ball = Mesh("cube", [box(1.0)]), Mesh("ball", [uv_sphere(0.5, 8, 12)])
    items = [(cube, translate_scale((i, 0, 0), 1.0 + 0.5 * i)) for i in range(4)]
    items += [(ball, translate_scale((0, i, 0))) for i in range(5)]
    params = LightmapUVParams(texel_density=24.0, padding=3, page_size=128)
    layout = prepare_lightmap_uvs(scene_of(*items), params, cache).layout
    assert layout.pages >= 2  # 128-texel pages cannot hold them all
    rects = [p for p in layout.placements if p is not None]
    assert len(rects) == 9
    for r in rects:
        assert r.x >= 3 and r.y >= 3
        assert r.x + r.width <= 128 - 3 and r.y + r.height <= 128 - 3
    for a in rects:
        for b in rects:
            if a is b or a.page != b.page:
                continue
            apart_x = a.x + a.width + 2 * 3 <= b.x or b.x + b.width + 2 * 3 <= a.x
            apart_y = a.y + a.height + 2 * 3 <= b.y or b.y + b.height + 2 * 3 <= a.y
            assert apart_x or apart_y, (a, b)
    assert sum(layout.texels_per_page()) == sum(r.width * r.height for r in rects)
    r = rects[0]
    sx, sy, ox, oy = r.scale_offset(128)
    assert (ox * 128, oy * 128, (ox + sx) * 128, (oy + sy) * 128) == (
        r.x, r.y, r.x + r.width, r.y + r.height)


def test_a_file_lightmap_set_is_kept(cache):
    quad = replace(plane(2.0), uv1_from_file=True)
    quad = replace(quad, uv1=np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.5], [0.5, 0.5]],
                                      np.float32)[: len(quad.uv1)])
    prepared = prepare_lightmap_uvs(scene_of((Mesh("q", [quad]), translate_scale())),
                                    LightmapUVParams(texel_density=8.0), cache)
    assert prepared.unwrapped == ()
    kept = prepared.scene.meshes[0].primitives[0]
    np.testing.assert_array_equal(kept.uv1, quad.uv1)
    placement = prepared.layout.placements[0]
    assert placement is not None
    # 4 m^2 at 8 texels/m is 256 texels, spread over a quarter of the [0,1]^2 square
    assert placement.width == placement.height == 32


def test_a_file_uv_set_outside_the_unit_square_is_unwrapped(cache, caplog):
    quad = replace(plane(1.0), uv1_from_file=True)
    quad = replace(quad, uv1=quad.uv1 * 3.0 + 0.5)
    with caplog.at_level(logging.WARNING, logger="himalaya.lightmap"):
        prepared = prepare_lightmap_uvs(scene_of((Mesh("tiled", [quad]), translate_scale())),
                                        LightmapUVParams(), cache)
    assert prepared.unwrapped == (0,)
    assert "tiled" in caplog.text and "leaves [0, 1]" in caplog.text
    assert prepared.scene.meshes[0].primitives[0].uv1.max() <= 1.0


def test_an_oversized_mesh_shrinks_to_the_page(cache, caplog):
    floor = Mesh("floor", [plane(40.0)])
    params = LightmapUVParams(texel_density=64.0, padding=2, page_size=256)
    prepared = prepare_lightmap_uvs(scene_of((floor, translate_scale())), params, cache)
    p = prepared.layout.placements[0]
    assert p is not None and max(p.width, p.height) <= 256 - 4
    assert prepared.density[0] < 64.0 * 256 / (40 * 64)  # what fits, not what was asked


def test_an_instance_without_area_gets_no_rectangle(cache):
    cube = Mesh("cube", [box(1.0)])
    flat = translate_scale(s=1.0)
    flat[1, 1] = 0.0  # squashed: a box of no volume still has area, so squash it to a line
    flat[0, 0] = 0.0
    prepared = prepare_lightmap_uvs(scene_of((cube, flat)), LightmapUVParams(), cache)
    assert prepared.layout.placements == (None,) and prepared.layout.pages == 0


def test_unwraps_come_from_the_cache_and_a_damaged_entry_is_redone(cache, monkeypatch):
    ball = [uv_sphere(0.5, 6, 8)]
    first = unwrap_mesh(ball, 16.0, 2, cache)
    real = unwrap_module._unwrap

    def refuse(*args, **kwargs):
        raise AssertionError("unwrapped again although the cache holds the entry")

    monkeypatch.setattr(unwrap_module, "_unwrap", refuse)
    again = unwrap_mesh(ball, 16.0, 2, cache)
    assert (again.width, again.height) == (first.width, first.height)
    np.testing.assert_array_equal(again.primitives[0].uv, first.primitives[0].uv)
    (entry,) = cache.iterdir()
    entry.write_bytes(entry.read_bytes()[:-7])
    monkeypatch.setattr(unwrap_module, "_unwrap", real)
    redone = unwrap_mesh(ball, 16.0, 2, cache)
    np.testing.assert_array_equal(redone.primitives[0].uv, first.primitives[0].uv)
    # another density is another entry
    unwrap_mesh(ball, 8.0, 2, cache)
    assert len(list(cache.iterdir())) == 2


def test_params_are_checked():
    with pytest.raises(ValueError, match="texel_density"):
        LightmapUVParams(texel_density=0.0)
    with pytest.raises(ValueError, match="page_size"):
        LightmapUVParams(page_size=1000.5)  # type: ignore[arg-type]
