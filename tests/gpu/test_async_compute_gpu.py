"""Async compute at run time: images both queue families read in one level (concurrent
sharing) give the same pixels as one queue, with sync validation on. lavapipe has a
single queue family, so the cross-queue run skips here; tools/device_bench_v3.sh runs it
on the GPU machine. The single-queue run checks the pipeline itself everywhere."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.graph.state import CompileOptions

pytestmark = pytest.mark.gpu

# x and w are made on graphics in level 0 and read in level 1 by `left` (graphics queue)
# and `right` (async compute queue): both must be created with concurrent sharing
SHARED = """
pipeline: shared_reads
passes:
  checks:
    type: pattern
    queue: graphics
    params: {kind: checker, cell: 4, color_a: [0.1, 0, 0, 1], color_b: [0.6, 0, 0, 1]}
    writes: {out: x}
  ramp:
    type: pattern
    queue: graphics
    params: {kind: gradient, color_a: [0, 0, 0, 1], color_b: [0, 0.8, 0, 1]}
    writes: {out: w}
  left:
    type: blend
    queue: graphics
    params: {weight_a: 1.0, weight_b: 0.5}
    reads: {a: x, b: w}
    writes: {out: l}
  right:
    type: blend
    queue: async_compute
    params: {weight_a: 0.5, weight_b: 1.0}
    reads: {a: x, b: w}
    writes: {out: r}
  join:
    type: blend
    queue: graphics
    params: {weight_a: 1.0, weight_b: 1.0}
    reads: {a: l, b: r}
    writes: {out: hdr}
outputs: [hdr]
"""


def run(ctx, frames: int, **options) -> tuple[np.ndarray, object]:
    from himalaya.graph.executor import Executor
    from himalaya.graph.schema import parse_pipeline

    doc = parse_pipeline(SHARED, "shared_reads.yaml")
    with Executor(ctx, doc, CompileOptions(viewport=(48, 32), **options)) as ex:
        ex.render(frames)
        return ex.readback(), ex.plan


def expected(width: int = 48, height: int = 32) -> np.ndarray:
    xs = (np.arange(width) + 0.5) / width
    checker = ((np.arange(width)[None, :] // 4 + np.arange(height)[:, None] // 4) % 2)
    red = np.where(checker == 0, 0.1, 0.6)
    out = np.zeros((height, width, 4))
    out[..., 0] = 1.5 * red
    out[..., 1] = 1.5 * 0.8 * xs[None, :]
    out[..., 3] = 1.5 * 2.0  # alpha: 1 in each input, weights 1+0.5 and 0.5+1
    return out


def test_shared_reads_on_one_queue(vk_ctx):
    img, plan = run(vk_ctx, 2)
    assert {p.queue for p in plan.passes} == {"graphics"}
    got = img.astype(np.float64)
    want = expected()
    # the checker's phase is the pass's; compare the two red levels it uses and the ramp
    assert set(np.round(np.unique(got[..., 0]), 2)) == set(np.round(np.unique(want[..., 0]), 2))
    np.testing.assert_allclose(got[..., 1], want[..., 1], atol=2e-3)


def test_shared_reads_across_queues_match_one_queue(vk_ctx):
    if not vk_ctx.caps.async_compute:
        pytest.skip("this device has no async compute queue (lavapipe has one family)")
    single, _ = run(vk_ctx, 3)
    overlapped, plan = run(vk_ctx, 3, async_compute=True)
    assert plan.pass_("right").queue == "async_compute"
    assert plan.pass_("left").queue == "graphics"
    sharing = {r.name: r.sharing for r in plan.resources}
    assert sharing["x"] == sharing["w"] == "concurrent"
    assert sharing["r"] == "exclusive"
    np.testing.assert_array_equal(single, overlapped)
