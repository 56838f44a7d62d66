"""The parity scenes on the CPU: they load, have the structure they are named for, the
camera sees what the parity test expects (coverage, no culled back faces), and each twin
pair holds the same world-space triangles."""

from __future__ import annotations

import numpy as np
import pygltflib
import pytest

from himalaya.scene.gltf import load_gltf
from himalaya.scene.scene_data import SceneData
from tests.scene.checks import assert_valid_scene

from .scenes import ParityScene, stress_scenes, twins
from .test_parity import STRESS, TWINS

ALL = STRESS + tuple(f"{t}_{side}" for t in TWINS for side in ("original", "twin"))
RES = 64  # ray-cast image size


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ParityScene]:
    folder = tmp_path_factory.mktemp("parity")
    out = {s.name: s for s in stress_scenes(folder / "stress")}
    for a, b, what in twins(folder / "twins"):
        assert what
        out[a.name], out[b.name] = a, b
    assert set(out) == set(ALL)
    return out


@pytest.fixture(scope="module")
def loaded(written: dict[str, ParityScene]) -> dict[str, SceneData]:
    return {name: load_gltf(s.path) for name, s in written.items()}


def world_triangles(scene: SceneData) -> tuple[np.ndarray, list[tuple[int, int, int, int]]]:
    """(T, 3, 3) world-space corners and, per triangle, (instance, mesh, primitive,
    triangle in the primitive)."""
    tris, where = [], []
    for k, inst in enumerate(scene.instances):
        for j, prim in enumerate(scene.meshes[inst.mesh].primitives):
            p = prim.positions.astype(np.float64) @ inst.transform[:3, :3].T
            p += inst.transform[:3, 3]
            t = p[prim.indices.reshape(-1, 3)]
            tris.append(t)
            where += [(k, inst.mesh, j, n) for n in range(len(t))]
    return np.concatenate(tris), where


def ray_cast(scene: SceneData, res: int = RES) -> dict[str, np.ndarray]:
    """First hits of one ray per pixel through the scene's first camera into a square image,
    with MASK materials' alpha test: triangle index (-1: sky), distance along the ray, and
    whether the hit is a single-sided back face (which a rasterizer would cull)."""
    cam = scene.cameras[0]
    tan = np.tan(cam.yfov / 2.0)
    aspect = cam.aspect or 1.0
    c = (np.arange(res) + 0.5) / res * 2.0 - 1.0
    x, y = np.meshgrid(c * tan * aspect, -c * tan)
    d = np.stack([x, y, -np.ones_like(x)], -1).reshape(-1, 3) @ cam.transform[:3, :3].T
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = cam.transform[:3, 3]

    tris, where = world_triangles(scene)
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    pvec = np.cross(d[:, None], e2[None])
    det = np.einsum("tc,rtc->rt", e1, pvec)
    inv = 1.0 / np.where(np.abs(det) > 1e-12, det, np.inf)
    tvec = o - v0
    u = np.einsum("tc,rtc->rt", tvec, pvec) * inv
    qvec = np.cross(tvec, e1)
    v = np.einsum("rc,tc->rt", d, qvec) * inv
    t = np.einsum("tc,tc->t", e2, qvec)[None] * inv
    hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > cam.znear)

    for r, ti in zip(*np.nonzero(hit), strict=True):  # alpha test, only where it matters
        _, mi, j, n = where[ti]
        prim = scene.meshes[mi].primitives[j]
        if prim.material < 0 or scene.materials[prim.material].alpha_mode != "MASK":
            continue
        m = scene.materials[prim.material]
        corner = prim.indices.reshape(-1, 3)[n]
        bary = np.array([1 - u[r, ti] - v[r, ti], u[r, ti], v[r, ti]])
        alpha = m.base_color[3] * float(bary @ prim.colors[corner, 3])
        ref = m.textures.get("base_color")
        if ref is not None:
            uv = bary @ (prim.uv1 if ref.texcoord else prim.uv0)[corner]
            uv = (ref.transform.matrix() @ [uv[0], uv[1], 1.0])[:2]
            px = scene.images[scene.textures[ref.texture].image].pixels
            h, w = px.shape[:2]
            alpha *= px[int(np.floor(uv[1] * h)) % h, int(np.floor(uv[0] * w)) % w, 3] / 255
        hit[r, ti] = alpha >= m.alpha_cutoff

    dist = np.where(hit, t, np.inf)
    first = np.argmin(dist, axis=1)
    any_hit = np.isfinite(dist.min(axis=1))
    tri = np.where(any_hit, first, -1)
    # Front faces wind counter-clockwise; a mirroring instance flips that.
    flip = np.array([np.sign(np.linalg.det(scene.instances[w[0]].transform[:3, :3]))
                     for w in where])
    facing = np.einsum("tc,rc->rt", np.cross(e1, e2) * flip[:, None], d)
    back = np.zeros(len(d), bool)
    for r in np.nonzero(any_hit)[0]:
        _, mi, j, _ = where[tri[r]]
        mat = scene.meshes[mi].primitives[j].material
        double = mat >= 0 and scene.materials[mat].double_sided
        back[r] = facing[r, tri[r]] > 0 and not double
    return {"tri": tri.reshape(res, res), "depth": dist.min(axis=1).reshape(res, res),
            "back": back.reshape(res, res)}


