"""The example pipelines render the expected pixels on lavapipe, validation on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.graph.state import CompileOptions

pytestmark = pytest.mark.gpu
EXAMPLES = Path(__file__).resolve().parents[2] / "pipelines" / "examples"


def srgb8(linear: np.ndarray) -> np.ndarray:
    c = np.clip(linear, 0.0, 1.0)
    s = np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)
    return np.round(s * 255.0)


def executor(ctx, name: str, size=(64, 64), **options):
    from himalaya.graph.executor import Executor

    return Executor(ctx, EXAMPLES / f"{name}.yaml", CompileOptions(viewport=size, **options))


def test_triangle_pixels(vk_ctx):
    w = h = 64
    with executor(vk_ctx, "triangle") as ex:
        ex.render(2)
        img = ex.readback().astype(np.float64)
    assert img.shape == (h, w, 4)
    # NDC vertices of the triangle and their colours (red, green, blue)
    verts = np.array([[0.0, -0.6], [0.6, 0.6], [-0.6, 0.6]])
    px = (verts + 1.0) * 0.5 * np.array([w, h])
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    a, b, c = px
    area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    l0 = ((b[0] - xs) * (c[1] - ys) - (b[1] - ys) * (c[0] - xs)) / area
    l1 = ((c[0] - xs) * (a[1] - ys) - (c[1] - ys) * (a[0] - xs)) / area
    l2 = 1.0 - l0 - l1
    bary = np.stack([l0, l1, l2], -1)
    inside = (bary > 0.03).all(-1)
    outside = (bary < -0.03).any(-1)
    expected = srgb8(bary)
    assert inside.sum() > 300 and outside.sum() > 1000
    np.testing.assert_allclose(img[inside][:, :3], expected[inside], atol=2.0)
    assert (img[outside][:, :3] == 0).all()
    assert (img[..., 3] == 255).all()


def test_fan_in_pixels_and_one_level(vk_ctx):
    with executor(vk_ctx, "fan_in", size=(64, 48)) as ex:
        assert ex.plan.levels[0] == ("gradient", "checker")
        level0 = [b for b in ex.plan.barriers if b.level == 0]
        assert {b.before for b in level0} == {"gradient", "checker"}
        ex.render(3)
        img = ex.readback().astype(np.float64)
        hdr = ex.readback("hdr")
    ys, xs = np.mgrid[0:48, 0:64]
    red = (xs + 0.5) / 64.0
    blue = ((xs // 4 + ys // 4) & 1).astype(np.float64)
    np.testing.assert_allclose(hdr[..., 0], red, atol=1e-3)
    np.testing.assert_array_equal(hdr[..., 2], blue)
    np.testing.assert_allclose(img[..., 0], srgb8(red), atol=1.0)
    np.testing.assert_array_equal(img[..., 2], srgb8(blue))
    assert (img[..., 1] == 0).all()


def pcg_hash(v: np.ndarray) -> np.ndarray:
    v = v.astype(np.uint64)
    mask = np.uint64(0xFFFFFFFF)
    state = (v * np.uint64(747796405) + np.uint64(2891336453)) & mask
    word = (((state >> ((state >> np.uint64(28)) + np.uint64(4))) ^ state)
            * np.uint64(277803737)) & mask
    return ((word >> np.uint64(22)) ^ word) & mask


def noise(w: int, h: int, frame: int) -> np.ndarray:
    ys, xs = np.mgrid[0:h, 0:w].astype(np.uint64)
    v = (xs + np.uint64(w) * (ys + np.uint64(h) * np.uint64(frame))) & np.uint64(0xFFFFFFFF)
    return (pcg_hash(v) >> np.uint64(8)).astype(np.float64) / 16777216.0


def test_temporal_history_is_a_running_mean(vk_ctx):
    w, h, frames = 32, 24, 6
    with executor(vk_ctx, "temporal", size=(w, h)) as ex:
        assert ex.plan.resource("accum").lifetime == "temporal"
        ex.render(frames)
        accum = ex.readback("accum")[..., 0]
    expected = np.mean([noise(w, h, f) for f in range(frames)], axis=0)
    # fp16 storage of the running mean: error well under 1e-3 per step
    np.testing.assert_allclose(accum, expected, atol=3e-3)


def test_accumulation_epochs_are_unique_across_executors(vk_ctx):
    """What the viewer tells accumulations apart by: a new executor (which may reuse a
    destroyed one's id) never repeats an epoch."""
    seen = set()
    for _ in range(2):
        with executor(vk_ctx, "temporal", size=(32, 24)) as ex:
            seen.add(ex.accumulation_epoch)
            ex.reset_accumulation()
            seen.add(ex.accumulation_epoch)
            ex.invalidate_history()
            seen.add(ex.accumulation_epoch)
            ex.resize((16, 16))
            seen.add(ex.accumulation_epoch)
    assert len(seen) == 8


def test_resize_recreates_managed_images_and_resets_history(vk_ctx):
    with executor(vk_ctx, "temporal", size=(32, 24)) as ex:
        ex.render(3)
        old = ex._phys["accum"].handles[0]
        ex.resize((40, 20))
        assert ex.plan.resource("accum").width == 40
        ex.render(1)  # the first frame after a resize has no history
        accum = ex.readback("accum")[..., 0]
        assert accum.shape == (20, 40)
        np.testing.assert_allclose(accum, noise(40, 20, 3), atol=1e-3)
        # the image of the old size is gone: its handle is stale
        from himalaya.rhi.handles import StaleHandleError

        with pytest.raises(StaleHandleError, match=r"accum\[0\]"):
            vk_ctx.resources.get(old)


def test_destroy_frees_everything(vk_ctx):
    before = vk_ctx.resources.live_count()
    stats = vk_ctx.memory.stats().bytes_allocated
    with executor(vk_ctx, "fan_in") as ex:
        ex.render(2)
        assert vk_ctx.resources.live_count() > before
    assert vk_ctx.resources.live_count() == before
    assert vk_ctx.memory.stats().bytes_allocated == stats


def test_param_change_rewrites_the_block_and_changes_image(vk_ctx):
    with executor(vk_ctx, "triangle", size=(32, 32)) as ex:
        ex.render(1)
        bright = ex.readback().astype(int)
        rebuilds = ex.rebuilds
        ex.set_params("draw", intensity=0.25)
        ex.render(1)
        dim = ex.readback().astype(int)
        assert ex.rebuilds == rebuilds  # not structural: same plan, its Params block rewritten
        center = (16, 16)
        assert dim[center][:3].sum() < bright[center][:3].sum()


def test_timestamps_per_pass(vk_ctx):
    with executor(vk_ctx, "fan_in", size=(32, 32)) as ex:
        ex.render(4)
        ms = ex.timings_ms()
    assert set(ms) == {"gradient", "checker", "blend", "tonemap"}
    assert all(v >= 0.0 for v in ms.values())


def test_bench_pipeline_renders(vk_ctx):
    with executor(vk_ctx, "bench_25", size=(32, 32)) as ex:
        assert len(ex.plan.passes) == 25
        ex.render(3)
        img = ex.readback()
    assert img.shape == (32, 32, 4) and img[..., :3].max() > 0


def test_validation_catches_a_plan_without_barriers(vk_ctx):
    """The guard is only worth something if a missing barrier makes noise: strip the
    fan-in pipeline's barriers and synchronization validation reports the hazards.
    (Layer 1.3.239 follows bound descriptor sets, which is why the executor binds set 2
    instead of pushing it; it follows neither dynamic-rendering attachments nor hazards
    between submissions, which the compiler tests cover instead.)"""
    with executor(vk_ctx, "fan_in", size=(16, 16)) as ex:
        ex._batches.clear()
        ex._record()
        ex.render(2)
        ex.wait_idle()
        messages = list(vk_ctx.validation.messages)
        vk_ctx.validation.clear()
    assert any("SYNC-HAZARD-READ-AFTER-WRITE" in m for m in messages), messages


def test_structural_param_change_recompiles(vk_ctx):
    with executor(vk_ctx, "fan_in", size=(16, 16)) as ex:
        ex.render(1)
        before = ex.rebuilds
        ex.set_params("tonemap", exposure=1.0)  # uniforms only
        assert ex.rebuilds == before
        ex.set_params("gradient", precision="float")  # changes an image format
        assert ex.rebuilds == before + 1
        assert ex.plan.resource("ramp").format == "rgba32f"
        ex.render(2)
        ramp = ex.readback("ramp")
    assert ramp.dtype == np.float32
    np.testing.assert_allclose(ramp[0, :, 0], (np.arange(16) + 0.5) / 16, atol=1e-6)


def test_async_compute_matches_single_queue(vk_ctx):
    """On a device with a compute-only queue family the overlap example runs the pattern
    pass there; the image must equal the single-queue one, with no validation message."""
    if not vk_ctx.caps.async_compute:
        pytest.skip("this device has no async compute queue (lavapipe has one family)")
    with executor(vk_ctx, "async_overlap", size=(64, 64)) as ex:
        ex.render(4)
        single = ex.readback()
    with executor(vk_ctx, "async_overlap", size=(64, 64), async_compute=True) as ex:
        assert ex.plan.pass_("noise").queue == "async_compute"
        assert {s.queue for s in ex.plan.segments} == {"graphics", "async_compute"}
        ex.render(4)
        overlapped = ex.readback()
    np.testing.assert_array_equal(single, overlapped)


def test_async_overlap_plan_on_any_device(vk_ctx):
    with executor(vk_ctx, "async_overlap", size=(32, 32)) as ex:
        ex.render(2)
        img = ex.readback()
    assert img[..., 2].max() > 0 and img[..., 0].max() > 0


def test_tonemap_display_transform_matches_the_pass(vk_ctx):
    """The CPU transform the viewer applies to denoised images is the GPU pass's."""
    from himalaya.graph.registry import REGISTRY

    with executor(vk_ctx, "fan_in", size=(64, 48)) as ex:
        ex.render(1)
        hdr = ex.readback("hdr")
        ldr = ex.readback()
        tonemap = ex.plan.pass_with_role("display_input")
        assert tonemap is not None and ex.plan.role_resource("display_input") == "hdr"
        cls = REGISTRY.get(tonemap.type)
        shown = cls.display_transform(ex.pass_params(tonemap.name), ex.frame_data)(hdr)
    assert np.abs(shown.astype(int) - ldr.astype(int)).max() <= 1


def test_device_limits_are_refused_naming_the_line(vk_ctx, monkeypatch, tmp_path):
    """An image past what the device makes is an error at build time, pointing at the
    resource override (or the pass that declares the image)."""
    import dataclasses

    from himalaya.graph.errors import GraphError

    pipeline = tmp_path / "big.yaml"
    pipeline.write_text("pipeline: big\nresources:\n  ramp: {size: [96, 32]}\npasses:\n"
                        "  gradient: {type: pattern, writes: {out: ramp}}\noutputs: [ramp]\n")
    monkeypatch.setattr(vk_ctx, "caps", dataclasses.replace(vk_ctx.caps,
                                                            max_image_dimension_2d=64))
    from himalaya.graph.executor import Executor

    with pytest.raises(GraphError) as info:
        Executor(vk_ctx, pipeline, CompileOptions(viewport=(32, 32)))
    assert info.value.line == 3 and "'ramp' is 96x32" in str(info.value)
    assert "at most 64 on a side" in str(info.value)
