"""``Executor.read_later``: images copied right after a frame and read later, while the
executor keeps rendering (the viewer's path-tracer readbacks), validation on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.graph.state import CompileOptions

pytestmark = pytest.mark.gpu
EXAMPLES = Path(__file__).resolve().parents[2] / "pipelines" / "examples"


def executor(ctx, name: str, size=(32, 24), **options):
    from himalaya.graph.executor import Executor

    return Executor(ctx, EXAMPLES / f"{name}.yaml", CompileOptions(viewport=size, **options))


def until_ready(readback) -> None:
    for _ in range(10_000):
        if readback.ready():
            return
    readback.wait()
    assert readback.ready()


def test_a_readback_holds_its_frame_while_later_frames_render(vk_ctx):
    live = vk_ctx.resources.live_count()
    with executor(vk_ctx, "temporal") as ex:
        ex.render(3)
        later = ex.read_later(["accum", ex.plan.outputs[0]])
        assert later.frame == 3
        ex.render(4)  # the accumulation moves on while the copies are pending
        until_ready(later)
        got = later.result()
        ex.render(1)
        now = ex.readback("accum")
    with executor(vk_ctx, "temporal") as ex:
        ex.render(3)
        expected = {"accum": ex.readback("accum"), "out": ex.readback()}
    np.testing.assert_array_equal(got["accum"], expected["accum"])
    np.testing.assert_array_equal(got[next(k for k in got if k != "accum")], expected["out"])
    assert not np.array_equal(now, got["accum"])
    assert vk_ctx.resources.live_count() == live


def test_several_readbacks_of_one_frame_and_each_is_read_once(vk_ctx):
    with executor(vk_ctx, "temporal") as ex:
        with pytest.raises(RuntimeError, match="no frame has been rendered"):
            ex.read_later(["accum"])
        ex.render(1)
        first = ex.read_later(["accum"])
        again = ex.read_later(["accum"])
        ex.render(3)  # past both slots: their command buffers are reused
        third = ex.read_later(["accum"])
        first.wait()
        a = first.result()
        with pytest.raises(RuntimeError, match="already read"):
            first.result()
        again.wait()
        narrow = again.result(widen=False)["accum"]
        assert narrow.dtype == np.float16 and a["accum"].dtype == np.float32
        np.testing.assert_array_equal(narrow.astype(np.float32), a["accum"])
        third.discard()


def test_views_read_the_copies_in_place_until_released(vk_ctx):
    live = vk_ctx.resources.live_count()
    with executor(vk_ctx, "temporal") as ex:
        ex.render(2)
        expected = ex.readback("accum")
        later = ex.read_later(["accum"])
        ex.render(1)
        later.wait()
        view = later.views()["accum"]
        assert view.dtype == np.float16 and not view.flags.writeable
        np.testing.assert_array_equal(view.astype(np.float32), expected)
        later.release()
        with pytest.raises(RuntimeError, match="already read"):
            later.views()
    assert vk_ctx.resources.live_count() == live


def test_a_discarded_readback_frees_its_memory(vk_ctx):
    live = vk_ctx.resources.live_count()
    with executor(vk_ctx, "temporal") as ex:
        ex.render(2)
        ex.read_later(["accum"]).discard()
        ex.render(3)
    assert vk_ctx.resources.live_count() == live


def test_a_buffer_is_refused(vk_ctx):
    from himalaya.app.renderer import Renderer

    raster = EXAMPLES.parent / "raster.yaml"
    with Renderer(None, raster, size=(16, 16), env="sky", env_size=16, ctx=vk_ctx) as r:
        buffers = [res.name for res in r.plan.resources if res.type == "buffer"]
        assert buffers  # the light grid
        r.executor.render_frame()
        with pytest.raises(ValueError, match="reads graph images"):
            r.executor.read_later(buffers[:1])


def test_a_readback_after_async_compute_and_the_next_frame(vk_ctx):
    """The copies wait for the compute queue's part of the frame, and the next frame's
    compute work waits for the copies (sync validation checks both)."""
    if not vk_ctx.caps.async_compute:
        pytest.skip("this device has no async compute queue (lavapipe has one family)")
    with executor(vk_ctx, "async_overlap", size=(64, 64), async_compute=True) as ex:
        assert ex.plan.pass_("noise").queue == "async_compute"
        written = ex.plan.pass_("noise").slots[0].resource
        ex.render(2)
        later = ex.read_later([written, ex.plan.outputs[0]])
        ex.render(2)
        later.wait()
        got = later.result()
    with executor(vk_ctx, "async_overlap", size=(64, 64)) as ex:
        ex.render(2)
        expected = ex.readback()
    np.testing.assert_array_equal(got[ex.plan.outputs[0]], expected)



def test_an_image_owned_by_the_compute_queue_at_the_end_of_the_frame_is_refused(vk_ctx):
    from himalaya.graph.executor import Executor
    from himalaya.graph.schema import parse_pipeline

    if not vk_ctx.caps.async_compute:
        pytest.skip("this device has no async compute queue (lavapipe has one family)")
    doc = parse_pipeline("""
pipeline: compute_last
passes:
  draw: {type: triangle, writes: {color: tri}}
  noise: {type: pattern, params: {kind: checker}, writes: {out: checks}}
outputs: [tri, checks]
""", "compute_last.yaml")
    with Executor(vk_ctx, doc, CompileOptions(viewport=(32, 32), async_compute=True)) as ex:
        assert ex.plan.resource("checks").final_queue == "async_compute"
        ex.render(1)
        with pytest.raises(ValueError, match="ends the frame on the async_compute queue"):
            ex.read_later(["checks"])
        ex.read_later(["tri"]).discard()
