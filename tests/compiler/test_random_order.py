"""RPS-style random order: passes of one level run in a seeded random order, and nothing
but that order changes in the plan."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from himalaya.graph.compiler import PlanCache, compile_plan
from himalaya.graph.schema import load_pipeline
from himalaya.graph.state import CompileOptions

RASTER = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
FULL = frozenset({"directional_light", "punctual_lights", "alpha_mask", "transparent",
                  "environment"})
OPTIONS = CompileOptions(viewport=(128, 72), features=FULL, settings={"scene_draws": 10})


def _barriers(plan) -> set:
    return {replace(b, before=None) for b in plan.barriers}


def test_a_seed_reorders_levels_and_changes_nothing_else() -> None:
    base = compile_plan(RASTER, OPTIONS)
    reordered = 0
    for seed in range(8):
        plan = compile_plan(RASTER, replace(OPTIONS, random_order_seed=seed))
        assert [set(level) for level in plan.levels] == [set(level) for level in base.levels]
        assert plan.resources == base.resources
        assert _barriers(plan) == _barriers(base)
        # a barrier is still recorded before its level, named after a pass that uses it
        for b in plan.barriers:
            assert b.before is None or b.before in plan.levels[b.level]
        reordered += plan.levels != base.levels
        assert [p.name for p in plan.passes] == [n for level in plan.levels for n in level]
    assert reordered > 0, "no seed changed the order of raster.yaml's levels"


def test_the_same_seed_gives_the_same_order() -> None:
    a = compile_plan(RASTER, replace(OPTIONS, random_order_seed=5))
    b = compile_plan(RASTER, replace(OPTIONS, random_order_seed=5))
    assert a.levels == b.levels


def test_the_seed_is_part_of_the_plan_cache_key() -> None:
    cache = PlanCache()
    doc = load_pipeline(RASTER)
    keys = {cache.key(doc, replace(OPTIONS, random_order_seed=s)) for s in (None, 0, 1)}
    assert len(keys) == 3
