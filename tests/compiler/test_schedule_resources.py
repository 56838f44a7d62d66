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


def test_no_two_readers_in_different_layouts_share_a_level():
    # s and u sample x, t loads it as storage: t must not run beside s or u
    plan = compile_yaml("""
        pipeline: l
        passes:
          a: {type: gen, writes: {out: x}}
          s: {type: filter, reads: {src: x}, writes: {out: y}}
          u: {type: filter, reads: {src: x}, writes: {out: v}}
          t: {type: load_filter, reads: {src: x}, writes: {out: z}}
          j: {type: combine, reads: {a: y, b: z}, writes: {out: w}}
          k: {type: combine, reads: {a: w, b: v}, writes: {out: o}}
        outputs: [o]
    """)
    level = {p.name: p.level for p in plan.passes}
    assert level["t"] not in (level["s"], level["u"])


def test_readers_of_a_history_in_different_layouts_are_ordered():
    plan = compile_yaml("""
        pipeline: h
        passes:
          acc: {type: temporal, reads: {current: x, history: acc.history}, writes: {out: acc}}
          x: {type: gen, writes: {out: x}}
          view: {type: history_sample, reads: {src: acc.history}, writes: {out: v}}
          load: {type: history_load, reads: {src: acc.history}, writes: {out: l}}
          j: {type: combine, reads: {a: v, b: l}, writes: {out: o}}
        outputs: [o, acc]
    """)
    level = {p.name: p.level for p in plan.passes}
    assert level["view"] != level["load"]


def test_layout_order_follows_the_data_where_it_relates_the_readers():
    # 'late' is first in the file but reads what 'early' makes from the same history:
    # ordering them by file order would be a false cycle
    plan = compile_yaml("""
        pipeline: h
        passes:
          late: {type: combine, reads: {a: e, b: acc.history}, writes: {out: o}}
          early: {type: history_load, reads: {src: acc.history}, writes: {out: e}}
          acc: {type: temporal, reads: {current: o, history: acc.history}, writes: {out: acc}}
        outputs: [acc]
    """)
    level = {p.name: p.level for p in plan.passes}
    assert level["early"] < level["late"] < level["acc"]


def test_a_pass_recorded_every_frame_runs_last_in_a_segment_of_its_own():
    plan = compile_yaml("""
        pipeline: ui
        passes:
          a: {type: gen, writes: {out: x}}
          ui: {type: ui, reads: {background: x}, writes: {target: screen}}
          b: {type: filter, reads: {src: x}, writes: {out: y}}
          c: {type: filter, reads: {src: y}, writes: {out: z}}
        outputs: [screen, z]
    """)
    assert plan.levels[-1] == ("ui",)
    dynamic = [s for s in plan.segments if s.dynamic]
    assert [s.passes for s in dynamic] == [("ui",)]
    assert all(not s.dynamic for s in plan.segments if "ui" not in s.passes)


def test_each_resource_knows_the_queue_of_its_last_use():
    """What owns an exclusive resource between frames (read_later copies on graphics)."""
    plan = compile_yaml(GRAPHICS_AND_COMPUTE.replace("outputs: [out]", "outputs: [out, ao]"),
                        async_compute=True)
    assert plan.pass_("noise").queue == "async_compute"
    final = {r.name: (r.final_queue, r.sharing) for r in plan.resources}
    assert final["hdr"] == ("graphics", "exclusive")
    assert final["ao"] == ("graphics", "exclusive")  # join, on graphics, reads it last
    plan = compile_yaml("""
        pipeline: mixed
        passes:
          draw: {type: raster, writes: {color: hdr, depth: depth}}
          noise: {type: gen, writes: {out: ao}}
        outputs: [hdr, ao]
    """, async_compute=True)
    assert plan.pass_("noise").queue == "async_compute"
    assert plan.resource("ao").final_queue == "async_compute"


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
    ao = [b for b in plan.barriers if b.resource == "ao" and b.ownership != "none"]
    assert [(b.ownership, b.queue, b.level, b.src_queue, b.dst_queue, b.old_layout, b.new_layout,
             b.src_stage, b.dst_stage, b.src_access, b.dst_access) for b in ao] == [
        ("release", "async_compute", 0, "async_compute", "graphics", "GENERAL",
         "SHADER_READ_ONLY_OPTIMAL", "COMPUTE_SHADER", "NONE", "SHADER_STORAGE_WRITE", "NONE"),
        ("acquire", "graphics", 1, "async_compute", "graphics", "GENERAL",
         "SHADER_READ_ONLY_OPTIMAL", "NONE", "COMPUTE_SHADER", "NONE", "SHADER_SAMPLED_READ"),
    ]
    # next frame: ao's contents are discarded, so it moves back without a transfer
    first = [b for b in plan.barriers if b.resource == "ao" and b.ownership == "none"]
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
    kinds = {r.name: (r.lifetime, r.width, r.height) for r in plan.resources}
    assert kinds == {
        "fixed": ("fixed", 64, 64),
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
