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
    from himalaya.passes.ui import imgui_backend

    with Renderer(None, PT, size=(32, 24), env="sky", env_size=32, ctx=vk_ctx,
                  overrides={"trace": {"target_samples": 3}}) as r:
        yield r
    imgui_backend.shutdown(vk_ctx)  # the denoised image's texture


def frames_until(renderer, monitor, condition, limit=200, render=None):
    """Render (``render``, or a plain frame) and update until ``condition()``; the frames
    it took."""
    for n in range(limit):
        if condition():
            return n
        (render or renderer.executor.render_frame)()
        monitor.update()
    raise AssertionError("timed out")


@pytest.mark.gpu
def test_the_count_stops_at_the_target_and_nothing_is_rejected(renderer):
    from himalaya.app.viewer.pt_monitor import PathTracingMonitor

    m = PathTracingMonitor(renderer, check_every=1)
    try:
        for expected in (1, 2, 3, 3, 3):
            renderer.executor.render_frame()
            m.update()
            assert m.samples == expected
        # counted from readbacks that finish a frame or more later, never waited for
        frames_until(renderer, m, lambda: m.rejected_at == 3)
        assert m.target == 3 and m.rejected == 0
        renderer.set("trace", target_samples=0)  # a parameter change restarts it
        renderer.executor.render_frame()
        m.update()
        assert m.samples == 1
        frames_until(renderer, m, lambda: 1 <= m.rejected_at < 3)
    finally:
        m.close()


@pytest.mark.gpu
def test_denoising_never_waits_for_the_gpu_or_oidn(renderer, monkeypatch):
    pytest.importorskip("pyoidn")
    from himalaya.app.viewer.pt_monitor import PathTracingMonitor

    def no_waiting(*_a, **_k):
        raise AssertionError("the render loop waited")

    from himalaya.passes.ui import imgui_backend

    m = PathTracingMonitor(renderer)
    renderer.set("trace", target_samples=0)
    live = renderer.ctx.resources.live_count()
    try:
        renderer.executor.render(2)
        with monkeypatch.context() as patch:
            # whatever blocks the render thread: the sync readback, a device wait
            patch.setattr(renderer.executor, "readback", no_waiting)
            patch.setattr(renderer.ctx, "wait_idle", no_waiting)
            m.denoise_now()
            assert m.reading
            took = frames_until(renderer, m, lambda: m.denoised_texture() is not None)
        assert took >= 1 and m.denoised_samples == 2 and m.samples == 2 + took
    finally:
        m.close()
    imgui_backend.shutdown(renderer.ctx)
    # the readbacks the worker read in place, and the texture, are gone
    assert renderer.ctx.resources.live_count() == live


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
        renderer.executor.reset_accumulation()  # what a camera move does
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


@pytest.mark.gpu
def test_an_auto_denoise_due_while_a_readback_is_in_flight_follows_it(renderer,
                                                                      monkeypatch):
    pytest.importorskip("pyoidn")
    from himalaya.app.viewer.pt_monitor import PathTracingMonitor
    from himalaya.graph.executor.readback import FrameReadback

    busy = [True]
    ready = FrameReadback.ready
    monkeypatch.setattr(FrameReadback, "ready", lambda self: not busy[0] and ready(self))
    # the accumulation stops at 6: the next multiple (8) never comes, so only a denoise
    # that follows the readback in flight can happen at all
    renderer.set("trace", target_samples=6)
    m = PathTracingMonitor(renderer)
    m.auto_every = 4
    try:
        for _ in range(4):  # the rejected-sample count of sample 1 is still in flight at 4
            renderer.executor.render_frame()
            m.update()
        assert m.reading and m.samples == 4
        busy[0] = False
        renderer.executor.wait_idle()  # that readback is done: the next update takes it
        frames_until(renderer, m, lambda: m.denoised_texture() is not None)
        assert m.denoised_samples == 5  # the first frame after 4 that could
    finally:
        m.close()


@pytest.mark.gpu
def test_the_accumulation_is_a_job_that_ends_at_its_target(renderer):
    from himalaya.app.viewer.pt_monitor import PathTracingMonitor

    m = PathTracingMonitor(renderer)  # checks every 64 samples: 3 is no multiple
    ex = renderer.executor
    try:
        m.render_frame()
        run = m.run
        assert run is not None and run.job.iterations == 3 and run.progress() == 1 / 3
        m.update()
        for _ in range(2):
            m.render_frame()
            m.update()
        assert run.done() and m.complete and m.samples == 3 and m.eta == 0.0
        rate = m.rate
        assert rate is not None and rate > 0
        # done: plain frames from here on, the job (and its rate) as it ended
        frames = ex.total_frames
        m.render_frame()
        assert ex.total_frames == frames + 1 and run.submitted == 3 and m.rate == rate
        # the last sample is counted, though no multiple of check_every
        frames_until(renderer, m, lambda: m.rejected_at == 3, render=m.render_frame)
        assert m.rejected == 0
        # a parameter change is another accumulation: another job, open-ended at 0
        renderer.set("trace", target_samples=0)
        assert m.rate is None and not m.complete  # the old job is not this one's
        m.render_frame()
        assert m.run is not run and m.run is not None and m.run.progress() is None
        open_ended = m.run
        ex.reset_accumulation()  # what a camera move does: it is cancelled
        m.render_frame()
        assert m.run is not open_ended and m.run.submitted == 1 and m.samples == 1
    finally:
        m.close()
    assert m.run is None


@pytest.mark.gpu
def test_auto_denoise_also_denoises_the_last_sample_of_the_job(renderer):
    pytest.importorskip("pyoidn")
    from himalaya.app.viewer.pt_monitor import PathTracingMonitor

    m = PathTracingMonitor(renderer)
    m.auto_every = 2  # the target, 3, is no multiple: the job's end asks for it
    try:
        frames_until(renderer, m, lambda: m.denoised_samples == 3, render=m.render_frame)
        assert m.complete and m.denoised_texture() is not None
    finally:
        m.close()
