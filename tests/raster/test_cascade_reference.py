"""Cascaded shadow maps against independent references.

On the host (himalaya/scene/cascades.py): the split distances against the closed form of
the practical split scheme and its two limits (geometric and evenly spaced splits); each
cascade's light-space box against the camera frustum slice it covers, the slice's corners
unprojected here from the camera's own projection matrix; texel snapping, as whole-texel
moves of every cascade under a sub-texel camera translation.

On the GPU (shaders/common/shadows.glsl): ``sun_visibility`` itself, compiled into a small
compute shader with a hand-made cascades block, whose shadow-map taps are replaced by a
table of one visibility per cascade, against the blend written here from its
definition: a cascade's own visibility over its first ``1 - blend_band``, then a linear
ramp to the next cascade's visibility that reaches it at the split, so that the picture
is continuous where one cascade hands over to the next. And end to end: the default
scene through pipelines/raster.yaml changes, when blend_band does, only at pixels inside
the last blend_band of a cascade.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from himalaya.scene.camera import View, look_at, orthographic, perspective
from himalaya.scene.cascades import Cascades, fit_cascades, practical_splits

BOUNDS = (np.array([-25.0, -2.0, -25.0]), np.array([25.0, 12.0, 25.0]))
SUN = np.array([-0.45, -0.64, -0.62])
ASPECT = 16.0 / 9.0


def perspective_camera(eye: tuple[float, float, float] = (6.0, 5.0, 14.0),
                       target: tuple[float, float, float] = (0.0, 0.5, 0.0),
                       near: float = 0.1, far: float | None = None) -> View:
    yfov = 0.9
    return View(look_at(np.asarray(eye), np.asarray(target)),
                perspective(yfov, ASPECT, near, far), near, far, yfov)


def orthographic_camera() -> View:
    view = look_at(np.array([4.0, 8.0, 12.0]), np.zeros(3))
    return View(view, orthographic(6.0 * ASPECT, 6.0, 0.5, 80.0), 0.5, 80.0, 0.0,
                orthographic=True)


def fit(camera: View, resolution: int = 2048, count: int = 4, distance: float = 60.0,
        blend: float = 0.75, sun: np.ndarray = SUN) -> Cascades:
    return fit_cascades(camera, ASPECT, sun, BOUNDS, count=count, distance=distance,
                        split_blend=blend, resolution=resolution)


# -- (a) split distances -----------------------------------------------------------------

@pytest.mark.parametrize("blend", [0.0, 0.3, 0.75, 1.0])
@pytest.mark.parametrize("count", [1, 2, 4])
def test_splits_are_the_practical_scheme(count, blend):
    """C_i = blend * n (f/n)^(i/N) + (1 - blend) * (n + (f - n) i/N), i = 1..N (Zhang et
    al.), with n the camera's near plane and f the shadow distance (or the camera's far
    plane, when nearer)."""
    for camera, n, f in ((perspective_camera(near=0.1), 0.1, 60.0),
                         (perspective_camera(near=0.25, far=35.0), 0.25, 35.0)):
        got = fit(camera, count=count, blend=blend).splits
        want = [blend * n * (f / n) ** (i / count) + (1 - blend) * (n + (f - n) * i / count)
                for i in range(1, count + 1)]
        np.testing.assert_allclose(got, want, rtol=1e-12)
        assert got[-1] == pytest.approx(f, rel=1e-12)  # the last cascade ends at f


def test_split_scheme_limits():
    """Logarithmic splits are a geometric series (each cascade as many times deeper than
    the one before); uniform ones are evenly spaced."""
    log = practical_splits(0.5, 500.0, 4, 1.0)
    np.testing.assert_allclose(log, [0.5 * 10 ** 0.75, 0.5 * 10 ** 1.5, 0.5 * 10 ** 2.25,
                                     500.0], rtol=1e-12)
    np.testing.assert_allclose(np.diff(np.r_[0.5, log]) / np.diff(np.r_[0.5, log])[0],
                               10 ** (0.75 * np.arange(4)), rtol=1e-12)
    uniform = practical_splits(0.5, 500.0, 4, 0.0)
    np.testing.assert_allclose(uniform, [125.375, 250.25, 375.125, 500.0], rtol=1e-12)


# -- (b) each box holds its slice ----------------------------------------------------------

def slice_corners(camera: View, d0: float, d1: float) -> np.ndarray:
    """World corners of the camera's view between view distances d0 and d1: NDC corners
    at the depth its projection gives those distances, through inv(proj @ view)."""
    inv = np.linalg.inv(camera.proj @ camera.view)
    out = []
    for d in (d0, d1):
        clip = camera.proj @ np.array([0.0, 0.0, -d, 1.0])
        z = clip[2] / clip[3]
        for x in (-1.0, 1.0):
            for y in (-1.0, 1.0):
                p = inv @ np.array([x, y, z, 1.0])
                out.append(p[:3] / p[3])
    return np.array(out)


def to_ndc(view_proj: np.ndarray, points: np.ndarray) -> np.ndarray:
    clip = np.c_[points, np.ones(len(points))] @ view_proj.T
    return clip[:, :3] / clip[:, 3:4]


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


CAMERAS = {
    "perspective": lambda: perspective_camera(),
    "looking_down": lambda: perspective_camera(eye=(0.5, 9.0, 0.5), target=(0.0, 0.0, 0.0)),
    "finite_far": lambda: perspective_camera(near=0.3, far=25.0),
    "orthographic": orthographic_camera,
}


def inside_scene(corners: np.ndarray, steps: int = 9) -> np.ndarray:
    """Points of the slice spanned by its 8 corners (trilinear grid) that lie within the
    scene's bounds: where receivers can be."""
    w = np.linspace(0.0, 1.0, steps)
    u, v, t = (a.ravel() for a in np.meshgrid(w, w, w, indexing="ij"))
    c = corners.reshape(2, 2, 2, 3)  # (near/far, x, y)
    near = ((1 - u)[:, None] * ((1 - v)[:, None] * c[0, 0, 0] + v[:, None] * c[0, 0, 1])
            + u[:, None] * ((1 - v)[:, None] * c[0, 1, 0] + v[:, None] * c[0, 1, 1]))
    far = ((1 - u)[:, None] * ((1 - v)[:, None] * c[1, 0, 0] + v[:, None] * c[1, 0, 1])
           + u[:, None] * ((1 - v)[:, None] * c[1, 1, 0] + v[:, None] * c[1, 1, 1]))
    points = (1 - t)[:, None] * near + t[:, None] * far
    lo, hi = BOUNDS
    return points[((points >= lo) & (points <= hi)).all(axis=1)]


