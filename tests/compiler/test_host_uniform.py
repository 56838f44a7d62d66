"""Buffers a pass writes on the host every frame (``host_uniform``): one copy per frame in
flight, no barriers, and no order among the passes, since the host writes before the
frame is submitted."""

from __future__ import annotations

from .helpers import compile_yaml
from .test_errors import assert_error, error_of

PIPELINE = """
    pipeline: host
    passes:
      early: {type: uniform_reader, reads: {block: fit}, writes: {out: a}}
      fit: {type: host_gen, writes: {block: fit, out: b}}
      both: {type: combine, reads: {a: a, b: b}, writes: {out: c}}
    outputs: [c]
"""


def test_a_host_written_block_is_per_frame_and_needs_no_barrier():
    plan = compile_yaml(PIPELINE)
    r = plan.resource("fit")
    assert (r.type, r.lifetime, r.bytes) == ("buffer", "per_frame", 64)
    assert "UNIFORM_BUFFER" in r.usage
    assert r.writers == ("fit",) and r.readers == ("early",)
    assert [b for b in plan.barriers if b.resource == "fit"] == []


def test_a_reader_above_the_writer_is_not_ordered_after_it():
    plan = compile_yaml(PIPELINE)
    # the host's write precedes the frame: both producers share the first level
    assert set(plan.levels[0]) == {"early", "fit"}
    slots = {s.slot: s for s in plan.pass_("fit").slots}
    assert slots["block"].descriptor == "uniform_buffer"  # its own shaders read it


def test_culled_writer_leaves_an_optional_reader_unwired():
    plan = compile_yaml("""
        pipeline: host
        passes:
          fit: {type: host_gen, when: "False", writes: {block: fit, out: b}}
          use: {type: uniform_reader_opt, reads: {block: fit}, writes: {out: c}}
        outputs: [c]
    """)
    assert "fit" not in {p.name for p in plan.passes}
    assert next(s for s in plan.pass_("use").slots if s.slot == "block").resource is None


def test_only_its_host_writer_writes_it():
    err = error_of("""
        pipeline: bad
        passes:
          fit: {type: host_gen, writes: {block: fit, out: b}}
          over: {type: cull_buf, writes: {draws: fit}}
        outputs: [b]
    """)
    assert_error(err, 5, "passes.over.writes.draws",
                 "'fit' is written on the host by pass 'fit' (slot 'block'); pass 'over' "
                 "may only read it")


def test_it_has_no_history():
    err = error_of("""
        pipeline: bad
        passes:
          fit: {type: host_gen, writes: {block: fit, out: b}}
          use: {type: uniform_reader, reads: {block: fit.history}, writes: {out: c}}
        outputs: [c]
    """)
    assert_error(err, 5, "passes.use.reads.block", "written on the host every frame")


def test_it_is_read_as_a_buffer():
    err = error_of("""
        pipeline: bad
        passes:
          fit: {type: host_gen, writes: {block: fit, out: b}}
          use: {type: draw_indirect, reads: {draws: fit}, writes: {color: c}}
        outputs: [b, c]
    """)
    assert_error(err, 5, "passes.use.reads.draws", "cannot read 'fit', a uniform block "
                 "written on the host")


def test_it_is_not_an_output():
    err = error_of("""
        pipeline: bad
        passes:
          fit: {type: host_gen, writes: {block: fit, out: b}}
        outputs: [b, fit]
    """)
    assert_error(err, 5, "outputs[1]", "'fit' is written on the host")
