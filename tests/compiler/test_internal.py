"""Pass-internal resources: scratch a pass declares for itself, which the graph creates,
sizes and synchronizes, and which no pipeline file names."""

from __future__ import annotations

from .helpers import compile_yaml
from .test_errors import assert_error, error_of

CS = "COMPUTE_SHADER"
RW = "SHADER_STORAGE_READ|SHADER_STORAGE_WRITE"

PIPELINE = """
    pipeline: scratch
    passes:
      a: {type: gen, writes: {out: x}}
      s: {type: scratchy, reads: {src: x}, writes: {out: y}}
    outputs: [y]
"""


def test_internal_resources_are_created_and_sized_by_the_graph():
    plan = compile_yaml(PIPELINE, viewport=(64, 32))
    tmp, counts = plan.resource("s:tmp"), plan.resource("s:counts")
    assert (tmp.width, tmp.height, tmp.lifetime, tmp.format) == (32, 16, "managed", "rgba16f")
    assert (counts.type, counts.bytes, counts.lifetime) == ("buffer", 256, "fixed")
    assert tmp.writers == ("s",) and tmp.readers == ()
    slots = {s.slot: s.resource for s in plan.pass_("s").slots}
    assert slots["tmp"] == "s:tmp" and slots["counts"] == "s:counts"


def test_internal_scratch_starts_afresh_each_frame():
    plan = compile_yaml(PIPELINE)
    got = [(b.before, b.src_stage, b.dst_stage, b.src_access, b.dst_access, b.old_layout,
            b.new_layout) for b in plan.barriers if b.resource == "s:tmp"]
    # last frame's use of the scratch ends before this frame's (WAW), and its contents
    # are not kept: UNDEFINED, whatever the read-write usage would suggest
    assert got == [("s", CS, CS, "SHADER_STORAGE_WRITE", RW, "UNDEFINED", "GENERAL")]
    buf = [(b.src_access, b.dst_access) for b in plan.barriers if b.resource == "s:counts"]
    assert buf == [("SHADER_STORAGE_WRITE", RW)]


def test_a_file_cannot_wire_an_internal_slot():
    err = error_of("""
        pipeline: bad
        passes:
          a: {type: gen, writes: {out: x}}
          s: {type: scratchy, reads: {src: x}, writes: {out: y, tmp: z}}
        outputs: [y]
    """)
    assert_error(err, 5, "passes.s.writes.tmp", "internal to pass type 'scratchy'")


def test_culled_with_its_pass():
    plan = compile_yaml("""
        pipeline: unused
        passes:
          a: {type: gen, writes: {out: x}}
          s: {type: scratchy, reads: {src: x}, writes: {out: y}}
        outputs: [x]
    """)
    assert "s" in {c.name for c in plan.culled}
    assert all(not r.name.startswith("s:") for r in plan.resources)
