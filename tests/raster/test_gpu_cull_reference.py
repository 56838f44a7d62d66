"""GPU frustum culling against an independent reference: a scene of objects placed at
known distances from the camera's frustum planes (inside, behind, far to the side,
straddling a side, the near and the far plane, beyond the far plane, a scaled one that
only its scaled radius brings in, one above the view that shadows what the camera sees)
is rendered one frame through pipelines/raster.yaml, and the indirect commands that
``cull`` and ``shadow_cull`` wrote are read back.

The expected sets are computed here in float64 from the mesh vertices and the matrices:
for the camera, the distance of each bounding sphere's centre to the six planes of the
perspective frustum built from the field of view, the aspect and the near/far distances
(not from the shader's plane extraction); for each cascade, the distance of the sphere's
centre to the six faces of the box that the cascade's orthographic view_proj maps onto
NDC x, y in [-1, 1] and depth in [0, 1] (read from the ``cascades`` block the frame used).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest

if TYPE_CHECKING:
    from himalaya.scene.scene_data import SceneData

pytestmark = pytest.mark.gpu
RASTER = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
SIZE = (64, 48)
YFOV, NEAR, FAR = 0.8, 0.1, 40.0
CAMERA_POS = np.array([0.0, 2.0, 10.0])  # looking down -Z, no rotation
SUN = np.array([0.3, -1.0, -0.4]) / np.linalg.norm([0.3, -1.0, -0.4])  # travel direction
RADIUS = 0.5  # of the unit-diameter sphere mesh
COUNTS = 16  # uint counts[16] before each view's commands
COMMAND = 5  # uints of a VkDrawIndexedIndirectCommand
# No sphere may lie closer than this to a decision boundary (metres, signed distance
# plus radius), so float32 on the GPU cannot flip a decision the reference makes.
MARGIN = 2e-3


def _half_angles() -> tuple[float, float]:
    aspect = SIZE[0] / SIZE[1]
    hy = YFOV / 2.0
    hx = float(np.arctan(np.tan(hy) * aspect))
    return hx, hy


def _camera_point(depth: float, side: str | None = None, outside: float = 0.0,
                  along: float = 0.0) -> np.ndarray:
    """World position at view depth ``depth`` whose signed distance to the frustum plane
    ``side`` (left, right, top, bottom) is ``-outside`` (positive ``outside``: beyond it);
    ``along``: offset on the other lateral axis."""
    hx, hy = _half_angles()
    local = np.array([along, 0.0, -depth])
    if side is not None:
        half = hx if side in ("left", "right") else hy
        # a plane through the eye, tilted by `half`: signed distance d sin h - |u| cos h
        u = (depth * np.sin(half) + outside) / np.cos(half)
        axis, sign = {"right": (0, 1), "left": (0, -1), "top": (1, 1), "bottom": (1, -1)}[side]
        local[axis] = sign * u
        local[1 - axis] = along
    return CAMERA_POS + local


def _translate(p: np.ndarray, scale: float | np.ndarray = 1.0) -> np.ndarray:
    t = np.diag([*np.broadcast_to(np.asarray(scale, float), (3,)), 1.0])
    t[:3, 3] = p
    return t


# (name, mesh, material, transform); meshes: 0 sphere, 1 box; materials by alpha/sides
VISIBLE_POINT = _camera_point(10.0, along=0.0) + np.array([0.0, -1.0, 0.0])
OBJECTS: list[tuple[str, int, int, np.ndarray]] = [
    ("inside", 0, 0, _translate(_camera_point(10.0))),
    ("inside_box", 1, 0, _translate(_camera_point(6.0, along=1.0))),
    ("behind", 0, 0, _translate(CAMERA_POS + np.array([0.0, 0.0, 4.0]))),
    ("far_side", 0, 0, _translate(CAMERA_POS + np.array([30.0, 0.0, -10.0]))),
    ("straddle_right", 0, 0, _translate(_camera_point(10.0, "right", 0.5 * RADIUS))),
    ("outside_left", 0, 0, _translate(_camera_point(12.0, "left", 1.3 * RADIUS))),
    ("straddle_bottom", 1, 0, _translate(_camera_point(8.0, "bottom", 0.4))),
    ("above", 0, 0, _translate(_camera_point(8.0, "top", 3.0))),
    ("straddle_near", 0, 0, _translate(_camera_point(NEAR - 0.5 * RADIUS))),
    # before the near plane, though it reaches past the eye's plane
    ("before_near", 0, 0, _translate(_camera_point(NEAR - 1.1 * RADIUS))),
    ("straddle_far", 0, 0, _translate(_camera_point(FAR + 0.5 * RADIUS))),
    ("beyond_far", 0, 0, _translate(_camera_point(FAR + 5.0))),
    # radius 1.5 once scaled: in only because of its scale
    ("scaled_straddle", 0, 0, _translate(_camera_point(15.0, "right", 1.0), 3.0)),
    # single-sided geometry under a mirroring transform: its own bucket
    ("mirrored", 0, 0, _translate(_camera_point(15.0, along=-2.0), np.array([-1.0, 1, 1]))),
    ("double_sided", 1, 1, _translate(_camera_point(20.0, along=3.0))),
    ("masked", 0, 2, _translate(_camera_point(9.0, along=-1.5))),
    ("masked_behind", 0, 2, _translate(CAMERA_POS + np.array([1.0, 0.0, 6.0]))),
    ("blended_side", 0, 3, _translate(_camera_point(9.0, "left", 4.0))),
    # outside the camera's view, between the sun and a point the camera sees
    ("sky_caster", 0, 0, _translate(VISIBLE_POINT - SUN * 15.0)),
]
NAMES = [o[0] for o in OBJECTS]


def cull_scene() -> SceneData:
    from himalaya.scene.camera import look_at
    from himalaya.scene.procedural import box, uv_sphere
    from himalaya.scene.scene_data import Camera, Instance, Light, Material, Mesh, SceneData

    scene = SceneData(name="cull reference")
    scene.materials += [
        Material("opaque", metallic=0.0, roughness=0.5),
        Material("two sided", metallic=0.0, roughness=0.5, double_sided=True),
        Material("masked", metallic=0.0, roughness=0.5, alpha_mode="MASK"),
        Material("blended", (1.0, 1.0, 1.0, 0.5), metallic=0.0, roughness=0.5,
                 alpha_mode="BLEND"),
    ]
    for name, mesh, material, transform in OBJECTS:
        shape = uv_sphere(RADIUS, 12, 24, material) if mesh == 0 else box(0.6, material)
        scene.meshes.append(Mesh(name, [shape]))
        scene.instances.append(Instance(len(scene.meshes) - 1, transform, name))
    scene.cameras.append(Camera("cam", "perspective", _translate(CAMERA_POS), yfov=YFOV,
                                znear=NEAR, zfar=FAR))
    sun_to_world = np.linalg.inv(look_at(np.zeros(3), SUN))  # the light's -Z is SUN
    scene.lights.append(Light("directional", (1.0, 1.0, 1.0), 3.0, sun_to_world, name="sun"))
    return scene


def spheres(scene: SceneData) -> np.ndarray:
    """(instances, 4) bounding spheres of the world-space vertices: the centre is the
    instance's origin (both meshes are symmetric about theirs), the radius the farthest
    vertex from it."""
    out = []
    for inst in scene.instances:
        p = scene.meshes[inst.mesh].primitives[0].positions.astype(np.float64)
        world = p @ inst.transform[:3, :3].T + inst.transform[:3, 3]
        centre = inst.transform[:3, 3]
        out.append([*centre, np.linalg.norm(world - centre, axis=1).max()])
    return np.array(out)


def camera_distances(s: np.ndarray) -> np.ndarray:
    """(n, 6) signed distances of the sphere centres to the camera frustum's planes
    (positive inside): left, right, bottom, top, near, far."""
    hx, hy = _half_angles()
    local = s[:, :3] - CAMERA_POS  # the camera is not rotated
    x, y, depth = local[:, 0], local[:, 1], -local[:, 2]
    return np.stack([
        depth * np.sin(hx) + x * np.cos(hx), depth * np.sin(hx) - x * np.cos(hx),
        depth * np.sin(hy) + y * np.cos(hy), depth * np.sin(hy) - y * np.cos(hy),
        depth - NEAR, FAR - depth,
    ], axis=1)


def box_distances(view_proj: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(n, 6) signed distances (world units) of the sphere centres to the faces of the box
    an affine (orthographic) view_proj maps onto x, y in [-1, 1], depth in [0, 1]."""
    assert np.allclose(view_proj[3], [0, 0, 0, 1]), "a cascade is orthographic"
    ndc = s[:, :3] @ view_proj[:3, :3].T + view_proj[:3, 3]
    # a unit of NDC along row k is 1 / |row k| world units
    scale = 1.0 / np.linalg.norm(view_proj[:3, :3], axis=1)
    return np.stack([
        (ndc[:, 0] + 1) * scale[0], (1 - ndc[:, 0]) * scale[0],
        (ndc[:, 1] + 1) * scale[1], (1 - ndc[:, 1]) * scale[1],
        ndc[:, 2] * scale[2], (1 - ndc[:, 2]) * scale[2],
    ], axis=1)


