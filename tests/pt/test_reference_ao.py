"""The ray-traced ambient occlusion (pipelines/reference_ao.yaml) against closed forms.

A floor (y = 0, facing up) under a parallel ceiling at height H facing down, both far
wider than the view and the radius, seen straight down by an orthographic camera between
them. From a floor point a direction at cos(theta) = mu reaches the ceiling after H / mu,
so within a radius R > H exactly the directions with mu >= H / R are occluded. Their
cosine-weighted measure is (1/pi) * 2 pi * integral from H/R to 1 of mu dmu =
1 - (H / R)^2, so the visibility is (H / R)^2; for R < H it is 1.

The visibility of one sample is 0 or 1, so its spread is sqrt(p (1 - p)) and the mean of
N independent samples is off by sqrt(p (1 - p) / N). Pixels are independent (each its own
rotation of the low-discrepancy sequence), and within a pixel that sequence converges
faster than independent samples: four such standard errors bound the error. The tracer's
samples are a fixed function of pixel and sample index, so a run gives the same image
every time."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.gpu
AO = Path(__file__).resolve().parents[2] / "pipelines" / "reference_ao.yaml"

SIZE = 32  # pixels on a side
HALF = 1.0  # orthographic half extent of the view, metres
H = 0.5  # ceiling height, metres
SPP = 64


def _down_camera(height: float, half: float = HALF) -> Any:
    """An orthographic camera at ``height`` over the origin looking straight down."""
    from himalaya.scene.scene_data import Camera

    cam = np.eye(4)
    # columns: camera X = world X, camera Y = world -Z, camera Z = world +Y (it looks
    # down its -Z, so at the floor)
    cam[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    cam[1, 3] = height
    return Camera("down", "orthographic", cam, znear=0.01, zfar=2.0 * height, xmag=half,
                  ymag=half)


def _scene(ceiling: bool = True, floor_size: float = 40.0, tilt: float = 0.0,
           ceiling_alpha_mask: bool = False) -> Any:
    """The floor (its vertex normals tilted by ``tilt`` radians about X: the shading
    normal leans off the geometric one), the ceiling at H if asked (all cut out by an
    alpha mask with ``ceiling_alpha_mask``) and the camera at H / 2."""
    from himalaya.scene.procedural import plane
    from himalaya.scene.scene_data import Instance, Material, Mesh, SceneData

    scene = SceneData(name="ao")
    scene.materials = [Material(base_color=(0.5, 0.5, 0.5, 1.0), metallic=0.0),
                       Material(base_color=(0.5, 0.5, 0.5, 0.0), metallic=0.0,
                                alpha_mode="MASK" if ceiling_alpha_mask else "OPAQUE")]
    floor = plane(floor_size, 1, material=0)
    floor.normals[:] = np.array([0.0, math.cos(tilt), math.sin(tilt)], np.float32)
    # 40 m: every occlusion ray from the view (within 1 m + R of the centre) that reaches
    # the ceiling's height does so over it
    scene.meshes = [Mesh("floor", [floor]), Mesh("ceiling", [plane(40.0, 1, material=1)])]
    scene.instances = [Instance(0, np.eye(4))]
    if ceiling:
        t = np.eye(4)
        t[:3, :3] = np.diag([1.0, -1.0, -1.0])  # turned over about X: it faces the floor
        t[1, 3] = H
        scene.instances.append(Instance(1, t))
    scene.cameras = [_down_camera(H / 2.0 if ceiling else 5.0,
                                  HALF if ceiling else 2.0)]
    return scene


def _ao(ctx: Any, scene: Any, spp: int, size: tuple[int, int] = (SIZE, SIZE),
        sweep: list[dict[str, Any]] | None = None, **params: Any) -> list[np.ndarray]:
    """The ``ao`` image (h, w, 4) after ``spp`` frames, once per entry of ``sweep``
    (params set on the same renderer, which restarts the accumulation), checked for
    what every image must hold."""
    from himalaya.app.renderer import Renderer

    images = []
    with Renderer(scene, AO, ctx=ctx, size=size, env=None,
                  overrides={"trace": params} if params else None) as r:
        for change in sweep or [{}]:
            if change:
                r.set("trace", **change)
            r.executor.render(spp)
            ao = r.executor.readback("ao")
            assert ao.shape == (size[1], size[0], 4) and ao.dtype == np.float32
            assert np.isfinite(ao).all()
            assert ((ao[..., :2] >= 0.0) & (ao[..., :2] <= 1.0)).all()
            assert (ao[..., 2] == 0.0).all()
            target = (change or params).get("target_samples", 0)
            assert (ao[..., 3] == (min(spp, target) if target else spp)).all(), \
                "the sample count (a parameter change restarts it)"
            images.append(ao)
    return images


def _check_mean(got: np.ndarray, want: float, spp: int, what: str) -> None:
    """The mean over ``got`` (pixels of ``spp`` samples) against ``want``, within four
    standard errors of independent binary samples (at least float32 rounding)."""
    tol = max(4.0 * math.sqrt(want * (1.0 - want) / (spp * got.size)), 1e-6)
    mean = float(got.mean())
    print(f"{what}: measured {mean:.5f}, closed form {want:.5f}, "
          f"tolerance {tol:.5f}")
    assert abs(mean - want) <= tol, (what, mean, want, tol)


def test_floor_under_a_ceiling_matches_the_closed_form(vk_ctx: Any) -> None:
    """R = 2H and 4H: (H/R)^2 = 1/4 and 1/16 (uniform instead of cosine-weighted
    directions would give H/R, occluders counted beyond R a lower value, the shadow ray
    ignoring R zero). Checked over the whole view and per 8 x 8 block, so that a bias in
    one part of the image does not average away. R = 0.8 H never reaches the ceiling."""
    radii = [2.0 * H, 4.0 * H, 0.8 * H]
    images = _ao(vk_ctx, _scene(), SPP, sweep=[{"radius": r} for r in radii])
    for radius, ao in zip(radii, images, strict=True):
        assert (ao[..., 1] == 1.0).all(), "every camera ray hits the floor"
        want = min(H / radius, 1.0) ** 2
        if want == 1.0:
            assert (ao[..., 0] == 1.0).all(), radius
            print(f"radius {radius}: every sample visible (closed form 1)")
            continue
        _check_mean(ao[..., 0], want, SPP, f"radius {radius} m, all {SIZE}x{SIZE} pixels")
        for i in range(0, SIZE, 8):
            for j in range(0, SIZE, 8):
                block = ao[i:i + 8, j:j + 8, 0]
                tol = 4.0 * math.sqrt(want * (1.0 - want) / (SPP * block.size))
                assert abs(float(block.mean()) - want) <= tol, (radius, i, j, block.mean())


def test_an_alpha_masked_ceiling_is_a_hole(vk_ctx: Any) -> None:
    """The same ceiling with alpha 0 under a mask: the occlusion rays pass through it as
    the path tracer's do (the shared any-hit shader), so nothing occludes."""
    (ao,) = _ao(vk_ctx, _scene(ceiling_alpha_mask=True), 4, radius=2.0 * H)
    assert (ao[..., 0] == 1.0).all() and (ao[..., 1] == 1.0).all()


