"""Persistent images on the device: made by the first frame, kept in the store while
their content key holds (the writers culled), read by a plan rebuilt for a new size and
imported by name by another pipeline; a new key makes them again."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.graph.errors import GraphError
from himalaya.graph.executor import Executor
from himalaya.graph.executor.store import PersistentStore
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.state import CompileOptions

pytestmark = pytest.mark.gpu
PIPELINE = Path(__file__).resolve().parents[2] / "pipelines" / "examples" / "persistent.yaml"
IMPORT = """
pipeline: reader
imports: [baked]
passes:
  twice: {type: blend, params: {weight_a: 1.0, weight_b: 1.0}, reads: {a: baked, b: baked},
          writes: {out: hdr}}
  tonemap:
    type: tonemap
    params: {operator: clamp, metered: false}
    reads: {color: hdr}
    writes: {ldr: ldr}
outputs: [ldr]
"""


def checker(color_b: tuple[float, ...]) -> np.ndarray:
    ys, xs = np.mgrid[0:64, 0:64]
    on = ((xs // 4 + ys // 4) & 1).astype(bool)
    out = np.zeros((64, 64, 4), np.float32)
    out[...] = (0, 0, 0, 1)
    out[on] = color_b
    return out


def test_made_once_kept_and_imported(vk_ctx):
    store = PersistentStore(vk_ctx)
    try:
        with Executor(vk_ctx, PIPELINE, CompileOptions(viewport=(64, 64)), store=store) as ex:
            assert ex.plan.resource("baked").lifetime == "persistent"
            ex.render_frame()
            # the frame made it: the plan is rebuilt without its writer
            assert ex.plan.resource("baked").lifetime == "imported"
            culled = {c.name: c.reason for c in ex.plan.culled}
            assert "up to date" in culled["bake"]
            ex.render(2)
            np.testing.assert_allclose(ex.readback("baked"), checker((1, 0.5, 0.25, 1)),
                                       atol=1e-3)
            ex.resize((32, 32))  # a new plan: still no bake
            assert "bake" in {c.name for c in ex.plan.culled}
            ex.render_frame()
            # a parameter of the writer is part of the content: it runs again
            ex.set_params("bake", color_b=(0.0, 1.0, 0.0, 1.0))
            assert ex.plan.resource("baked").lifetime == "persistent"
            ex.render_frame()
            assert ex.plan.resource("baked").lifetime == "imported"
            np.testing.assert_allclose(ex.readback("baked"), checker((0, 1, 0, 1)), atol=1e-3)
        # another pipeline imports it by name
        doc = parse_pipeline(IMPORT, "reader.yaml")
        with Executor(vk_ctx, doc, CompileOptions(viewport=(64, 64)), store=store) as ex:
            assert ex.plan.resource("baked").lifetime == "imported"
            ex.render(2)
            hdr = ex.readback("hdr")
        np.testing.assert_allclose(hdr, 2 * checker((0, 1, 0, 1)), atol=2e-3)
    finally:
        store.destroy()


def test_importing_what_was_never_made_is_an_error(vk_ctx):
    store = PersistentStore(vk_ctx)
    with pytest.raises(GraphError, match="no pipeline has made yet"):
        Executor(vk_ctx, parse_pipeline(IMPORT, "reader.yaml"),
                 CompileOptions(viewport=(32, 32)), store=store)