def expected(distances: np.ndarray, s: np.ndarray) -> set[int]:
    """Instances whose sphere reaches inside every plane; checks no sphere is ambiguous."""
    slack = distances + s[:, 3:4]  # >= 0: the sphere reaches the inner side of that plane
    close = np.abs(slack) < MARGIN
    assert not close.any(), (
        f"scene design: {[NAMES[i] for i in np.nonzero(close.any(axis=1))[0]]} lie on a "
        "decision boundary")
    return {int(i) for i in np.nonzero((slack > 0).all(axis=1))[0]}


def _stride(arrays: Any) -> int:
    """uints between two views' regions: the counts, then one command per draw."""
    return COUNTS + COMMAND * len(arrays.draws)


def kept(buffer: np.ndarray, view: int, stride: int, arrays: Any) -> set[int]:
    """Instances of the commands view ``view`` wrote, checking each command and count."""
    words = buffer.view(np.uint32)[view * stride:(view + 1) * stride]
    counts = words[:COUNTS]
    draws = arrays.draws
    out: set[int] = set()
    seen: list[int] = []
    for bucket, (first, size) in enumerate(zip(arrays.bucket_first, arrays.bucket_count,
                                               strict=True)):
        n = int(counts[bucket])
        assert n <= size, f"bucket {bucket}: {n} commands for {size} draws"
        for k in range(n):
            at = COUNTS + COMMAND * (int(first) + k)
            index_count, instance_count, first_index, vertex_offset, draw = words[at:at + 5]
            d = draws[int(draw)]
            assert int(d["bucket"]) == bucket, f"draw {draw} appended to bucket {bucket}"
            assert (index_count, instance_count, first_index) == (
                d["index_count"], 1, d["first_index"])
            assert np.int32(vertex_offset.view(np.int32)) == d["vertex_offset"]
            seen.append(int(draw))
            out.add(int(d["instance"]))
    assert len(seen) == len(set(seen)), "a draw was appended twice"
    assert counts[len(arrays.bucket_first):].sum() == 0
    return out


