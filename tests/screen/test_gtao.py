"""GTAO on lavapipe: against the path tracer's ambient occlusion (pipelines/reference_ao
.yaml: cosine rays to the same radius, binary visibility), exact where nothing occludes,
stable under camera motion, and quick to forget what a moving occluder uncovers."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from tests.screen.scenes import boxes_on_a_floor, machine_part

pytestmark = pytest.mark.gpu
REFERENCE_AO = Path(__file__).resolve().parents[2] / "pipelines" / "reference_ao.yaml"
SIZE = (128, 96)
NO_ALIASING = {"aliasing": False}  # so every graph image can be read back after a frame


def raster(ctx, scene, **kw):
    from himalaya.app.renderer import Renderer

    kw.setdefault("size", SIZE)
    kw.setdefault("env_size", 32)
    kw.setdefault("settings", NO_ALIASING)
    return Renderer(scene, ctx=ctx, bake="none", **kw)


def reference_ao(ctx, scene, spp: int, radius: float = 0.5, size=SIZE) -> np.ndarray:
    from himalaya.app.renderer import Renderer

    with Renderer(scene, REFERENCE_AO, ctx=ctx, size=size, env=None, bake="none",
                  overrides={"trace": {"radius": radius}}) as r:
        r.render(spp)
        return r.executor.readback("ao")


def gtao_ao(ctx, scene, frames: int = 16, **params) -> tuple[np.ndarray, np.ndarray]:
    """The filtered AO after ``frames`` still frames, and the resolved depth."""
    with raster(ctx, scene, overrides={"gtao": params} if params else None) as r:
        r.render(frames)
        return (r.executor.readback("ao").astype(np.float64),
                r.executor.readback("depth")[..., 0])


# The mean absolute error of GTAO's visibility against the path tracer's, over the pixels
# that show geometry, on lavapipe at 128x96 after 16 frames against 256 samples per pixel:
# measured 0.034 (default scene), 0.053 (DamagedHelmet), 0.026 (Suzanne), 0.034 (the
# machined bracket of tests/screen/scenes.py, a machine part's slots and corners). What GTAO
# misses is what the screen does not show (the hidden sides of objects, the floor under
# a sphere), so it errs toward too little occlusion. The goal is 0.05; the bound leaves
# room for the helmet, whose 15 % of this small view is mostly fine normal-mapped detail.
MAE_BOUND = 0.06
SCENES = {"default": None, "damaged_helmet": "DamagedHelmet/DamagedHelmet.glb",
          "suzanne": "Suzanne/Suzanne.gltf", "machine_part": "generated"}


@pytest.mark.parametrize("name", list(SCENES))
def test_gtao_agrees_with_the_path_traced_occlusion(vk_ctx, assets, tmp_path, name):
    if name == "machine_part":
        scene = machine_part(tmp_path)
    else:
        scene = None if SCENES[name] is None else assets / "gltf" / SCENES[name]
    ao, depth = gtao_ao(vk_ctx, scene)
    ref = reference_ao(vk_ctx, scene, 256)
    seen = (ref[..., 1] > 0.5) & (depth > 0.0)
    assert seen.mean() > 0.05, "the view should show the object"
    assert np.isfinite(ao).all()
    assert ao[..., 3].min() >= 0.0 and ao[..., 3].max() <= 1.0
    error = np.abs(ao[..., 3] - ref[..., 0])[seen].mean()
    print(f"{name}: GTAO mean abs error {error:.4f} over {seen.mean():.2f} of the view")
    assert error <= MAE_BOUND
    # background pixels hold no occlusion and no direction
    background = depth <= 0.0
    if background.any():
        assert (ao[background][:, 3] == 1.0).all()
        assert (ao[background][:, :3] == 0.0).all()


def test_an_open_floor_is_unoccluded_in_every_frame(vk_ctx, tmp_path):
    """With nothing to occlude it, each frame's visibility is exactly one: the slices'
    arcs are divided by the same arcs with nothing in the way, so no noise remains, and
    the pyramid's samples lie on the plane. The bent normal of a few slices leans toward
    them (only all slices together give the normal), so it is the filtered one, after
    the temporal filter has seen many slices, that must be the floor's."""
    scene = boxes_on_a_floor(tmp_path, "floor", [])
    with raster(vk_ctx, scene) as r:
        r.render(1)
        raw = r.executor.readback("ao_raw").astype(np.float64)
        depth = r.executor.readback("depth")[..., 0]
        r.render(15)
        filtered = r.executor.readback("ao").astype(np.float64)
    floor = depth > 0.0
    assert floor.mean() > 0.3
    np.testing.assert_allclose(raw[floor][:, 3], 1.0, atol=2e-3)
    np.testing.assert_allclose(filtered[floor][:, 3], 1.0, atol=2e-3)
    up = filtered[floor][:, 1]  # the cosine between the bent normal and the floor's
    print(f"bent normal against the floor's: mean cos {up.mean():.4f}, least {up.min():.4f}")
    assert up.mean() > 0.995 and up.min() > 0.97


def test_half_resolution_is_close_to_full(vk_ctx):
    full, depth = gtao_ao(vk_ctx, None)
    half, _ = gtao_ao(vk_ctx, None, resolution="half")
    seen = depth > 0.0
    assert np.isfinite(half).all()
    assert np.abs(full[..., 3] - half[..., 3])[seen].mean() < 0.03