def test_a_floor_alone_and_the_background(vk_ctx: Any) -> None:
    """A 2 m floor in a 4 m view: it covers exactly the middle 16 x 16 pixel centres
    (g = 1, nothing above it to occlude: r = 1); around it the camera rays miss (g = 0,
    r = 1). With jitter the silhouette pixels see both; target_samples stops the count."""
    ao, jittered = _ao(vk_ctx, _scene(ceiling=False, floor_size=2.0), 4,
                       sweep=[{}, {"jitter": True, "target_samples": 2}], radius=1e3)
    inside = np.zeros((SIZE, SIZE), bool)
    inside[8:24, 8:24] = True
    np.testing.assert_array_equal(ao[..., 1], inside.astype(np.float32))
    assert (ao[..., 0] == 1.0).all()
    assert (jittered[..., 0] == 1.0).all()
    assert (jittered[9:23, 9:23, 1] == 1.0).all() and (jittered[~inside, 1] < 1.0).all()


def test_a_shading_normal_off_the_surface(vk_ctx: Any) -> None:
    """Vertex normals tilted 60 degrees off an open floor: the hemisphere is around the
    shading normal and directions under the triangle count as occluded. A cosine lobe's
    directions project uniformly onto the disk under it, and the tilted plane cuts off
    the part of that disk outside an ellipse of half-axes cos(60) and 1, so the
    visibility is (1 + cos(60)) / 2 = 0.75 (around the geometric normal it would be 1)."""
    tilt = math.radians(60.0)
    (ao,) = _ao(vk_ctx, _scene(ceiling=False, tilt=tilt), SPP)
    assert (ao[..., 1] == 1.0).all()
    _check_mean(ao[..., 0], (1.0 + math.cos(tilt)) / 2.0, SPP, "normals tilted 60 degrees")


def test_extreme_radii_on_the_default_scene(vk_ctx: Any) -> None:
    """1e-4 m and 1e5 m on the built-in scene: finite and in [0, 1] (checked by _ao).
    The pixels and samples draw the same directions whatever the radius, and a longer
    ray hits whatever a shorter one does, so visibility cannot rise with the radius;
    at 0.1 mm almost nothing occludes (no self-intersection at the offset origin)."""
    tiny, default, huge = _ao(vk_ctx, None, 4, size=(32, 24),
                              sweep=[{"radius": 1e-4}, {"radius": 0.5}, {"radius": 1e5}])
    assert (huge[..., 0] <= default[..., 0]).all() and (default[..., 0] <= tiny[..., 0]).all()
    seen = tiny[..., 1] == 1.0
    assert seen.any() and (~seen).any()
    assert float(tiny[..., 0][seen].mean()) > 0.99
    assert float(huge[..., 0][seen].mean()) < float(tiny[..., 0][seen].mean())


def test_the_graph_needs_ray_tracing() -> None:
    """No GPU: the plan with ray tracing, and the reason it cannot be made without."""
    from himalaya.graph.compiler import compile_plan
    from himalaya.graph.errors import GraphError
    from himalaya.graph.state import CompileOptions

    plan = compile_plan(AO, CompileOptions(viewport=(32, 32),
                                           features=frozenset({"ray_tracing"})))
    assert [p.name for p in plan.passes] == ["trace", "show"]
    assert plan.pass_("trace").kind == "ray_tracing"
    ao = plan.resource("ao")
    assert (ao.format, ao.lifetime) == ("rgba32f", "temporal")
    with pytest.raises(GraphError) as info:
        compile_plan(AO, CompileOptions(viewport=(32, 32)))
    assert ("pass 'trace' was culled (requires ray_tracing: the device has no ray-tracing "
            "support)") in str(info.value)
