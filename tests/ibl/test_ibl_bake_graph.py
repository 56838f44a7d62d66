"""The IBL bake runs as pipelines/ibl_bake.yaml and bakes what the hand-barriered
recording it replaced baked: every mip and face of the four images within 1e-3 relative
on every shipped HDRI, on lavapipe with synchronization validation on.

tests/ibl/references/ibl_*.npz were written by that recording (scene/ibl/recording.py at
b7d32ee) for the parameters below, from each HDRI read at every 8th texel; they are
frozen, not regenerated."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.rhi.commands import readback_image
from himalaya.scene.environment import load_hdr
from himalaya.scene.ibl.baker import BAKE_PIPELINE, IBLBaker, sanitize_equirect
from himalaya.scene.ibl.params import BakeParams
from tests.golden import skip_unless_reference_device

pytestmark = pytest.mark.gpu
REFERENCES = Path(__file__).resolve().parent / "references"
PARAMS = BakeParams(cube_size=32, irradiance_size=8, specular_mips=4, samples=64,
                    lut_size=32, lut_samples=64)
HDRIS = ["adams_place_bridge_1k", "empty_warehouse_01_1k", "studio_small_03_1k",
         "venice_sunset_1k"]


def test_the_bake_is_a_pipeline_file():
    assert BAKE_PIPELINE.name == "ibl_bake.yaml" and BAKE_PIPELINE.is_file()
    # the hand-written barriers are gone from scene/
    assert not (Path(__file__).resolve().parents[2] / "himalaya" / "scene" / "ibl"
                / "recording.py").exists()


@pytest.mark.parametrize("hdri", HDRIS)
def test_graph_bake_matches_the_recording(vk_ctx, assets, hdri):
    """A regression guard, not a correctness reference: the references are what the old
    recording baked, so this says the graph bakes the same, not that the bake is right
    (tests/ibl/test_bake.py and tests/raster/test_ibl_furnace.py say that). Checked per
    texel, so no local error is averaged away."""
    skip_unless_reference_device(vk_ctx)  # bilinear weights of other GPUs differ by 1e-2
    equirect = load_hdr(assets / "hdri" / f"{hdri}.hdr")[::8, ::8]  # 128x64
    reference = np.load(REFERENCES / f"ibl_{hdri}.npz")
    ibl = IBLBaker(vk_ctx).bake(sanitize_equirect(equirect), **PARAMS.as_dict())
    try:
        seen = 0
        for name, handle in ibl.handles().items():
            d = vk_ctx.resources.image(handle).desc
            for m in range(d.mips):
                for layer in range(d.layers):
                    got = readback_image(vk_ctx, handle, "SHADER_READ_ONLY_OPTIMAL", m, layer)
                    want = reference[f"{name}_{m}_{layer}"].astype(np.float64)
                    scale = np.maximum(np.abs(want), 1e-3)
                    worst = float(np.max(np.abs(got.astype(np.float64) - want) / scale))
                    assert worst <= 1e-3, f"{name} mip {m} layer {layer}: {worst:.2e}"
                    seen += 1
        assert seen == len(reference.files)
    finally:
        ibl.destroy(vk_ctx)


def test_the_bake_does_not_depend_on_the_order_within_a_level(vk_ctx, assets):
    """RPS's check on the bake (its prefilter passes share one level)."""
    from himalaya.graph.executor import Executor, Job
    from himalaya.graph.executor.store import PersistentStore
    from himalaya.graph.state import CompileOptions
    from himalaya.rhi import vk
    from himalaya.rhi.commands import upload_image
    from himalaya.rhi.desc import ImageDesc
    from himalaya.scene.ibl.baker import _subsamples, bake_settings

    rgba = sanitize_equirect(load_hdr(assets / "hdri" / "venice_sunset_1k.hdr")[::16, ::16])
    h, w = rgba.shape[:2]

    def bake(seed: int | None) -> list[np.ndarray]:
        store = PersistentStore(vk_ctx)
        usage = vk.VK_IMAGE_USAGE_SAMPLED_BIT | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
        src = vk_ctx.resources.create_image("eq", ImageDesc("rgba32f", w, h, usage=usage))
        upload_image(vk_ctx, src, rgba, "SHADER_READ_ONLY_OPTIMAL")
        store.adopt("equirect", src, "k")
        settings = bake_settings(PARAMS, _subsamples(w, PARAMS.cube_size))
        try:
            with Executor(vk_ctx, BAKE_PIPELINE, CompileOptions(
                    viewport=(1, 1), settings=settings, random_order_seed=seed),
                    store=store) as ex:
                run = ex.start(Job(1))
                run.step()  # read before the job is done and the plan drops its writers
                images = [ex.readback("prefiltered", mip=m, layer=2) for m in range(4)]
                run.finish()
                return images
        finally:
            store.destroy()

    base = bake(None)
    for seed in (1, 2, 3):
        for a, b in zip(bake(seed), base, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"seed {seed}")
