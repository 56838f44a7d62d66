"""Compiled plans are cached by content, features, viewport and structural parameters."""

from __future__ import annotations

import textwrap

from himalaya.graph.compiler import PlanCache
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.state import CompileOptions

from .fakes import REG

TEXT = textwrap.dedent("""
    pipeline: c
    passes:
      draw: {type: raster, writes: {color: hdr, depth: depth}}
      tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
    outputs: [ldr]
""")


def test_cache_hits_and_misses():
    cache = PlanCache(REG)
    doc = parse_pipeline(TEXT)
    base = CompileOptions(viewport=(64, 64))
    a = cache.get(doc, base)
    assert cache.get(doc, CompileOptions(viewport=(64, 64))) is a
    assert (cache.hits, cache.misses) == (1, 1)
    # a non-structural parameter does not change the graph
    assert cache.get(doc, CompileOptions(viewport=(64, 64),
                                         overrides={"draw": {"strength": 2.0}})) is a
    # structural parameters, viewport, features and content do
    msaa = cache.get(doc, CompileOptions(viewport=(64, 64), overrides={"draw": {"samples": 4}}))
    assert msaa is not a and msaa.resource("hdr").samples == 4
    assert cache.get(doc, CompileOptions(viewport=(32, 64))) is not a
    assert cache.get(doc, CompileOptions(viewport=(64, 64),
                                         features=frozenset({"alpha_mask"}))) is not a
    assert cache.get(parse_pipeline(TEXT + "# edited\n"), base) is not a
    assert cache.misses == 5


def test_settings_given_as_overrides_enter_the_key():
    from himalaya.graph.compiler import PlanCache
    from himalaya.graph.schema import parse_pipeline
    from himalaya.graph.state import CompileOptions

    from .fakes import REG

    doc = parse_pipeline("""
pipeline: s
passes:
  a: {type: gen, writes: {out: x}}
  b: {type: filter, reads: {src: x}, writes: {out: y}}
  c: {type: filter, reads: {src: y}, writes: {out: w}}
  d: {type: filter, reads: {src: w}, writes: {out: z}}
outputs: [z]
""")
    cache = PlanCache(REG)
    on = cache.get(doc, CompileOptions(viewport=(8, 8)))
    off = cache.get(doc, CompileOptions(viewport=(8, 8),
                                        overrides={"settings": {"aliasing": False}}))
    assert on.memory.groups and not off.memory.groups