def triangle_count(scene: SceneData) -> int:
    return sum(len(scene.meshes[i.mesh].primitives[j].indices) // 3
               for i in scene.instances for j in range(len(scene.meshes[i.mesh].primitives)))


@pytest.mark.parametrize("name", ALL)
def test_loads_with_camera_and_fits(loaded: dict[str, SceneData], name: str) -> None:
    scene = loaded[name]
    assert_valid_scene(scene)
    assert len(scene.cameras) == 1 and not scene.lights
    cam = scene.cameras[0]
    assert (cam.type, cam.yfov, cam.znear, cam.zfar) == ("perspective", 0.8, 0.05, None)
    lo, hi = scene.bounds()
    assert (hi - lo).max() <= 4.0, (lo, hi)
    assert 2.5 < np.linalg.norm(cam.transform[:3, 3] - (lo + hi) / 2) < 6.0
    assert 0 < triangle_count(scene) <= 400
    colours = [m.base_color for m in scene.materials]
    assert len(set(colours)) == len(colours), "materials must differ in albedo"


@pytest.mark.parametrize("name", ALL)
def test_camera_view(loaded: dict[str, SceneData], name: str) -> None:
    """Content covers most of the image with sky around it; only the scene named for it
    shows single-sided back faces."""
    hits = ray_cast(loaded[name])
    coverage = float((hits["tri"] >= 0).mean())
    assert 0.4 <= coverage <= 0.8, f"{name}: coverage {coverage:.2f}"
    border = np.concatenate([hits["tri"][0], hits["tri"][-1], hits["tri"][:, 0],
                             hits["tri"][:, -1]])
    assert (border < 0).any(), "no sky at the image border"
    backs = int(hits["back"].sum())
    if name == "single_sided_backfaces":
        assert backs > 0.1 * RES * RES
    else:
        assert backs == 0, f"{name}: {backs} pixels see single-sided back faces"


def test_multi_primitive(loaded: dict[str, SceneData], written: dict[str, ParityScene]) -> None:
    scene = loaded["multi_primitive"]
    assert len(scene.meshes) == 1 and len(scene.instances) == 1
    prims = scene.meshes[0].primitives
    assert len(prims) == 5
    mats = [scene.materials[p.material] if p.material >= 0 else None for p in prims]
    assert sum(m is None for m in mats) == 1
    assert {m.alpha_mode for m in mats if m} == {"OPAQUE", "MASK", "BLEND"}
    assert any(m.double_sided for m in mats if m)
    mask = next(m for m in mats if m and m.alpha_mode == "MASK")
    tex = scene.textures[mask.textures["base_color"].texture]
    assert (tex.sampler.mag_filter, tex.sampler.min_filter) == ("nearest", "nearest")
    px = scene.images[tex.image].pixels
    assert px.shape == (8, 8, 4) and set(np.unique(px[..., 3])) == {0, 255}
    assert next(m for m in mats if m and m.alpha_mode == "BLEND").base_color[3] == 1.0

    doc = pygltflib.GLTF2().load(str(written["multi_primitive"].path))
    raw = doc.meshes[0].primitives
    index_types = {doc.accessors[p.indices].componentType if p.indices is not None else None
                   for p in raw}
    assert index_types == {5121, 5123, 5125, None}
    assert [p.mode for p in raw].count(5) == 1
    normals = [p.attributes.NORMAL is not None for p in raw]
    assert any(normals) and not all(normals)
    colored = [p for p in raw if p.attributes.COLOR_0 is not None]
    assert len(colored) == 1 and doc.accessors[colored[0].attributes.COLOR_0].type == "VEC4"
    assert any(p.attributes.TEXCOORD_0 is not None and p.attributes.TEXCOORD_1 is not None
               for p in raw)


