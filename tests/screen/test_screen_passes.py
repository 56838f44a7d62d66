"""The screen-space passes one by one on lavapipe, against numpy: the depth pyramid's
levels (odd sizes included), the bilateral filter's weights, and extreme parameters that
must leave every image finite."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.passes.screen.depth_pyramid import BACKGROUND_DEPTH

pytestmark = pytest.mark.gpu
ODD = (101, 67)  # odd at every level: the last texel of a level covers three above it


def raster(ctx, scene=None, size=ODD, **kw):
    from himalaya.app.renderer import Renderer

    return Renderer(scene, ctx=ctx, size=size, env_size=32, bake="none",
                    settings={"aliasing": False}, **kw)


def _reduce(level: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """The next level as depth_pyramid.comp makes it: per texel the nearest (r) and the
    harmonic mean (g) of the 2x2 above it, 3 wide (or high) at an odd level's last
    texel."""
    h, w = level.shape[:2]
    out = np.zeros((size[1], size[0], 2))
    for y in range(size[1]):
        y1 = 2 * y + 2 + (h - 2 * size[1] if y == size[1] - 1 else 0)
        for x in range(size[0]):
            x1 = 2 * x + 2 + (w - 2 * size[0] if x == size[0] - 1 else 0)
            block = level[2 * y:min(y1, h), 2 * x:min(x1, w)]
            out[y, x, 0] = block[..., 0].min()
            out[y, x, 1] = min(block[..., 1].size / (1.0 / block[..., 1]).sum(),
                               BACKGROUND_DEPTH)
    return out


def test_the_pyramid_keeps_the_nearest_and_the_harmonic_mean_at_every_level(vk_ctx):
    with raster(vk_ctx) as r:
        r.render(1)
        ex = r.executor
        depth = ex.readback("depth")[..., 0].astype(np.float64)
        levels = [ex.readback("hiz", mip=m).astype(np.float64) for m in range(5)]
        cam = ex.camera
    h, w = depth.shape
    # mip 0: view depth from the reverse-Z depth, by the inverse projection
    ys, xs = np.mgrid[0:h, 0:w]
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, (ys + 0.5) / h * 2 - 1, depth,
                    np.ones_like(depth)], -1)
    v = ndc @ cam.inv_proj.T
    seen = depth > 0.0
    want = np.full_like(depth, BACKGROUND_DEPTH)
    want[seen] = np.minimum(-v[seen, 2] / v[seen, 3], BACKGROUND_DEPTH)
    np.testing.assert_allclose(levels[0][..., 0], want, rtol=1e-5)
    np.testing.assert_array_equal(levels[0][..., 0], levels[0][..., 1])
    for m in range(1, 5):
        size = (max(w >> m, 1), max(h >> m, 1))
        assert levels[m].shape[:2] == (size[1], size[0])
        np.testing.assert_allclose(levels[m][..., :2], _reduce(levels[m - 1], size),
                                   rtol=1e-5)


def _view_positions(depth: np.ndarray, proj: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """view_depth.glsl's view_position_uv in numpy (proj row-major, as the camera's)."""
    ndc = uv * 2.0 - 1.0
    w = proj[3, 3] - proj[3, 2] * depth
    xy = (ndc * w[..., None] + np.stack([proj[0, 2], proj[1, 2]]) * depth[..., None]
          - np.stack([proj[0, 3], proj[1, 3]])) / np.array([proj[0, 0], proj[1, 1]])
    return np.concatenate([xy, -depth[..., None]], -1)


def _bilateral(ao, depth, normal, view, proj, radius, depth_sigma, normal_power):
    """ao_filter.comp's visibility for a full-resolution AO image, in float64."""
    h, w = depth.shape
    ys, xs = np.mgrid[0:h, 0:w]
    uv = np.stack([(xs + 0.5) / w, (ys + 0.5) / h], -1)
    P = _view_positions(depth, proj, uv)
    length = np.linalg.norm(normal, axis=-1, keepdims=True)
    n = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    n_view = n @ view[:3, :3].T
    valid = (depth < BACKGROUND_DEPTH) & (length[..., 0] > 1e-4)
    sigma = max(0.5 * radius, 0.5)
    total = np.zeros((h, w))
    weight = np.zeros((h, w))
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            qy, qx = ys + dy, xs + dx
            inside = (qy >= 0) & (qy < h) & (qx >= 0) & (qx < w)
            cy, cx = np.clip(qy, 0, h - 1), np.clip(qx, 0, w - 1)
            ok = inside & valid[cy, cx]
            plane = np.abs(np.einsum("...i,...i", n_view, P[cy, cx] - P))
            wt = np.exp(-(dx * dx + dy * dy) / (2 * sigma * sigma))
            wt = wt * np.exp(-plane / (depth_sigma * depth))
            wt = wt * np.clip(np.einsum("...i,...i", n, n[cy, cx]), 0, 1) ** normal_power
            wt = np.where(ok, wt, 0.0)
            total += wt * ao[cy, cx]
            weight += wt
    out = np.where(weight > 1e-6, total / np.maximum(weight, 1e-300), ao)
    return np.where(valid, np.clip(out, 0, 1), 1.0), valid


