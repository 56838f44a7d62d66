"""Transient aliasing on the device: the raster frame renders the same pixels with images
sharing memory as without, under synchronization validation, and the images it shares
can still be read while nothing has overwritten them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.gpu
PIPELINES = Path(__file__).resolve().parents[2] / "pipelines"


def _render(ctx: Any, aliasing: bool, msaa: int) -> tuple[Any, np.ndarray]:
    from himalaya.app.renderer import Renderer

    with Renderer(None, PIPELINES / "raster.yaml", ctx=ctx, size=(64, 48), env="sky",
                  env_size=16, settings={"aliasing": aliasing, "msaa": msaa}) as r:
        r.executor.render(3)
        return r.plan, r.executor.readback()


@pytest.mark.parametrize("msaa", [1, 4])
def test_the_raster_frame_is_the_same_with_aliasing(vk_ctx: Any, msaa: int) -> None:
    if msaa not in vk_ctx.caps.msaa_sample_counts:
        pytest.skip(f"{vk_ctx.caps.device_name} cannot render {msaa} samples")
    plan, aliased = _render(vk_ctx, True, msaa)
    assert plan.memory.groups, "the raster frame has images with disjoint lifetimes"
    assert plan.memory.image_bytes_aliased < plan.memory.image_bytes
    plain_plan, plain = _render(vk_ctx, False, msaa)
    assert plain_plan.memory.groups == ()
    np.testing.assert_array_equal(aliased, plain)


def test_reading_an_overwritten_image_is_refused(vk_ctx: Any) -> None:
    from himalaya.app.renderer import Renderer

    with Renderer(None, PIPELINES / "raster.yaml", ctx=vk_ctx, size=(32, 24), env="sky",
                  env_size=16, settings={"msaa": 4}) as r:
        r.executor.render(1)
        first = next(g[0] for g in r.plan.memory.groups)
        with pytest.raises(ValueError, match="aliasing: false"):
            r.executor.readback(first)
