"""The plan cache's eviction and the key of a pass whose name has an underscore, which
mutation testing (tools/mutate_python.sh) found unchecked: least recently used plans go
first once ``capacity`` is reached, and only copies of repeated passes are looked up by
their template's name."""

from __future__ import annotations

import textwrap

from himalaya.graph.compiler import PlanCache
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.state import CompileOptions

from .fakes import REG

DOC = parse_pipeline(textwrap.dedent("""
    pipeline: c
    passes:
      my_draw: {type: raster, writes: {color: hdr, depth: depth}}
      tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
    outputs: [ldr]
"""))


def _options(width: int) -> CompileOptions:
    return CompileOptions(viewport=(width, 16))


def test_the_least_recently_used_plan_goes_first():
    cache = PlanCache(REG, capacity=2)
    for width in (16, 32, 64):  # 16 is evicted by 64
        cache.get(DOC, _options(width))
    cache.get(DOC, _options(32))
    assert (cache.hits, cache.misses) == (1, 3)
    cache.get(DOC, _options(16))
    assert (cache.hits, cache.misses) == (1, 4)


def test_a_capacity_of_one_keeps_only_the_last_plan():
    cache = PlanCache(REG, capacity=1)
    cache.get(DOC, _options(16))
    cache.get(DOC, _options(32))
    cache.get(DOC, _options(16))
    assert (cache.hits, cache.misses) == (0, 3)


def test_a_pass_named_with_an_underscore_keeps_its_structural_overrides():
    cache = PlanCache(REG)
    base = cache.key(DOC, _options(16))
    msaa = CompileOptions(viewport=(16, 16), overrides={"my_draw": {"samples": 4}})
    assert cache.key(DOC, msaa) != base


def test_compile_plan_uses_the_registry_it_is_given():
    from himalaya.graph.compiler import compile_plan

    # "raster" and "tonemap" here are the test fakes, not the shipped passes
    plan = compile_plan(DOC, _options(16), REG)
    assert [p.type for p in plan.passes] == ["raster", "tonemap"]
    assert plan.pass_("my_draw").kind == "graphics"
