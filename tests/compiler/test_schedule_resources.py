"""Concurrency levels, async compute queues, and resource kinds."""

from __future__ import annotations

from .helpers import compile_yaml

GRAPHICS_AND_COMPUTE = """
    pipeline: mixed
    passes:
      draw: {type: raster, writes: {color: hdr, depth: depth}}
      noise: {type: gen, writes: {out: ao}}
      join: {type: combine, reads: {a: hdr, b: ao}, writes: {out: out}}
    outputs: [out]
"""


def test_levels_are_topological_generations():
    plan = compile_yaml("""
        pipeline: l
        passes:
          a: {type: gen, writes: {out: a}}
          b: {type: filter, reads: {src: a}, writes: {out: b}}
          c: {type: gen, writes: {out: c}}
          d: {type: combine, reads: {a: b, b: c}, writes: {out: d}}
        outputs: [d]
    """)
    assert plan.levels == (("a", "c"), ("b",), ("d",))
    assert [p.order for p in plan.passes] == [0, 1, 2, 3]


def test_readers_needing_different_layouts_are_ordered():
    plan = compile_yaml("""
        pipeline: l
        passes:
          a: {type: gen, writes: {out: x}}
          s: {type: filter, reads: {src: x}, writes: {out: y}}
          t: {type: load_filter, reads: {src: x}, writes: {out: z}}
          j: {type: combine, reads: {a: y, b: z}, writes: {out: w}}
        outputs: [w]
    """)
    assert plan.levels == (("a",), ("s",), ("t",), ("j",))


def test_no_async_queue_means_everything_on_graphics():
    plan = compile_yaml(GRAPHICS_AND_COMPUTE)
    assert {p.queue for p in plan.passes} == {"graphics"}
    assert len(plan.segments) == 1 and plan.segments[0].waits == ()


def test_async_compute_overlaps_graphics_with_semaphores_and_transfers():
    plan = compile_yaml(GRAPHICS_AND_COMPUTE, async_compute=True)
    assert plan.pass_("noise").queue == "async_compute"
    assert plan.pass_("draw").queue == "graphics"
    # join is compute but alone in its level: nothing to overlap with, stays on graphics
    assert plan.pass_("join").queue == "graphics"
    segs = [(s.queue, s.levels, s.passes, [(w.queue, w.segment) for w in s.waits])
            for s in plan.segments]
    assert segs == [
        ("graphics", (0,), ("draw",), []),
        ("async_compute", (0,), ("noise",), []),
        ("graphics", (1,), ("join",), [("async_compute", 1)]),
    ]
    ao = [b for b in plan.barriers if b.resource == "ao" and b.kind != "barrier"]
    assert [(b.kind, b.queue, b.level, b.src_queue, b.dst_queue, b.old_layout, b.new_layout,
             b.src_stage, b.dst_stage, b.src_access, b.dst_access) for b in ao] == [
        ("release", "async_compute", 0, "async_compute", "graphics", "GENERAL",
         "SHADER_READ_ONLY_OPTIMAL", "COMPUTE_SHADER", "NONE", "SHADER_STORAGE_WRITE", "NONE"),
        ("acquire", "graphics", 1, "async_compute", "graphics", "GENERAL",
         "SHADER_READ_ONLY_OPTIMAL", "NONE", "COMPUTE_SHADER", "NONE", "SHADER_SAMPLED_READ"),
    ]
    # next frame: ao's contents are discarded, so it moves back without a transfer
    first = [b for b in plan.barriers if b.resource == "ao" and b.kind == "barrier"]
    assert [(b.queue, b.before, b.old_layout, b.new_layout, b.src_stage) for b in first] == [
        ("async_compute", "noise", "UNDEFINED", "GENERAL", "NONE"),
    ]


def test_async_can_be_refused_per_pass_and_by_setting():
    text = GRAPHICS_AND_COMPUTE.replace(
        "noise: {type: gen,", "noise: {type: gen, queue: graphics,")
    assert compile_yaml(text, async_compute=True).pass_("noise").queue == "graphics"
    plan = compile_yaml(GRAPHICS_AND_COMPUTE, async_compute=True,
                        settings={"async_compute": False})
    assert plan.pass_("noise").queue == "graphics"


def test_resource_kinds():
    plan = compile_yaml("""
        pipeline: kinds
        resources:
          half: {size: half}
        passes:
          fixed: {type: gen8, writes: {out: fixed}}
          full: {type: gen, writes: {out: full}}
          half: {type: gen, writes: {out: half}}
          acc: {type: temporal, reads: {current: full, history: accum}, writes: {out: accum}}
          j: {type: combine, reads: {a: half, b: accum}, writes: {out: out}}
          k: {type: load_filter, reads: {src: fixed}, writes: {out: out2}}
        outputs: [out, out2]
    """, viewport=(64, 32))
    kinds = {r.name: (r.kind, r.width, r.height) for r in plan.resources}
    assert kinds == {
        "fixed": ("transient", 64, 64),
        "full": ("managed", 64, 32),
        "half": ("managed", 32, 16),
        "accum": ("temporal", 64, 32),
        "out": ("managed", 64, 32),
        "out2": ("managed", 64, 32),
    }
    assert plan.resource("out").usage == ("STORAGE", "TRANSFER_SRC")
    assert plan.resource("full").usage == ("SAMPLED", "STORAGE", "TRANSFER_SRC")
    assert plan.resource("out").final_layout == "GENERAL"


def test_viewport_change_resizes_managed_only():
    text = """
        pipeline: r
        passes:
          fixed: {type: gen8, writes: {out: fixed}}
          full: {type: load_filter, reads: {src: fixed}, writes: {out: full}}
        outputs: [full]
    """
    small, big = compile_yaml(text, viewport=(32, 32)), compile_yaml(text, viewport=(128, 64))
    assert small.resource("fixed").width == big.resource("fixed").width == 64
    assert (big.resource("full").width, big.resource("full").height) == (128, 64)
