"""The first-hit AOVs themselves: stable once accumulation stops, finite on hard input."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from himalaya.app.parity import compare_first_hits, render_first_hits
from himalaya.app.parity.compose import DEPTH, SURFACE, compose_path_tracer
from tests.parity.parts import camera, material, primitive, quad, write
from tests.parity.scenes import stress_scenes
from tests.scene.gltf_builder import GltfBuilder

pytestmark = pytest.mark.gpu
PT = Path(__file__).resolve().parents[2] / "pipelines" / "reference_pt.yaml"


def _surface_and_depth(ctx: Any, frames: int, **params: Any) -> list[np.ndarray]:
    from himalaya.app.renderer import Renderer

    def compose(doc):
        return compose_path_tracer(doc)[0]

    with Renderer(None, PT, ctx=ctx, size=(48, 32), env=None, compose=compose,
                  overrides={"trace": params}) as r:
        out = []
        for _ in range(frames):
            r.executor.render(1)
            out += [r.executor.readback(SURFACE), r.executor.readback(DEPTH)]
        return out


def test_the_surface_aov_holds_once_accumulation_stops(vk_ctx: Any) -> None:
    """A jittered first sample, then converged frames that must re-trace the pixel
    centres (not keep the jittered sample's ids, nor leave the images unwritten)."""
    jittered, _, *converged = _surface_and_depth(
        vk_ctx, 3, jitter=True, target_samples=1)
    centre, centre_depth = _surface_and_depth(vk_ctx, 1)
    assert (jittered != centre).any(), "the jittered sample should differ at some edge"
    for surface, depth in zip(converged[::2], converged[1::2], strict=True):
        np.testing.assert_array_equal(surface, centre)
        np.testing.assert_array_equal(depth, centre_depth)
    hit = centre[..., 0] > 0
    assert hit.any() and (~hit).any()
    assert (centre_depth[hit] > 0).all() and (centre_depth[~hit] == 0).all()


def _hard_scene(folder: Path) -> Path:
    """Zero-length normals, zero-area triangles, a quad seen edge-on, a tiny and a huge
    quad: whatever the loader repairs, no AOV may hold NaN or Inf."""
    b = GltfBuilder()
    red = material(b, "red", (1.0, 0.1, 0.1, 1.0))
    blue = material(b, "blue", (0.1, 0.2, 1.0, 1.0), double_sided=True)
    facing = quad((-1.0, -1.0, 0.0), (2.0, 0.0, 0.0), (0.0, 2.0, 0.0))
    zero_normals = primitive(b, facing, red)
    zero_normals["attributes"]["NORMAL"] = b.accessor(
        np.zeros((len(facing.positions), 3), np.float32))
    degenerate = np.array([[0.2, 0.2, 0.1]] * 3 + [[0.0, 0.0, 0.1], [0.5, 0.0, 0.1],
                                                   [1.0, 0.0, 0.1]], np.float32)
    flat = {"attributes": {"POSITION": b.accessor(degenerate)}, "material": red}
    edge_on = primitive(b, quad((0.4, -1.0, 0.3), (0.0, 2.0, 0.0), (0.0, 0.0, -1.0)), blue)
    tiny = primitive(b, quad((-0.5, 0.5, 0.2), (1e-4, 0.0, 0.0), (0.0, 1e-4, 0.0)), blue)
    huge = primitive(b, quad((-1e4, -1e4, -50.0), (2e4, 0.0, 0.0), (0.0, 2e4, 0.0)), blue)
    mesh = b.add("meshes", {"primitives": [zero_normals, flat, edge_on, tiny, huge]})
    b.node(mesh=mesh)
    camera(b, eye=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0))
    return write(b, folder, "hard_cases").path


def test_hard_input_gives_finite_first_hits_that_agree(vk_ctx: Any, tmp_path: Path) -> None:
    raster, pt, materials = render_first_hits(_hard_scene(tmp_path), size=(64, 64), camera=0,
                                              ctx=vk_ctx)
    for name, hit in (("raster", raster), ("path tracer", pt)):
        for field in ("depth", "normal", "albedo", "prepass_normal"):
            value = getattr(hit, field)
            if value is not None:
                assert np.isfinite(value).all(), f"{name} {field}"
    report = compare_first_hits(raster, pt, materials)
    assert report.checks["surface"].compared > 200, report.summary()
    assert report.failures() == [], report.summary()


@pytest.mark.parametrize("name", ["two_sided_normal_map", "mirrored_two_sided"])
def test_the_back_of_a_two_sided_normal_map_is_its_front_reversed(
        vk_ctx: Any, tmp_path: Path, name: str) -> None:
    """glTF's rule, computed in numpy from the loaded tangent frames: the front shows
    t x + b y + n z with b = cross(n, t) w (world space), the back shows its negation.
    Both paths must show exactly that, not only agree with each other."""
    from himalaya.scene.gltf import load_gltf

    scene = next(s for s in stress_scenes(tmp_path) if s.name == name)
    data = load_gltf(scene.path)
    raster, pt, _ = render_first_hits(scene.path, size=(96, 96), camera=0, ctx=vk_ctx)
    (inst,) = data.instances
    model = np.asarray(inst.transform, np.float64)
    normal_matrix = np.linalg.inv(model[:3, :3]).T
    first_index = 0
    shown_backs = 0
    for prim in data.meshes[inst.mesh].primitives:
        textures = data.materials[prim.material].textures
        texel = data.images[data.textures[textures["normal"].texture].image].pixels
        n_ts = texel[0, 0, :3] / 255.0 * 2.0 - 1.0
        n_ts[2] = np.sqrt(max(0.0, 1.0 - n_ts[0] ** 2 - n_ts[1] ** 2))
        n = normal_matrix @ prim.normals[0]
        n /= np.linalg.norm(n)
        t = model[:3, :3] @ prim.tangents[0, :3]
        t -= n * (n @ t)
        t /= np.linalg.norm(t)
        b = np.cross(n, t) * np.sign(prim.tangents[0, 3])
        front = t * n_ts[0] + b * n_ts[1] + n * n_ts[2]
        seen_from_back = n[2] < 0.0  # the camera looks down -Z from +Z
        shown_backs += seen_from_back
        expected = -front if seen_from_back else front
        for path, hit in (("raster", raster), ("path tracer", pt)):
            mine = (hit.surface[..., 0] > 0) & (hit.surface[..., 2] == first_index)
            assert mine.sum() > 200, f"{path}: primitive at {first_index} barely seen"
            got = np.median(hit.normal[mine], axis=0)
            got /= np.linalg.norm(got)
            assert got @ expected > 0.999, (
                f"{path}, {'back' if seen_from_back else 'front'}: normal {got}, "
                f"glTF wants {expected}")
        first_index += len(prim.indices)
    assert shown_backs == 1