def _orbit(r, angles):
    """AO and view matrices for each camera angle (degrees about the vertical axis
    through the scene's centre)."""
    from himalaya.scene.camera import View, look_at

    cam = r.executor.camera
    eye = cam.position
    out = []
    for a in angles:
        t = np.radians(a)
        rot = np.array([[np.cos(t), 0.0, np.sin(t)], [0.0, 1.0, 0.0], [-np.sin(t), 0.0,
                                                                          np.cos(t)]])
        view = View(look_at(rot @ eye, np.zeros(3)), cam.proj, cam.near, cam.far, cam.yfov)
        r.executor.set_view(view)
        r.render(1)
        out.append((r.executor.readback("ao").astype(np.float64)[..., 3],
                    r.executor.readback("ao_raw").astype(np.float64)[..., 3],
                    r.executor.readback("depth")[..., 0].astype(np.float64), view))
    return out


def _reprojected(a0, z0, v0, a1, z1, v1) -> float:
    """Mean |AO now - AO last frame at the same surface point| over the pixels whose
    surface last frame's image showed (nearest texel, depth-checked)."""
    h, w = z1.shape
    ys, xs = np.nonzero(z1 > 0.0)
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, (ys + 0.5) / h * 2 - 1, z1[ys, xs],
                    np.ones_like(xs, float)], -1)
    world = ndc @ np.linalg.inv(v1.proj @ v1.view).T
    world /= world[:, 3:]
    clip = world @ (v0.proj @ v0.view).T
    px = ((clip[:, 0] / clip[:, 3] + 1) / 2 * w).astype(int)
    py = ((clip[:, 1] / clip[:, 3] + 1) / 2 * h).astype(int)
    inside = (px >= 0) & (px < w) & (py >= 0) & (py < h)
    px, py, ys, xs, clip = px[inside], py[inside], ys[inside], xs[inside], clip[inside]
    same = np.abs(z0[py, px] - clip[:, 2] / clip[:, 3]) < 0.02 * np.abs(z0[py, px]) + 1e-6
    return float(np.abs(a1[ys, xs] - a0[py, px])[same].mean())


def test_the_filtered_occlusion_is_stable_on_a_camera_orbit(vk_ctx):
    """On an orbit of half a degree per frame, the filtered AO of a surface point changes
    from frame to frame by under 0.01 on average (measured 0.004 on lavapipe), several
    times less than GTAO's own per-frame noise: the history survives the motion."""
    with raster(vk_ctx, None) as r:
        r.render(16)
        frames = _orbit(r, [0.5 * i for i in range(8)])
    pairs = list(itertools.pairwise(frames))
    filtered = [_reprojected(a[0], a[2], a[3], b[0], b[2], b[3]) for a, b in pairs]
    raw = [_reprojected(a[1], a[2], a[3], b[1], b[2], b[3]) for a, b in pairs]
    print(f"frame-to-frame change: filtered {np.mean(filtered):.4f}, raw {np.mean(raw):.4f}")
    assert np.mean(filtered) < 0.01
    assert np.mean(filtered) < 0.5 * np.mean(raw)


def _move_instance(r, node_name: str, offset) -> None:
    """Move one object of the scene between frames, as an animation would: its instance's
    model matrix and its draws' bounding spheres, rewritten on the GPU."""
    from himalaya.rhi.transfer import upload_buffer

    gpu = r.gpu_scene
    index = next(i for i, inst in enumerate(r.scene.instances) if inst.name == node_name)
    instances = gpu.arrays.instances
    instances["model"][index][3, :3] += np.asarray(offset, np.float32)
    draws = gpu.arrays.draws
    draws["sphere"][draws["instance"] == index, :3] += np.asarray(offset, np.float32)
    r.ctx.wait_idle()
    upload_buffer(r.ctx, gpu.buffers["instances"], instances.view(np.uint8).reshape(-1))
    upload_buffer(r.ctx, gpu.buffers["draws"], draws.view(np.uint8).reshape(-1))


def test_a_moving_occluder_leaves_no_trail(vk_ctx, tmp_path):
    """A box sits on the floor for 16 frames and moves 1 m aside. Four frames later the
    floor it uncovered and the contact shadow it left are within 0.05 of what a fresh
    renderer converges to with the box in its new place: the history there is rejected
    (another depth) or clamped (the same floor, brighter now), not blended in."""
    boxes = [((0.0, 0.25, 0.0), 0.5)]
    scene = boxes_on_a_floor(tmp_path, "before", boxes)
    moved = boxes_on_a_floor(tmp_path, "after", [((1.0, 0.25, 0.0), 0.5)])
    with raster(vk_ctx, moved) as r:
        r.render(16)
        want = r.executor.readback("ao").astype(np.float64)[..., 3]
    with raster(vk_ctx, scene) as r:
        r.render(16)
        before = r.executor.readback("ao").astype(np.float64)[..., 3]
        _move_instance(r, "box0", (1.0, 0.0, 0.0))
        r.render(4)
        got = r.executor.readback("ao").astype(np.float64)[..., 3]
    # where the old box or its occlusion was and the new one's is not
    trail = (before < 0.9) & (want > 0.95)
    assert trail.sum() > 50, "the box should have occluded the floor"
    error = np.abs(got - want)[trail]
    print(f"trail: mean {error.mean():.4f}, max {error.max():.4f}")
    assert error.mean() < 0.05