@pytest.mark.parametrize("resolution", [64, 100, 512, 2048])
@pytest.mark.parametrize("camera", list(CAMERAS))
@pytest.mark.parametrize("sun", [SUN, np.array([0.0, -1.0, 0.0]), np.array([0.9, -0.2, 0.1])],
                         ids=["oblique", "overhead", "low"])
def test_each_cascade_box_holds_its_slice(camera, resolution, sun):
    """The slice's corners land in NDC x, y in [-1, 1] of its cascade (at any
    resolution the knob allows); where the slice meets the scene (the only places a
    receiver can be), and at every corner of the scene's bounds (the casters), depth is
    in [0, 1]: the depth range comes from the scene, not from the slice."""
    cam = CAMERAS[camera]()
    c = fit(cam, resolution=resolution, sun=sun)
    start = max(cam.near, 1e-3)
    scene = box_corners(*BOUNDS)
    met = 0
    for i, end in enumerate(c.splits):
        corners = slice_corners(cam, start, end)
        ndc = to_ndc(c.view_proj[i], corners)
        assert np.abs(ndc[:, :2]).max() <= 1.0, f"cascade {i}: the slice leaves the box"
        # the box is a tight fit: the slice spans nearly all of its wider side, less the
        # texel that snapping may move the box by
        tight = 2.0 * (1.0 - 2.0 / resolution) / 1.05
        assert np.ptp(ndc[:, :2], axis=0).max() > tight, f"cascade {i}: a loose box"
        receivers = to_ndc(c.view_proj[i], inside_scene(corners))
        met += len(receivers) > 0
        if len(receivers):
            assert receivers[:, 2].min() >= 0.0 and receivers[:, 2].max() <= 1.0, (
                f"cascade {i}: receivers outside the depth range")
        # every caster of the scene is within its depth range (none is clipped away)
        z = to_ndc(c.view_proj[i], scene)[:, 2]
        assert z.min() >= 0.0 and z.max() <= 1.0, f"cascade {i}: casters clipped"
        # reverse-Z: nearer the sun is larger depth
        toward = to_ndc(c.view_proj[i], np.array([np.zeros(3), -sun / np.linalg.norm(sun)]))
        assert toward[1, 2] > toward[0, 2]
        start = end
    assert met >= 2, "the camera's slices should meet the scene"