@pytest.fixture(scope="module")
def culled(vk_ctx: Any) -> dict[str, Any]:
    from himalaya.app.renderer import Renderer
    from himalaya.passes.raster.cascades_block import SHADOW_CASCADES

    scene = cull_scene()
    with Renderer(scene, RASTER, ctx=vk_ctx, size=SIZE, env=None,
                  overrides={"shadows": {"resolution": 256}}, settings={"msaa": 1}) as r:
        r.render(1)
        ex = r.executor
        camera_view = ex.camera
        camera = ex.readback("camera_draws")
        shadow = ex.readback("shadow_draws")
        slot = (ex.frame - 1) % 2
        handle = ex._phys["cascades"].handles[slot]
        mapped = r.ctx.resources.buffer(handle).mapped
        block = np.frombuffer(bytes(mapped[: SHADOW_CASCADES.itemsize]), SHADOW_CASCADES)[0]
        arrays = r.gpu_scene.arrays
        cascades = r.plan.resource("shadow_map").layers
    # a module fixture runs before the per-test validation guard starts listening
    assert not vk_ctx.validation.messages, "\n".join(vk_ctx.validation.messages)
    return {"scene": scene, "camera": camera, "shadow": shadow, "block": block,
            "arrays": arrays, "view": camera_view, "cascades": cascades}


