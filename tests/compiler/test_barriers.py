"""Hand-written expected barrier lists for small graphs.

The frame repeats, so a resource's first use in a frame synchronizes with its last use
in the previous frame; those cross-frame barriers are part of every expected list.
"""

from __future__ import annotations

from .helpers import brief, compile_yaml

CS = "COMPUTE_SHADER"
W = "SHADER_STORAGE_WRITE"
R_SAMPLED = "SHADER_SAMPLED_READ"
RO = "SHADER_READ_ONLY_OPTIMAL"


def test_read_after_write_and_cross_frame_write_after_read():
    plan = compile_yaml("""
        pipeline: raw
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: filter, reads: {src: x}, writes: {out: y}}
        outputs: [y]
    """)
    assert brief(plan) == [
        # x: last frame's sampled read by b must finish before a overwrites it (WAR)
        ("a", "x", CS, CS, "NONE", W, "UNDEFINED", "GENERAL"),
        # x: RAW with a layout change
        ("b", "x", CS, CS, W, R_SAMPLED, "GENERAL", RO),
        # y: last frame's write by b before this frame's write (WAW)
        ("b", "y", CS, CS, W, W, "UNDEFINED", "GENERAL"),
    ]


def test_read_after_read_needs_no_barrier():
    plan = compile_yaml("""
        pipeline: rar
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: filter, reads: {src: x}, writes: {out: y}}
          c: {type: filter, reads: {src: x}, writes: {out: z}}
          d: {type: combine, reads: {a: y, b: z}, writes: {out: w}}
        outputs: [w]
    """)
    # b and c read x in one level: one merged barrier, no barrier between the two reads
    x_barriers = [b for b in brief(plan) if b[1] == "x"]
    assert x_barriers == [
        ("a", "x", CS, CS, "NONE", W, "UNDEFINED", "GENERAL"),
        ("b", "x", CS, CS, W, R_SAMPLED, "GENERAL", RO),
    ]
    assert plan.pass_("b").level == plan.pass_("c").level == 1


def test_same_layout_read_after_write_keeps_layout():
    plan = compile_yaml("""
        pipeline: storage
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: load_filter, reads: {src: x}, writes: {out: y}}
        outputs: [y]
    """)
    assert ("b", "x", CS, CS, W, "SHADER_STORAGE_READ", "GENERAL", "GENERAL") in brief(plan)
    # last frame's storage read only needs an execution dependency before the next write
    assert ("a", "x", CS, CS, "NONE", W, "UNDEFINED", "GENERAL") in brief(plan)


def test_write_after_write_update_loads_contents():
    plan = compile_yaml("""
        pipeline: waw
        passes:
          a: {type: gen, writes: {out: x}}
          u: {type: update, writes: {target: x}}
          t: {type: filter, reads: {src: x}, writes: {out: y}}
        outputs: [y]
    """)
    assert [p.name for p in plan.passes] == ["a", "u", "t"]
    xs = [b for b in brief(plan) if b[1] == "x"]
    assert xs == [
        ("a", "x", CS, CS, "NONE", W, "UNDEFINED", "GENERAL"),
        # the update reads and writes: old contents kept (GENERAL, not UNDEFINED)
        ("u", "x", CS, CS, W, "SHADER_STORAGE_READ|SHADER_STORAGE_WRITE", "GENERAL", "GENERAL"),
        ("t", "x", CS, CS, W, R_SAMPLED, "GENERAL", RO),
    ]


