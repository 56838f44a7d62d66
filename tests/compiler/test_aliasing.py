"""Transient aliasing: which images share memory, the bytes saved, and the barriers that
order the images of one piece of memory (hand-written expected lists)."""

from __future__ import annotations

from himalaya.graph.phases.aliasing import image_bytes

from .helpers import compile_yaml

CS, FS = "COMPUTE_SHADER", "FRAGMENT_SHADER"
W = "SHADER_STORAGE_WRITE"

CHAIN = """
    pipeline: alias
    passes:
      a: {type: gen, writes: {out: x}}
      b: {type: lit, reads: {shadow: x}, writes: {color: y}}
      c: {type: filter, reads: {src: y}, writes: {out: z}}
      d: {type: filter, reads: {src: z}, writes: {out: w}}
    outputs: [w]
"""


def test_images_whose_lifetimes_do_not_overlap_share_memory():
    plan = compile_yaml(CHAIN, viewport=(64, 32))
    # x lives in levels 0-1, y 1-2, z 2-3; w is an output (read after the frame)
    assert plan.memory.groups == (("x", "z"),)
    assert plan.resource("x").alias_group == plan.resource("z").alias_group == 0
    assert plan.resource("y").alias_group is None and plan.resource("w").alias_group is None
    assert plan.resource("x").levels == (0, 1) and plan.resource("z").levels == (2, 3)
    one = 64 * 32 * 8  # rgba16f
    assert plan.memory.image_bytes == 4 * one
    assert plan.memory.image_bytes_aliased == 3 * one
    data = plan.to_dict()["memory"]
    assert data == {"image_bytes": 4 * one, "image_bytes_aliased": 3 * one,
                    "alias_groups": [["x", "z"]]}
    assert plan.overwritten_later("x") == "z" and plan.overwritten_later("z") is None


def test_each_image_waits_for_the_one_before_it_in_the_memory():
    plan = compile_yaml(CHAIN)
    got = {(b.before, b.resource): (b.src_stage, b.dst_stage, b.src_access, b.dst_access,
                                    b.old_layout, b.new_layout) for b in plan.barriers}
    # z's first write waits for x's last read (b, in the fragment shader) as well as
    # for its own last read, by d, the frame before
    assert got[("c", "z")] == (f"{CS}|{FS}", CS, "NONE", W, "UNDEFINED", "GENERAL")
    # and x, first in the memory, waits for z's last use of the frame before
    assert got[("a", "x")] == (f"{CS}|{FS}", CS, "NONE", W, "UNDEFINED", "GENERAL")


def test_what_does_not_alias():
    plan = compile_yaml("""
        pipeline: keep
        passes:
          a: {type: gen, writes: {out: x}}
          t: {type: temporal, reads: {current: x, history: acc}, writes: {out: acc}}
          u: {type: update, writes: {target: acc2}}
          g: {type: gen, writes: {out: acc2}}
          f: {type: combine, reads: {a: acc, b: acc2}, writes: {out: y}}
          z: {type: filter, reads: {src: y}, writes: {out: out}}
        outputs: [out]
    """)
    # acc is temporal (its history is read); out is an output
    names = {n for g in plan.memory.groups for n in g}
    assert "acc" not in names and "out" not in names


def test_aliasing_off_by_setting():
    plan = compile_yaml(CHAIN, settings={"aliasing": False})
    assert plan.memory.groups == ()
    assert plan.memory.image_bytes == plan.memory.image_bytes_aliased
    assert all(r.alias_group is None for r in plan.resources)


def test_image_bytes_counts_mips_layers_and_samples():
    plan = compile_yaml("""
        pipeline: sizes
        resources:
          x: {size: [64, 32], mips: 3}
        passes:
          a: {type: gen, writes: {out: x}}
          s: {type: sun_shadow, writes: {shadow: sm}}
          b: {type: needs_shadow, reads: {shadow: sm}, writes: {out: y}}
          c: {type: combine, reads: {a: x, b: y}, writes: {out: z}}
        outputs: [z]
    """, features=frozenset({"directional_light"}))
    assert image_bytes(plan.resource("x")) == (64 * 32 + 32 * 16 + 16 * 8) * 8
    assert image_bytes(plan.resource("sm")) == 512 * 512 * 4 * 4  # d32f, 4 layers