def test_the_renderer_uses_the_scene_camera(culled):
    """The reference frustum is the one the frame used (guards the test's own setup)."""
    from himalaya.scene.camera import perspective

    view = culled["view"]
    np.testing.assert_allclose(view.view, np.linalg.inv(_translate(CAMERA_POS)), atol=1e-12)
    np.testing.assert_allclose(view.proj, perspective(YFOV, SIZE[0] / SIZE[1], NEAR, FAR))


def test_bounding_spheres_contain_their_geometry(culled):
    """The spheres the GPU culls with hold every vertex of their draw (else culling a
    sphere out of view could drop visible geometry)."""
    scene, arrays = culled["scene"], culled["arrays"]
    for d in arrays.draws:
        inst = scene.instances[int(d["instance"])]
        p = scene.meshes[inst.mesh].primitives[0].positions.astype(np.float64)
        world = p @ inst.transform[:3, :3].T + inst.transform[:3, 3]
        sphere = d["sphere"].astype(np.float64)
        reach = np.linalg.norm(world - sphere[:3], axis=1).max()
        assert reach <= sphere[3] * (1 + 1e-5), inst.name


def test_camera_keeps_exactly_the_draws_in_its_frustum(culled):
    scene = culled["scene"]
    s = spheres(scene)
    want = expected(camera_distances(s), s)
    # the scene exercises what it says it does
    named = {NAMES[i] for i in want}
    assert named == {"inside", "inside_box", "straddle_right", "straddle_bottom",
                     "straddle_near", "straddle_far", "scaled_straddle", "mirrored",
                     "double_sided", "masked"}
    got = kept(culled["camera"], 0, _stride(culled["arrays"]), culled["arrays"])
    assert {NAMES[i] for i in got} == named, (
        f"kept but outside: {sorted(NAMES[i] for i in got - want)}; "
        f"culled but inside: {sorted(NAMES[i] for i in want - got)}")


def test_each_cascade_keeps_exactly_the_draws_in_its_box(culled):
    scene, block = culled["scene"], culled["block"]
    count = culled["cascades"]
    assert int(block["count"]) == count == 4
    s = spheres(scene)
    views = _stride(culled["arrays"])
    visible_depth = CAMERA_POS[2] - VISIBLE_POINT[2]
    for c in range(count):
        view_proj = block["view_proj"][c].T.astype(np.float64)  # stored column-major
        want = expected(box_distances(view_proj, s), s)
        got = kept(culled["shadow"], c, views, culled["arrays"])
        assert got == want, (
            f"cascade {c}: kept but outside: {sorted(NAMES[i] for i in got - want)}; "
            f"culled but inside: {sorted(NAMES[i] for i in want - got)}")
        start = 0.0 if c == 0 else float(block["splits"][c - 1])
        if start < visible_depth <= float(block["splits"][c]):
            # the caster over a point this cascade shades casts, though the camera
            # cannot see it
            assert NAMES.index("sky_caster") in got, f"cascade {c} dropped the caster"
    # not every cascade keeps everything: the boxes cull
    every = set(range(len(NAMES)))
    assert all(kept(culled["shadow"], c, views, culled["arrays"]) != every
               for c in range(count))