def test_shared_mesh(loaded: dict[str, SceneData]) -> None:
    scene = loaded["shared_mesh"]
    assert len(scene.meshes) == 1 and len(scene.instances) == 4
    assert {p.material for p in scene.meshes[0].primitives} == {0, 1, 2}
    assert len({i.transform.tobytes() for i in scene.instances}) == 4


def test_gpu_instancing(loaded: dict[str, SceneData]) -> None:
    scene = loaded["gpu_instancing"]
    assert len(scene.instances) == 6 and {i.mesh for i in scene.instances} == {0}
    assert len(scene.meshes[0].primitives) == 2


def test_mirrored(loaded: dict[str, SceneData]) -> None:
    dets = [np.linalg.det(i.transform[:3, :3]) for i in loaded["mirrored"].instances]
    assert sum(d < 0 for d in dets) == 2 and sum(d > 0 for d in dets) == 2
    assert len(loaded["mirrored"].meshes[0].primitives) == 2


def test_deep_hierarchy(loaded: dict[str, SceneData], written: dict[str, ParityScene]) -> None:
    assert len(loaded["deep_hierarchy"].instances) == 4
    doc = pygltflib.GLTF2().load(str(written["deep_hierarchy"].path))
    depth, node = 1, doc.nodes[doc.scenes[0].nodes[0]]
    while node.children:
        depth, node = depth + 1, doc.nodes[node.children[0]]
    assert depth == 12
    assert sum(bool(n.matrix) for n in doc.nodes) == 1
    assert any(n.scale and len(set(n.scale)) > 1 for n in doc.nodes)


def test_multi_uv(loaded: dict[str, SceneData]) -> None:
    scene = loaded["multi_uv"]
    refs = [m.textures["base_color"] for m in scene.materials]
    assert {r.texcoord for r in refs} == {0, 1}
    assert any(not np.allclose(r.transform.matrix(), np.eye(3)) for r in refs)
    for mesh in scene.meshes:
        assert not np.allclose(mesh.primitives[0].uv0, mesh.primitives[0].uv1)
    assert scene.images[0].pixels.shape == (16, 16, 4)


def test_camera_aspect(loaded: dict[str, SceneData]) -> None:
    assert loaded["camera_aspect"].cameras[0].aspect == 2.0
    assert len(loaded["camera_aspect"].meshes[0].primitives) == 5


@pytest.mark.parametrize("pair", TWINS)
def test_twins_match(loaded: dict[str, SceneData], pair: str) -> None:
    a, b = loaded[f"{pair}_original"], loaded[f"{pair}_twin"]
    assert triangle_count(a) == triangle_count(b)
    np.testing.assert_allclose(a.bounds(), b.bounds(), atol=1e-5)
    np.testing.assert_allclose(a.cameras[0].transform, b.cameras[0].transform, atol=1e-12)

    def triangles(scene: SceneData) -> np.ndarray:
        """Rows of (9 world coordinates, base colour): sorted, so order does not matter."""
        tris, where = world_triangles(scene)
        colour = [scene.materials[scene.meshes[m].primitives[j].material].base_color
                  for _, m, j, _ in where]
        rows = np.concatenate([tris.reshape(-1, 9), np.array(colour)], axis=1)
        return rows[np.lexsort(np.round(rows, 4).T[::-1])]

    np.testing.assert_allclose(triangles(a), triangles(b), atol=1e-5)
    ha, hb = ray_cast(a), ray_cast(b)
    np.testing.assert_allclose(ha["depth"], hb["depth"], atol=1e-6)


@pytest.mark.parametrize("name", ALL)
def test_normals_agree_with_winding(loaded: dict[str, SceneData], name: str) -> None:
    """Written normals point out of each triangle's counter-clockwise side, so a renderer
    using the winding and one using the normals agree on which side is the front."""
    for mesh in loaded[name].meshes:
        for prim in mesh.primitives:
            tri = prim.indices.reshape(-1, 3)
            p = prim.positions[tri]
            face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
            assert (np.einsum("tc,tc->t", face, prim.normals[tri].sum(axis=1)) > 0).all()