def test_graphics_layout_changes_and_msaa_resolve():
    plan = compile_yaml("""
        pipeline: msaa
        passes:
          draw: {type: raster, params: {samples: 4},
                 writes: {color: ms, depth: depth, resolved: hdr}}
          tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
        outputs: [ldr]
    """)
    got = brief(plan)
    assert got == [
        ("draw", "depth", "EARLY_FRAGMENT_TESTS|LATE_FRAGMENT_TESTS",
         "EARLY_FRAGMENT_TESTS|LATE_FRAGMENT_TESTS", "DEPTH_STENCIL_ATTACHMENT_WRITE",
         "DEPTH_STENCIL_ATTACHMENT_READ|DEPTH_STENCIL_ATTACHMENT_WRITE", "UNDEFINED",
         "DEPTH_ATTACHMENT_OPTIMAL"),
        ("draw", "hdr", CS, "COLOR_ATTACHMENT_OUTPUT", "NONE", "COLOR_ATTACHMENT_WRITE",
         "UNDEFINED", "COLOR_ATTACHMENT_OPTIMAL"),
        # the multisampled color is read by the resolve, so it carries a read access too
        ("draw", "ms", "COLOR_ATTACHMENT_OUTPUT", "COLOR_ATTACHMENT_OUTPUT",
         "COLOR_ATTACHMENT_WRITE", "COLOR_ATTACHMENT_READ|COLOR_ATTACHMENT_WRITE", "UNDEFINED",
         "COLOR_ATTACHMENT_OPTIMAL"),
        ("tone", "hdr", "COLOR_ATTACHMENT_OUTPUT", CS, "COLOR_ATTACHMENT_WRITE", R_SAMPLED,
         "COLOR_ATTACHMENT_OPTIMAL", RO),
        ("tone", "ldr", CS, CS, W, W, "UNDEFINED", "GENERAL"),
    ]
    ms = plan.resource("ms")
    assert (ms.samples, ms.format) == (4, "rgba16f")
    assert plan.resource("hdr").samples == 1


def test_buffer_barriers_have_no_layouts():
    plan = compile_yaml("""
        pipeline: buffers
        passes:
          cull: {type: cull_buf, writes: {draws: draws}}
          draw: {type: draw_indirect, reads: {draws: draws}, writes: {color: hdr}}
          tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
        outputs: [ldr]
    """)
    draws = [b for b in brief(plan) if b[1] == "draws"]
    assert draws == [
        # WAR on last frame's indirect read; its write was flushed by the read's barrier
        ("cull", "draws", "COMPUTE_SHADER|DRAW_INDIRECT", CS, "NONE", W, None, None),
        ("draw", "draws", CS, "DRAW_INDIRECT", W, "INDIRECT_COMMAND_READ", None, None),
    ]
    assert plan.resource("draws").type == "buffer"
    assert plan.resource("draws").usage == ("INDIRECT_BUFFER", "STORAGE_BUFFER")


def test_buffer_update_after_read_is_write_after_read():
    plan = compile_yaml("""
        pipeline: buffers
        passes:
          fill: {type: cull_buf, writes: {draws: data}}
          bump: {type: buf_update, writes: {data: data}}
          read: {type: buf_reader, reads: {data: data}, writes: {out: img}}
        outputs: [img]
    """)
    data = [b for b in brief(plan) if b[1] == "data"]
    assert data == [
        ("fill", "data", CS, CS, "NONE", W, None, None),
        ("bump", "data", CS, CS, W, "SHADER_STORAGE_READ|SHADER_STORAGE_WRITE", None, None),
        ("read", "data", CS, CS, W, "SHADER_STORAGE_READ", None, None),
    ]


def test_history_reads_alternate_roles():
    plan = compile_yaml("""
        pipeline: temporal
        passes:
          src: {type: gen, writes: {out: noisy}}
          acc: {type: temporal, reads: {current: noisy, history: accum}, writes: {out: accum}}
        outputs: [accum]
    """)
    acc = [b for b in brief(plan) if b[1].startswith("accum")]
    assert acc == [
        # this frame's image was sampled as history last frame: WAR, contents discarded
        ("acc", "accum", CS, CS, "NONE", W, "UNDEFINED", "GENERAL"),
        # last frame's image was written last frame: RAW into a sampled layout
        ("acc", "accum.history", CS, CS, W, R_SAMPLED, "GENERAL", RO),
    ]
    r = plan.resource("accum")
    assert r.lifetime == "temporal"
    assert "TRANSFER_DST" in r.usage  # cleared before the first frame