def test_the_bilateral_filter_weighs_as_its_numpy_model(vk_ctx):
    """At full resolution each output is the weighted mean of the AO texels around it:
    a Gaussian in distance, times exp(-distance from the tangent plane / (sigma depth)),
    times the normals' cosine to a power. Edges keep: the weights of taps across them
    vanish."""
    with raster(vk_ctx, size=(96, 64)) as r:
        r.render(1)
        ex = r.executor
        raw = ex.readback("ao_raw").astype(np.float64)
        depth = ex.readback("hiz")[..., 0].astype(np.float64)
        normal = ex.readback("normal")[..., :3].astype(np.float64)
        got = ex.readback("ao_filtered").astype(np.float64)[..., 3]
        params = ex.params_of("ao_filter")
        view, proj = ex.camera.view, ex.camera.proj
    want, valid = _bilateral(raw[..., 3], depth, normal, view, proj, params["radius"],
                             params["depth_sigma"], params["normal_power"])
    # half-float images in and out
    np.testing.assert_allclose(got[valid], want[valid], atol=2e-3)
    assert (got[~valid] == 1.0).all()
    assert np.abs(got - raw[..., 3])[valid].mean() > 1e-3, "the filter should smooth"


EXTREMES = [
    {"gtao": {"radius": 100.0, "slices": 16, "steps": 32, "thickness": 1.0, "falloff": 0.0,
              "max_screen_radius": 1.0}},
    {"gtao": {"radius": 0.001, "slices": 1, "steps": 1, "resolution": "half"}},
    {"ao_filter": {"radius": 0, "depth_sigma": 1e-6, "normal_power": 128.0},
     "ao_temporal": {"max_history": 1, "depth_tolerance": 1e-6, "normal_tolerance": 1.0,
                     "clamp_margin": 0.0}},
    {"contact_shadows": {"ray_length": 100.0, "steps": 64, "thickness": 0.001,
                         "max_screen_length": 1.0}},
    {"contact_shadows": {"ray_length": 0.001, "steps": 1, "thickness": 100.0}},
]


@pytest.mark.parametrize("overrides", EXTREMES, ids=lambda o: ",".join(o))
def test_extreme_parameters_leave_every_image_finite(vk_ctx, overrides):
    with raster(vk_ctx, size=(64, 48), overrides=overrides) as r:
        r.render(3)
        ex = r.executor
        for name in ("ao_raw", "ao_filtered", "ao", "ao_meta", "contact_shadow", "hdr"):
            image = ex.readback(name).astype(np.float64)
            assert np.isfinite(image).all(), name
        ao = ex.readback("ao").astype(np.float64)[..., 3]
        assert ao.min() >= 0.0 and ao.max() <= 1.0


def test_a_pyramid_level_reads_one_input(vk_ctx, tmp_path):
    """depth_pyramid takes the resolved depth (mip 0) or the level above, not both."""
    from himalaya.app.renderer import Renderer

    text = (tmp_path / "p.yaml")
    text.write_text("""pipeline: p
passes:
  prepass: {type: depth_prepass, reads: {commands: draws}, writes: {depth: dms, normal: nms}}
  cull: {type: gpu_cull, writes: {commands: draws}}
  resolve: {type: depth_resolve, reads: {depth_ms: dms, normal_ms: nms}, writes: {depth: d}}
  hiz: {type: depth_pyramid, reads: {depth: d, src: d}, writes: {dst: hiz}}
outputs: [hiz]
""")
    with pytest.raises(ValueError, match="not both or neither"):
        Renderer(None, text, ctx=vk_ctx, size=(32, 32), env=None, bake="none")