# -- (c) texel snapping ----------------------------------------------------------------------

def test_sub_texel_camera_moves_shift_cascades_by_whole_texels():
    """Translated by a fraction of a texel of its finest cascade, the camera moves every
    cascade's shadow-map grid by a whole number of texels in x and y, so each texel keeps
    covering the same patch of the world (no shimmer)."""
    resolution = 1024
    cam = perspective_camera()
    base = fit(cam, resolution=resolution)
    light = look_at(np.zeros(3), SUN)[:3, :3]  # rows: the light's right, up, back
    texel0 = 2.0 / resolution / np.linalg.norm(base.view_proj[0][0, :3])  # world metres
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(12):
        step = rng.normal(size=3)
        step *= rng.uniform(0.2, 0.8) * texel0 / np.linalg.norm(step)
        moved_view = cam.view.copy()
        moved_view[:3, 3] -= cam.view[:3, :3] @ step  # the eye moves by `step`
        moved = fit(View(moved_view, cam.proj, cam.near, cam.far, cam.yfov),
                    resolution=resolution)
        for i in range(len(base.splits)):
            a, b = base.view_proj[i], moved.view_proj[i]
            # same orientation and texel size: only the grid's offset may change
            np.testing.assert_allclose(b[:2, :3], a[:2, :3], rtol=1e-9, atol=1e-12)
            texels = (b[:2, 3] - a[:2, 3]) * resolution / 2.0  # NDC 2 = one map
            np.testing.assert_allclose(texels, np.round(texels), atol=1e-6,
                                       err_msg=f"cascade {i}")
            # the test has teeth: the light-space move itself was a fraction of a texel
            texel = 2.0 / resolution / np.linalg.norm(a[0, :3])
            ideal = (light @ step)[:2] / texel
            if np.abs(ideal - np.round(ideal)).max() > 0.1:
                checked += 1
    assert checked >= 12


# -- (d) the blend, in the shader ------------------------------------------------------------

SPLITS = np.array([2.0, 6.0, 14.0, 30.0])
LAYER_VALUES = np.array([0.0, 1.0, 0.25, 0.75])  # what each cascade's taps return
HARNESS = """#version 460
// sun_visibility of shadows.glsl at row i's view depth in.v[i].x; every compare tap of
// cascade c returns taps.v[c] (a stand-in for the shadow map).
layout(local_size_x = 64) in;
layout(set = 2, binding = 0, std430) readonly buffer In { vec4 v[]; } in_;
layout(set = 2, binding = 1, std430) writeonly buffer Out { vec4 v[]; } out_;
#define CASCADES_BINDING 2
layout(set = 2, binding = 3, std430) readonly buffer Taps { float v[]; } taps;
float table_tap(vec4 coord) { return taps.v[uint(coord.z + 0.5)]; }
#define u_shadow_map 0
#define texture(map, coord) table_tap(coord)
#include "brdf.glsl"  // saturate, which shadows.glsl takes from its includer
#include "shadows.glsl"

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= in_.v.length()) return;
    vec4 r = in_.v[i];
    out_.v[i] = vec4(sun_visibility(r.yzw, vec3(0.0), r.x), 0.0, 0.0, 0.0);
}
"""


def cascades_block(blend_band: float, fade_start: float = 1.0) -> np.ndarray:
    from himalaya.passes.raster.cascades_block import SHADOW_CASCADES

    block = np.zeros((), SHADOW_CASCADES)
    # every cascade maps the world's origin to the middle of its map, depth 0.5
    for i in range(4):
        m = np.diag([0.1, 0.1, 0.1, 1.0])
        m[2, 3] = 0.5
        block["view_proj"][i] = m.T
    block["splits"] = SPLITS
    block["count"] = 4
    block["pcf_radius"] = 1
    block["blend_band"] = blend_band
    block["fade_start"] = fade_start
    block["map_size"] = 512
    return block