def test_present_waits_for_acquire_and_ends_in_present_layout():
    plan = compile_yaml("""
        pipeline: present
        passes:
          draw: {type: raster, writes: {color: out, depth: depth}}
        outputs: [out]
    """, present=True)
    out = [b for b in plan.barriers if b.resource == "out"]
    assert [(b.before, b.src_stage, b.dst_stage, b.src_access, b.dst_access, b.old_layout,
             b.new_layout, b.level) for b in out] == [
        ("draw", "COLOR_ATTACHMENT_OUTPUT", "COLOR_ATTACHMENT_OUTPUT", "NONE",
         "COLOR_ATTACHMENT_WRITE", "UNDEFINED", "COLOR_ATTACHMENT_OPTIMAL", 0),
        (None, "COLOR_ATTACHMENT_OUTPUT", "NONE", "COLOR_ATTACHMENT_WRITE", "NONE",
         "COLOR_ATTACHMENT_OPTIMAL", "PRESENT_SRC_KHR", -1),
    ]
    assert plan.resource("out").lifetime == "imported"
    assert plan.resource("out").final_layout == "PRESENT_SRC_KHR"


def test_load_op_keeps_contents_and_adds_read():
    plan = compile_yaml("""
        pipeline: overlay
        passes:
          draw: {type: raster, writes: {color: hdr, depth: depth}}
          ui: {type: overlay, writes: {color: hdr}}
          tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
        outputs: [ldr]
    """)
    assert ("ui", "hdr", "COLOR_ATTACHMENT_OUTPUT", "COLOR_ATTACHMENT_OUTPUT",
            "COLOR_ATTACHMENT_WRITE", "COLOR_ATTACHMENT_READ|COLOR_ATTACHMENT_WRITE",
            "COLOR_ATTACHMENT_OPTIMAL", "COLOR_ATTACHMENT_OPTIMAL") in brief(plan)


def test_independent_passes_share_one_level_and_one_batch():
    plan = compile_yaml("""
        pipeline: fan_in
        passes:
          left: {type: gen, writes: {out: a}}
          right: {type: gen, writes: {out: b}}
          join: {type: combine, reads: {a: a, b: b}, writes: {out: c}}
        outputs: [c]
    """)
    assert plan.levels == (("left", "right"), ("join",))
    assert {b.before for b in plan.barriers if b.level == 0} == {"left", "right"}
    assert {b.resource for b in plan.barriers if b.level == 1} == {"a", "b", "c"}


def test_a_second_reader_in_another_stage_chains_after_the_first_barrier():
    """A storage image written in compute, read in place (GENERAL, no transition) by a
    ray-tracing pass and then by a compute pass: the first barrier makes the write
    available and visible to ray tracing; the second, which only adds visibility for
    compute, must wait for the ray-tracing stage, or it does not chain after the first
    (sync validation reports the compute read as a hazard). Found by the lightmap bake."""
    from himalaya.graph.slots import ImageSpec, storage_read, storage_write

    from .fakes import REG, fake

    if "rt_load" not in REG.names():
        fake("rt_load", kind="ray_tracing")(
            lambda p, s: [storage_read("src"), storage_write("out", ImageSpec("rgba16f"))])
        fake("load_after")(
            lambda p, s: [storage_read("src"), storage_read("dep"),
                          storage_write("out", ImageSpec("rgba16f"))])
    plan = compile_yaml("""
        pipeline: chain
        passes:
          make: {type: gen, writes: {out: x}}
          trace: {type: rt_load, reads: {src: x}, writes: {out: y}}
          after: {type: load_after, reads: {src: x, dep: y}, writes: {out: z}}
        outputs: [z]
    """)
    x = [(b.before, b.src_stage, b.dst_stage, b.src_access, b.dst_access)
         for b in plan.barriers if b.resource == "x" and b.level > 0]
    assert x == [
        ("trace", "COMPUTE_SHADER", "RAY_TRACING_SHADER_KHR", "SHADER_STORAGE_WRITE",
         "SHADER_STORAGE_READ"),
        ("after", "COMPUTE_SHADER|RAY_TRACING_SHADER_KHR", "COMPUTE_SHADER", "NONE",
         "SHADER_STORAGE_READ"),
    ]
