"""Subresources and relative sizes: hand-written expected barriers per mip, the ordering
of passes that share one image through different mips, and the errors a file can make."""

from __future__ import annotations

import pytest

from himalaya.graph.subresources import Selection, Subrange, atoms, merge, parse_wiring, resolve

from .helpers import compile_yaml
from .test_errors import assert_error, error_of

CS = "COMPUTE_SHADER"
W = "SHADER_STORAGE_WRITE"
RW = "SHADER_STORAGE_READ|SHADER_STORAGE_WRITE"
R_SAMPLED = "SHADER_SAMPLED_READ"
RO = "SHADER_READ_ONLY_OPTIMAL"


def ranged(plan, resource: str) -> list[tuple]:
    """(before, mips, layers, src access, dst access, old, new) of one resource's barriers."""
    return [(b.before, b.mips, b.layers, b.src_access, b.dst_access, b.old_layout, b.new_layout)
            for b in plan.barriers if b.resource == resource]


# ---- the pieces on their own


def test_parse_wiring():
    assert parse_wiring("chain") == ("chain", Selection())
    assert parse_wiring("chain@mip2") == ("chain", Selection((2, 1), None))
    assert parse_wiring("chain@mips1-3") == ("chain", Selection((1, 3), None))
    assert parse_wiring("chain@mips2-") == ("chain", Selection((2, None), None))
    assert parse_wiring("probe@mip1,face4") == ("probe", Selection((1, 1), (4, 1)))
    assert parse_wiring("a.history@layers0-5") == ("a.history", Selection(None, (0, 6)))
    for bad in ("c@mip", "c@mips3-1", "c@mip1-2", "c@mip1,mip2", "c@level2"):
        with pytest.raises(ValueError):
            parse_wiring(bad)


def test_selection_within_and_resolve():
    # a slot's own range counts from the start of what the file wired
    assert Selection((2, None)).within(Selection((1, 2))) == Selection((3, 2), None)
    assert Selection((2, 4)).within(Selection((1, None))) == Selection((3, 3), None)
    assert resolve(Selection((2, None)), 6, 1) == Subrange(2, 4, 0, 1)
    with pytest.raises(ValueError, match="outside the image's 6 mips"):
        resolve(Selection((5, 2)), 6, 1)


def test_atoms_and_merge():
    whole = Subrange(0, 4, 0, 6)
    pieces = atoms(whole, [Subrange(1, 1, 0, 6), Subrange(0, 4, 2, 1)])
    assert len(pieces) == 3 * 3 and sum(p.mips * p.layers for p in pieces) == 24
    assert all(not a.overlaps(b) for i, a in enumerate(pieces) for b in pieces[i + 1:])
    assert merge(pieces) == [whole]
    assert merge([Subrange(0, 1, 0, 1), Subrange(2, 1, 0, 1)]) == [
        Subrange(0, 1, 0, 1), Subrange(2, 1, 0, 1)]


# ---- barriers and order


CHAIN = """
    pipeline: chain
    resources:
      c: {mips: 3}
    passes:
      a: {type: gen, writes: {out: c@mip0}}
      d1: {type: filter, reads: {src: c@mip0}, writes: {out: c@mip1}}
      d2: {type: filter, reads: {src: c@mip1}, writes: {out: c@mip2}}
      u1: {type: upmix, reads: {src: c@mip2}, writes: {dst: c@mip1}}
      t: {type: filter, reads: {src: c@mip1}, writes: {out: y}}
    outputs: [y]
"""