def run_visibility(ctx: Any, shader: Path, depths: np.ndarray, block: np.ndarray) -> np.ndarray:
    from himalaya.rhi import vk
    from himalaya.rhi.commands import readback_buffer
    from himalaya.rhi.push_descriptors import PushDescriptorWriter

    rows = np.zeros((len(depths), 4), np.float32)
    rows[:, 0] = depths  # the world position is the origin
    taps = LAYER_VALUES.astype(np.float32)
    res = ctx.resources
    storage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
    made = []
    try:
        src = res.create_buffer("cascade_ref:in", rows.nbytes, storage, "upload")
        made.append(src)
        dst = res.create_buffer("cascade_ref:out", rows.nbytes,
                                storage | vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "device")
        made.append(dst)
        ubo = res.create_buffer("cascade_ref:cascades", block.nbytes,
                                vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "upload")
        made.append(ubo)
        tab = res.create_buffer("cascade_ref:taps", taps.nbytes, storage, "upload")
        made.append(tab)
        for handle, data in ((src, rows), (ubo, block), (tab, taps)):
            raw = np.frombuffer(data.tobytes(), np.uint8)
            res.buffer(handle).mapped[: raw.nbytes] = raw
        kinds = ("storage_buffer", "storage_buffer", "uniform_buffer", "storage_buffer")
        pipe = ctx.pipelines.compute(str(shader), push_kinds=kinds)
        writer = PushDescriptorWriter(ctx, kinds, [src, dst, ubo, tab])

        def record(cmd: Any) -> None:
            pipe.bind(cmd)
            writer.push(cmd, pipe.bind_point, pipe.layout)
            vk.lib.vkCmdDispatch(cmd, (len(rows) + 63) // 64, 1, 1)

        ctx.commands.immediate(record)
        out = readback_buffer(ctx, dst).view(np.float32).reshape(-1, 4)
    finally:
        for handle in made:
            res.destroy(handle)
    return out[:, 0].astype(np.float64)


def reference_visibility(depth: np.ndarray, blend_band: float) -> np.ndarray:
    """Cascade i holds depths in (split[i-1], split[i]] (the first from 0); over its last
    ``blend_band`` fraction its visibility ramps linearly to cascade i+1's (fully lit
    after the last cascade), reaching it at the split; beyond the last split: lit."""
    out = np.ones_like(depth)
    start = 0.0
    for i, end in enumerate(SPLITS):
        inside = (depth > start) & (depth <= end) if i else (depth <= end)
        own = LAYER_VALUES[i]
        nxt = LAYER_VALUES[i + 1] if i + 1 < len(SPLITS) else 1.0
        ramp_start = end - blend_band * (end - start)
        t = np.clip((depth - ramp_start) / max(end - ramp_start, 1e-30), 0.0, 1.0)
        out = np.where(inside, own + (nxt - own) * np.where(depth > ramp_start, t, 0.0), out)
        start = end
    return out


@pytest.fixture(scope="module")
def harness(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cascade_ref") / "sun_visibility.comp"
    path.write_text(HARNESS)
    return path


@pytest.mark.gpu
@pytest.mark.parametrize("blend_band", [0.0, 0.1, 0.25, 0.5])
def test_shader_blend_matches_the_reference(vk_ctx, harness, blend_band):
    rng = np.random.default_rng(11)
    # a dense sweep plus points just inside and outside every split and band start
    edges = np.concatenate([SPLITS, SPLITS - blend_band * np.diff(np.r_[0.0, SPLITS])])
    depths = np.sort(np.concatenate([
        np.linspace(0.01, 34.0, 1700), rng.uniform(0.0, 34.0, 300),
        edges - 1e-3, edges + 1e-3]))
    depths = depths.astype(np.float32).astype(np.float64)
    got = run_visibility(vk_ctx, harness, depths, cascades_block(blend_band))
    want = reference_visibility(depths, blend_band)
    bad = np.abs(got - want) > 1e-4
    assert not bad.any(), (
        f"blend_band {blend_band}: depth {depths[bad][:6]} gives {got[bad][:6]}, "
        f"expected {want[bad][:6]}")


@pytest.mark.gpu
def test_shader_blend_is_continuous_at_the_splits(vk_ctx, harness):
    """What the blend is for: just before a split, the visibility already is the next
    cascade's (no seam); halfway through the band, halfway between the two; the first
    part of a cascade is its own."""
    band = 0.25
    starts = np.r_[0.0, SPLITS[:-1]]
    before = SPLITS[:-1] - 1e-4
    after = SPLITS[:-1] + 1e-4
    middle = SPLITS[:-1] - 0.5 * band * (SPLITS[:-1] - starts[:-1])
    early = starts[:-1] + 0.5 * (1 - band) * (SPLITS[:-1] - starts[:-1])
    depths = np.concatenate([before, after, middle, early])
    got = run_visibility(vk_ctx, harness, depths, cascades_block(band)).reshape(4, -1)
    own, nxt = LAYER_VALUES[:-1], LAYER_VALUES[1:]
    np.testing.assert_allclose(got[0], got[1], atol=1e-3, err_msg="a seam at a split")
    np.testing.assert_allclose(got[1], nxt, atol=1e-5)
    np.testing.assert_allclose(got[2], (own + nxt) / 2, atol=1e-4)
    np.testing.assert_allclose(got[3], own, atol=1e-6)


# -- (d) the blend, end to end -----------------------------------------------------------------

@pytest.fixture(scope="module")
def default_scene_bands(vk_ctx) -> dict[str, Any]:
    """The default scene's HDR image at a few blend_band values, the view depth of every
    pixel (unprojected from the depth buffer with the camera's inverse projection) and the
    splits of the cascades the frames used."""
    from himalaya.app.renderer import Renderer
    from himalaya.passes.raster.cascades_block import SHADOW_CASCADES

    size = (256, 144)
    images = {}
    # coarse maps: neighbouring cascades disagree on more pixels (wider penumbrae); no
    # ambient occlusion, whose noise changes from frame to frame
    with Renderer(None, ctx=vk_ctx, size=size, env_size=32, settings={"msaa": 1},
                  overrides={"shadows": {"resolution": 256},
                             "gtao": {"enabled": False}}) as r:
        for band in (0.0, 0.2, 0.5):
            r.set("shadows", blend_band=band)
            images[band] = r.render_hdr(1)[..., :3].astype(np.float64)
        ex = r.executor
        z = ex.readback("depth")[..., 0].astype(np.float64)
        handle = ex._phys["cascades"].handles[(ex.frame - 1) % 2]
        mapped = r.ctx.resources.buffer(handle).mapped
        block = np.frombuffer(bytes(mapped[: SHADOW_CASCADES.itemsize]), SHADOW_CASCADES)[0]
        inv_proj = ex.camera.inv_proj
    # a module fixture runs before the per-test validation guard starts listening
    assert not vk_ctx.validation.messages, "\n".join(vk_ctx.validation.messages)
    w, h = size
    x = (np.arange(w) + 0.5) / w * 2.0 - 1.0
    y = (np.arange(h) + 0.5) / h * 2.0 - 1.0
    xx, yy = np.meshgrid(x, y)
    ndc = np.stack([xx, yy, z, np.ones_like(z)], axis=-1)
    view = ndc @ inv_proj.T
    sky = z <= 0.0  # reverse-Z: the far end of an infinite projection
    depth = np.full_like(z, np.inf)
    depth[~sky] = -view[~sky, 2] / view[~sky, 3]
    splits = block["splits"][: int(block["count"])].astype(np.float64)
    return {"images": images, "depth": depth, "splits": splits}


def _fraction_through_cascade(depth: np.ndarray, splits: np.ndarray) -> np.ndarray:
    """Where each pixel lies in its cascade, 0 at its start and 1 at its split; NaN
    beyond the last split."""
    starts = np.r_[0.0, splits[:-1]]
    index = np.searchsorted(splits, depth)  # depth <= split[i]: cascade i
    inside = index < len(splits)
    i = np.minimum(index, len(splits) - 1)
    frac = (depth - starts[i]) / (splits[i] - starts[i])
    return np.where(inside, frac, np.nan)


@pytest.mark.gpu
@pytest.mark.parametrize("band", [0.2, 0.5])
def test_blend_band_changes_only_the_end_of_each_cascade(default_scene_bands, band):
    """Against blend_band 0, a band changes pixels only in the last ``band`` of their
    cascade, never at its start; and the change grows toward the split (where the next
    cascade takes over fully), so the second half of the band changes more than the
    first."""
    data = default_scene_bands
    base, image = data["images"][0.0], data["images"][band]
    frac = _fraction_through_cascade(data["depth"], data["splits"])
    changed = np.abs(image - base).max(axis=-1) > 0.0
    assert changed.sum() >= 100, "the scene should show the blend"
    where = frac[changed]
    assert not np.isnan(where).any(), "pixels beyond the shadow distance changed"
    # a hair of slack for the depth buffer's precision at the band's start, where t = 0
    assert where.min() >= 1.0 - band - 1e-3, (
        f"blend_band {band} changed pixels {where.min():.3f} of the way into a cascade")
    rel = np.abs(image - base).max(axis=-1) / np.maximum(base.max(axis=-1), 1e-6)
    first = (frac >= 1.0 - band) & (frac < 1.0 - band / 2)
    second = (frac >= 1.0 - band / 2) & (frac <= 1.0)
    assert rel[second].mean() > 1.5 * rel[first].mean(), (
        "the blend should ramp toward the next cascade at the split")
