"""The two meanings of history kept apart: a camera move restarts accumulation but keeps
histories valid (with last frame's view-projection for reprojection); a build, a resize
or an explicit invalidation loses them. And the sub-pixel jitter the settings ask for."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.graph.executor import Executor
from himalaya.graph.frame_data import JITTER_PERIOD, halton, jitter_offset
from himalaya.graph.state import CompileOptions
from himalaya.scene.camera import View, look_at, perspective

pytestmark = pytest.mark.gpu
TEMPORAL = Path(__file__).resolve().parents[2] / "pipelines" / "examples" / "temporal.yaml"


def view(x: float) -> View:
    eye = np.array([x, 1.0, 5.0])
    return View(look_at(eye, np.zeros(3)), perspective(0.8, 4 / 3, 0.1), 0.1, None, 0.8)


def counts(ex: Executor) -> tuple[int, int]:
    fd = ex.frame_data
    return int(fd["history_valid_frames"]), int(fd["accumulated_frames"])


def test_a_camera_move_restarts_accumulation_but_keeps_history(vk_ctx):
    a, b = view(0.0), view(1.0)
    with Executor(vk_ctx, TEMPORAL, CompileOptions(viewport=(32, 24)), camera=a) as ex:
        ex.render(3)
        assert counts(ex) == (2, 2)  # the third frame had two frames behind it
        np.testing.assert_allclose(ex.frame_data["prev_view_proj"], a.view_proj.T, rtol=1e-6)
        ex.set_view(b)
        ex.render_frame()
        assert counts(ex) == (3, 0)
        # reprojection: the frame after a move sees where the old camera was
        np.testing.assert_allclose(ex.frame_data["prev_view_proj"], a.view_proj.T, rtol=1e-6)
        np.testing.assert_allclose(ex.frame_data["view_proj"], b.view_proj.T, rtol=1e-6)
        ex.render_frame()
        assert counts(ex) == (4, 1)
        np.testing.assert_allclose(ex.frame_data["prev_view_proj"], b.view_proj.T, rtol=1e-6)
        ex.invalidate_history()
        ex.render_frame()
        assert counts(ex) == (0, 0)
        # without a valid history the previous view is this one: nothing to reproject
        np.testing.assert_allclose(ex.frame_data["prev_view_proj"], b.view_proj.T, rtol=1e-6)
        ex.render(3)  # a still camera: the fields are left as they are
        ex.set_view(a)
        ex.render_frame()
        np.testing.assert_allclose(ex.frame_data["prev_view_proj"], b.view_proj.T, rtol=1e-6)
        ex.render_frame()
        np.testing.assert_allclose(ex.frame_data["prev_view_proj"], a.view_proj.T, rtol=1e-6)
        ex.resize((16, 16))
        ex.render_frame()
        assert counts(ex) == (0, 0)


def test_the_running_mean_restarts_on_an_accumulation_reset(vk_ctx):
    with Executor(vk_ctx, TEMPORAL, CompileOptions(viewport=(32, 24))) as ex:
        ex.render(4)
        ex.reset_accumulation()
        ex.render_frame()
        noisy = ex.readback("noisy")
        accum = ex.readback("accum")
    # the cumulative blend's first frame after the reset is that frame alone
    np.testing.assert_allclose(accum, noisy, atol=1e-3)


def test_jitter_is_halton_2_3_when_asked_and_zero_otherwise(vk_ctx):
    assert halton(1, 2) == 0.5 and halton(2, 3) == pytest.approx(2 / 3)
    offsets = np.array([jitter_offset(f) for f in range(JITTER_PERIOD)])
    assert (np.abs(offsets) < 0.5).all() and len({tuple(o) for o in offsets}) == JITTER_PERIOD
    assert abs(offsets.mean(axis=0)).max() < 0.05  # centred on the pixel
    with Executor(vk_ctx, TEMPORAL, CompileOptions(viewport=(32, 24))) as ex:
        ex.render(2)
        assert (ex.frame_data["jitter"] == 0).all()
    opts = CompileOptions(viewport=(32, 24), settings={"jitter": True})
    with Executor(vk_ctx, TEMPORAL, opts) as ex:
        for f in range(3):
            ex.render_frame()
            x, y = jitter_offset(f)
            np.testing.assert_allclose(ex.frame_data["jitter"],
                                       [x, y, 2 * x / 32, 2 * y / 24], rtol=1e-6)
