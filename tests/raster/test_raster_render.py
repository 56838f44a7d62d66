"""The raster path on lavapipe: every shipped asset renders with zero validation messages
and no NaN/Inf in any graph resource; small references checked with FLIP."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.golden import assert_matches_golden, skip_unless_reference_device

pytestmark = pytest.mark.gpu
REFERENCES = Path(__file__).resolve().parent / "references"
SIZE = (96, 64)
ASSET_MODELS = [
    "AlphaBlendModeTest/AlphaBlendModeTest.glb", "BoxTextured/BoxTextured.glb",
    "DamagedHelmet/DamagedHelmet.glb", "MultiUVTest/MultiUVTest.glb",
    "NormalTangentMirrorTest/NormalTangentMirrorTest.glb",
    "NormalTangentTest/NormalTangentTest.glb", "OrientationTest/OrientationTest.glb",
    "Suzanne/Suzanne.gltf", "TextureCoordinateTest/TextureCoordinateTest.glb",
    "TextureSettingsTest/TextureSettingsTest.glb",
    "TextureTransformTest/TextureTransformTest.gltf", "TwoSidedPlane/TwoSidedPlane.gltf",
]


def renderer(ctx, scene, **kw):
    from himalaya.app.renderer import Renderer

    kw.setdefault("size", SIZE)
    kw.setdefault("env_size", 32)
    return Renderer(scene, ctx=ctx, **kw)


def assert_finite_resources(r) -> None:
    """Every single-sampled image of the frame, and the display output, hold no NaN/Inf.
    A transient whose memory a later resource of the frame reuses is checked through
    that one (reading it back would read the later one's contents)."""
    ex = r.executor
    for res in r.plan.resources:
        if res.type != "image" or res.samples > 1 or r.plan.overwritten_later(res.name):
            continue
        if res.layers > 1:
            from himalaya.rhi.commands import readback_image

            image = ex._phys[res.name].handles[0]
            for layer in range(res.layers):
                data = readback_image(r.ctx, image, res.final_layout, layer=layer)
                assert np.isfinite(data).all(), f"{res.name} layer {layer}"
            continue
        data = ex.readback(res.name)
        assert np.isfinite(data.astype(np.float64)).all(), res.name


def test_default_scene(vk_ctx):
    with renderer(vk_ctx, None) as r:
        assert {"shadows", "skybox"} <= {p.name for p in r.plan.passes}
        ldr = r.render(2)
        assert_finite_resources(r)
        hdr = r.render_hdr(1)
    assert ldr.shape == (SIZE[1], SIZE[0], 4)
    assert np.isfinite(hdr).all() and hdr[..., :3].min() >= 0.0
    assert 20 < ldr[..., :3].mean() < 235


@pytest.mark.parametrize("model", ASSET_MODELS)
def test_every_asset_renders(vk_ctx, assets, model):
    with renderer(vk_ctx, assets / "gltf" / model) as r:
        ldr = r.render(2)
        assert_finite_resources(r)
    assert ldr[..., :3].std() > 1.0, "a flat image: nothing was drawn"


REFERENCE_SCENES = {
    "default": None,
    "damaged_helmet": "DamagedHelmet/DamagedHelmet.glb",
    "alpha_blend": "AlphaBlendModeTest/AlphaBlendModeTest.glb",
    "suzanne": "Suzanne/Suzanne.gltf",
}


# (mean, 99th percentile) of per-pixel FLIP over the content crop (tests/golden.py) that
# each golden may reach. Measured on lavapipe (Mesa, llvmpipe), two runs bit-identical:
#   default         0.0     0.0    (remade 2026-12-22: the old one predated the light tiles
#                                   and the BRDF numerics fixes, 0.020 / 0.129)
#   damaged_helmet  0.0027  0.013
#   alpha_blend     0.0015  0.009
#   suzanne         0.0050  0.028
# Each limit is 1.5 to 3 times its measurement: headroom for another Mesa or CPU that
# rounds differently. Two IBL sign bugs the old whole-frame mean < 0.02 let through
# (damaged_helmet at 0.014 with the diffuse weighted by 1 + E, alpha_blend at 0.015 with
# reflect(V, N)) score 0.043 and 0.053 mean, 0.21 and 0.16 p99 on their crops.
GOLDEN_LIMITS = {
    "default": (0.006, 0.04),
    "damaged_helmet": (0.006, 0.04),
    "alpha_blend": (0.004, 0.03),
    "suzanne": (0.01, 0.06),
}


@pytest.mark.parametrize("name", sorted(REFERENCE_SCENES))
def test_matches_reference(vk_ctx, assets, name):
    """A regression guard, not a correctness reference: the golden frames were made by this
    renderer, so they notice a frame that moved, not one that was always wrong (the
    analytic and path-traced tests say what is right). FLIP is taken over the crop of the
    reference that holds content, as a mean and a 99th percentile, so a local error is not
    averaged away by the sky."""
    from PIL import Image

    skip_unless_reference_device(vk_ctx)
    model = REFERENCE_SCENES[name]
    with renderer(vk_ctx, None if model is None else assets / "gltf" / model,
                  size=(128, 96)) as r:
        image = r.render(2)
    reference = np.array(Image.open(REFERENCES / f"{name}.png"))
    max_mean, max_high = GOLDEN_LIMITS[name]
    assert_matches_golden(reference, image, max_mean=max_mean, max_high=max_high)


@pytest.mark.parametrize("msaa", [1, 2, 4, 8])
def test_msaa_sample_counts(vk_ctx, msaa):
    from himalaya.graph.errors import GraphError

    if msaa not in vk_ctx.caps.msaa_sample_counts:
        with pytest.raises(GraphError, match=f"needs {msaa} samples"):
            renderer(vk_ctx, None, settings={"msaa": msaa})
        pytest.skip(f"{vk_ctx.caps.device_name} renders only "
                    f"{vk_ctx.caps.msaa_sample_counts} samples (the refusal was checked)")
    # aliasing off: every intermediate image stays readable after the frame
    with renderer(vk_ctx, None, settings={"msaa": msaa, "aliasing": False}) as r:
        assert r.plan.resource("hdr_ms").samples == msaa
        r.render(1)
        assert_finite_resources(r)