def test_mip_chain_barriers_per_mip():
    plan = compile_yaml(CHAIN)
    assert [p.name for p in plan.passes] == ["a", "d1", "d2", "u1", "t"]
    assert [p.level for p in plan.passes] == [0, 1, 2, 3, 4]
    assert ranged(plan, "c") == [
        # mip 0: written by a (after last frame's read by d1), read by d1
        ("a", (0, 1), None, "NONE", W, "UNDEFINED", "GENERAL"),
        ("d1", (0, 1), None, W, R_SAMPLED, "GENERAL", RO),
        ("d1", (1, 1), None, "NONE", W, "UNDEFINED", "GENERAL"),
        ("d2", (1, 1), None, W, R_SAMPLED, "GENERAL", RO),
        ("d2", (2, 1), None, "NONE", W, "UNDEFINED", "GENERAL"),
        # u1 updates mip 1 in place after d2 read it: a layout change, no flush pending
        ("u1", (1, 1), None, "NONE", RW, RO, "GENERAL"),
        ("u1", (2, 1), None, W, R_SAMPLED, "GENERAL", RO),
        ("t", (1, 1), None, W, R_SAMPLED, "GENERAL", RO),
    ]
    data = plan.to_dict()
    assert {tuple(b["mips"]) for b in data["barriers"] if b["resource"] == "c"} == {
        (0, 1), (1, 1), (2, 1)}
    slots = {s["slot"]: s for s in data["passes"][1]["slots"]}
    assert slots["src"]["mips"] == (0, 1) and slots["out"]["mips"] == (1, 1)


def test_reader_between_creator_and_update_reads_before_the_update():
    plan = compile_yaml(CHAIN)
    d2, u1 = plan.pass_("d2"), plan.pass_("u1")
    # d2 reads mip 1 as d1 left it, before u1 adds into it
    assert d2.level < u1.level


def test_neighbouring_pieces_merge_into_one_barrier():
    plan = compile_yaml("""
        pipeline: merge
        resources:
          c: {mips: 2}
        passes:
          a: {type: gen, writes: {out: c@mip0}}
          b: {type: gen, writes: {out: c@mip1}}
          t: {type: filter, reads: {src: c}, writes: {out: y}}
        outputs: [y]
    """)
    assert plan.pass_("a").level == plan.pass_("b").level == 0
    assert ranged(plan, "c") == [
        ("a", (0, 1), None, "NONE", W, "UNDEFINED", "GENERAL"),
        ("b", (1, 1), None, "NONE", W, "UNDEFINED", "GENERAL"),
        # both mips change the same way before t: one barrier over the whole image
        ("t", None, None, W, R_SAMPLED, "GENERAL", RO),
    ]
    assert plan.resource("c").pieces[0].final_layout == RO


def test_layers_of_an_array():
    plan = compile_yaml("""
        pipeline: faces
        resources:
          cube: {size: [16, 16], layers: 6, cube: true}
        passes:
          a: {type: gen, writes: {out: cube@face0}}
          b: {type: gen, writes: {out: cube@layers1-5}}
          t: {type: filter, reads: {src: cube@face3}, writes: {out: y}}
        outputs: [y]
    """)
    got = ranged(plan, "cube")
    assert ("t", None, (3, 1), W, R_SAMPLED, "GENERAL", RO) in got
    # b's layers: those t read last frame wait for that read (WAR), the others only for
    # b's own write (WAW), so they stay apart
    assert [g for g in got if g[0] == "b"] == [
        ("b", None, (1, 2), W, W, "UNDEFINED", "GENERAL"),
        ("b", None, (3, 1), "NONE", W, "UNDEFINED", "GENERAL"),
        ("b", None, (4, 2), W, W, "UNDEFINED", "GENERAL"),
    ]
    assert plan.resource("cube").cube


def test_one_pass_reads_one_mip_and_writes_another():
    plan = compile_yaml("""
        pipeline: inplace
        resources:
          c: {mips: 2}
        passes:
          a: {type: gen, writes: {out: c@mip0}}
          b: {type: filter, reads: {src: c@mip0}, writes: {out: c@mip1}}
          t: {type: filter, reads: {src: c@mip1}, writes: {out: y}}
        outputs: [y]
    """)
    assert [p.level for p in plan.passes] == [0, 1, 2]


# ---- relative sizes


