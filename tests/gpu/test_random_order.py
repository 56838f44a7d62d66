"""Every shipped pipeline renders the same frame whatever order the passes of one level
run in (RPS's random-order check), with synchronization validation silent; and a
dependency left out of the graph on purpose is caught that way."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.slots import ImageSpec, Slot, storage_read, storage_write
from himalaya.graph.state import CompileOptions

pytestmark = pytest.mark.gpu
PIPELINES = Path(__file__).resolve().parents[2] / "pipelines"
SEEDS = (1, 2, 3)
EXAMPLES = tuple(sorted(p.stem for p in (PIPELINES / "examples").glob("*.yaml")))


def _render_scene(ctx: Any, pipeline: str, seed: int | None) -> np.ndarray:
    from himalaya.app.renderer import Renderer

    with Renderer(None, PIPELINES / pipeline, ctx=ctx, size=(64, 48), env="sky", env_size=16,
                  random_order_seed=seed) as r:
        r.executor.render(2)
        return r.executor.readback(r.hdr_resource())


def _render_example(ctx: Any, name: str, seed: int | None, **options: Any) -> np.ndarray:
    from himalaya.graph.executor import Executor

    with Executor(ctx, PIPELINES / "examples" / f"{name}.yaml",
                  CompileOptions(viewport=(64, 48), random_order_seed=seed, **options)) as ex:
        ex.render(3)
        return ex.readback()


@pytest.mark.parametrize("pipeline", ["raster.yaml", "reference_pt.yaml"])
def test_shipped_pipelines_do_not_depend_on_the_order_within_a_level(
        vk_ctx: Any, pipeline: str) -> None:
    if pipeline == "reference_pt.yaml" and not vk_ctx.caps.ray_tracing:
        pytest.skip("no ray tracing")
    base = _render_scene(vk_ctx, pipeline, None)
    for seed in SEEDS:
        np.testing.assert_array_equal(_render_scene(vk_ctx, pipeline, seed), base,
                                      err_msg=f"seed {seed}")


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_do_not_depend_on_the_order_within_a_level(vk_ctx: Any, name: str) -> None:
    base = _render_example(vk_ctx, name, None)
    for seed in SEEDS:
        np.testing.assert_array_equal(_render_example(vk_ctx, name, seed), base,
                                      err_msg=f"seed {seed}")


@register_pass("test_storage_copy")
class StorageCopy(Pass):
    """Test-only: reads its input as a storage image, in the layout its producer wrote."""

    kind = "compute"

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [storage_read("src"), storage_write("out", ImageSpec("rgba16f"))]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("tests/storage_copy.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("out")


COPY_PIPELINE = """
pipeline: copy
passes:
  source:
    type: pattern
    params: {kind: checker, cell: 4, color_a: [0, 0, 0, 1], color_b: [1, 0.5, 0, 1]}
    writes: {out: pattern}
  copy: {type: test_storage_copy, reads: {src: pattern}, writes: {out: copied}}
  tonemap:
    type: tonemap
    params: {operator: clamp, metered: false}
    reads: {color: copied}
    writes: {ldr: ldr}
outputs: [ldr]
"""


def test_a_planted_missing_dependency_is_caught(vk_ctx: Any,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """Without its edge source -> copy, the copy joins the source's level, where no barrier
    separates its read from the source's write: synchronization validation must say so
    in every order the level can run in. (A missing edge between uses in different
    layouts is caught sooner: the barrier phase refuses two layouts of one image in one
    level; and a missing edge before an indirect draw is not planted here, since garbage
    draw commands can run for ever on a CPU device.)"""
    from himalaya.graph.executor import Executor
    from himalaya.graph.phases import schedule

    doc = parse_pipeline(COPY_PIPELINE, "copy.yaml")

    def render(seed: int | None) -> np.ndarray:
        with Executor(vk_ctx, doc, CompileOptions(viewport=(32, 32),
                                                  random_order_seed=seed)) as ex:
            ex.render(2)
            return ex.readback()

    base = render(None)
    assert base[..., :3].std() > 10  # the checker made it through the copy
    build_dag = schedule.build_dag

    def without_copy_edge(state):
        dag = build_dag(state)
        dag.remove_edge("source", "copy")
        return dag

    monkeypatch.setattr(schedule, "build_dag", without_copy_edge)
    orders = set()
    for seed in (None, 0, 1, 2, 3, 4):
        vk_ctx.validation.clear()
        with Executor(vk_ctx, doc, CompileOptions(viewport=(32, 32),
                                                  random_order_seed=seed)) as ex:
            orders.add(ex.plan.levels[0])
            ex.render(2)
        hazards = [m for m in vk_ctx.validation.messages if "SYNC-HAZARD" in m]
        vk_ctx.validation.clear()  # the hazards are the point
        assert hazards, f"seed {seed}: the missing dependency went unnoticed"
    assert len(orders) == 2, orders  # both orders of the merged level were tried
