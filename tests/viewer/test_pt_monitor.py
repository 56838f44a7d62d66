"""The viewer's path-tracing state without a window: sample count, target, rejected
samples, and a background denoise that belongs to one accumulation."""

from __future__ import annotations

from pathlib import Path

import pytest

PT = Path(__file__).resolve().parents[2] / "pipelines" / "reference_pt.yaml"


@pytest.fixture
def renderer(vk_ctx):
    from himalaya.app.renderer import Renderer

    if not vk_ctx.caps.ray_tracing:
        pytest.skip("no ray tracing on this device")
    with Renderer(None, PT, size=(32, 24), env="sky", env_size=32, ctx=vk_ctx,
                  overrides={"trace": {"target_samples": 3}}) as r:
        yield r


@pytest.mark.gpu
def test_the_count_stops_at_the_target_and_nothing_is_rejected(renderer):
    from himalaya.app.viewer.pt_monitor import PathTracingMonitor

    m = PathTracingMonitor(renderer, check_every=1)
    try:
        for expected in (1, 2, 3, 3, 3):
            renderer.executor.render_frame()
            m.update()
            assert m.samples == expected
        assert m.target == 3 and m.rejected == 0
        renderer.set("trace", target_samples=0)  # a parameter change restarts it
        renderer.executor.render_frame()
        m.update()
        assert m.samples == 1
    finally:
        m.close()


@pytest.mark.gpu
def test_a_denoised_image_is_shown_only_for_its_accumulation(renderer):
    pytest.importorskip("pyoidn")
    from himalaya.app.viewer.pt_monitor import PathTracingMonitor

    m = PathTracingMonitor(renderer)
    try:
        assert m.denoised_texture() is None
        renderer.executor.render(2)
        m.denoise_now()
        m.wait()
        assert m.denoised_texture() is not None and m.denoised_samples == 2
        renderer.executor.reset_history()  # what a camera move does
        renderer.executor.render_frame()
        assert m.denoised_texture() is None
        # a rebuild restarts the frame count from 0: still another accumulation
        renderer.executor.render(2)
        m.denoise_now()
        m.wait()
        assert m.denoised_texture() is not None
        renderer.resize((40, 30))
        renderer.executor.render(2)
        assert m.denoised_texture() is None
    finally:
        m.close()