def test_size_relative_to_another_image_and_full_mips():
    plan = compile_yaml("""
        pipeline: sizes
        resources:
          half: {size: {of: x, scale: 0.5}, mips: full}
          quarter: {size: {of: half, scale: 0.5}}
          fixed: {size: [40, 10]}
          tiny: {size: {of: fixed, scale: 0.25}}
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: filter, reads: {src: x}, writes: {out: half@mip0}}
          c: {type: filter, reads: {src: half@mip0}, writes: {out: quarter}}
          f: {type: filter, reads: {src: quarter}, writes: {out: fixed}}
          g: {type: filter, reads: {src: fixed}, writes: {out: tiny}}
        outputs: [tiny]
    """, viewport=(100, 60))
    half, quarter = plan.resource("half"), plan.resource("quarter")
    assert (half.width, half.height, half.mips) == (50, 30, 6)
    assert (quarter.width, quarter.height) == (25, 15)
    assert half.size == "x*0.5" and half.lifetime == quarter.lifetime == "managed"
    tiny = plan.resource("tiny")
    assert (tiny.width, tiny.height, tiny.lifetime) == (10, 2, "fixed")


# ---- errors


def test_mip_outside_the_image():
    err = error_of("""
        pipeline: bad
        resources:
          c: {mips: 2}
        passes:
          a: {type: gen, writes: {out: c}}
          b: {type: filter, reads: {src: c@mip2}, writes: {out: y}}
        outputs: [y]
    """)
    assert_error(err, 7, "passes.b.reads.src", "mip 2 is outside the image's 2 mips")


def test_malformed_range():
    err = error_of("""
        pipeline: bad
        passes:
          a: {type: gen, writes: {out: c}}
          b: {type: filter, reads: {src: c@level1}, writes: {out: y}}
        outputs: [y]
    """)
    assert_error(err, 5, "passes.b.reads.src", "'level1' is not a subresource")


def test_overlapping_creators_clash_disjoint_ones_do_not():
    err = error_of("""
        pipeline: bad
        resources:
          c: {mips: 3}
        passes:
          a: {type: gen, writes: {out: c@mips0-1}}
          b: {type: gen, writes: {out: c@mip1}}
          t: {type: filter, reads: {src: c}, writes: {out: y}}
        outputs: [y]
    """)
    assert_error(err, 7, "passes.b.writes.out", "written from scratch by both 'a' and 'b'")


def test_one_pass_reading_and_writing_the_same_mip():
    err = error_of("""
        pipeline: bad
        resources:
          c: {mips: 2}
        passes:
          a: {type: gen, writes: {out: c}}
          b: {type: filter, reads: {src: c@mip1}, writes: {out: c@mips0-1}}
        outputs: [c]
    """)
    assert_error(err, 7, "passes.b.writes.out", "both reads and writes 'c'")


def test_range_of_a_buffer():
    err = error_of("""
        pipeline: bad
        passes:
          a: {type: cull_buf, writes: {draws: d}}
          b: {type: draw_indirect, reads: {draws: d@mip0}, writes: {color: y}}
        outputs: [y]
    """)
    assert_error(err, 5, "passes.b.reads.draws", "is a buffer")


def test_relative_size_errors():
    err = error_of("""
        pipeline: bad
        resources:
          x: {size: {of: y, scale: 0.5}}
          y: {size: {of: x}}
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: filter, reads: {src: x}, writes: {out: y}}
        outputs: [y]
    """)
    assert "image sizes refer to each other" in str(err)
    err = error_of("""
        pipeline: bad
        resources:
          x: {size: {of: nothing}}
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 4, "resources.x.size", "'nothing', which is not a resource")


def test_cube_needs_square_faces_and_six_layers():
    err = error_of("""
        pipeline: bad
        resources:
          c: {size: [16, 8], layers: 6, cube: true}
        passes:
          a: {type: gen, writes: {out: c}}
        outputs: [c]
    """)
    assert_error(err, 4, "resources.c.size", "needs square faces")


def test_too_many_mips():
    err = error_of("""
        pipeline: bad
        resources:
          c: {size: [8, 8], mips: 5}
        passes:
          a: {type: gen, writes: {out: c}}
        outputs: [c]
    """)
    assert_error(err, 4, "resources.c.size", "asks for 5 mips but is 8x8, which has 4")
