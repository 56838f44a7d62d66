"""Async compute: which resources two queue families share, and which change hands.

A resource that passes on both queues use within one level cannot be handed over
(the two uses overlap), so it is created with concurrent sharing and its barriers never
transfer ownership. A resource that one queue makes and the other uses later stays
exclusive and moves with a release/acquire pair. lavapipe has a single queue family, so
these rules are only exercised on a GPU machine at run time; here they are checked in
the plan.
"""

from __future__ import annotations

from .helpers import compile_yaml

SHARED_IN_ONE_LEVEL = """
    pipeline: shared
    passes:
      make: {type: gen, writes: {out: x}}
      lit: {type: lit, reads: {shadow: x}, writes: {color: hdr}}
      blur: {type: filter, reads: {src: x}, writes: {out: blurred}}
      join: {type: combine, reads: {a: hdr, b: blurred}, writes: {out: out}}
    outputs: [out]
"""

SHARED_BUFFER = """
    pipeline: shared_buffer
    passes:
      cull: {type: cull_buf, writes: {draws: draws}}
      draw: {type: draw_indirect, reads: {draws: draws}, writes: {color: hdr}}
      stats: {type: buf_reader, reads: {data: draws}, writes: {out: counts}}
      join: {type: combine, reads: {a: hdr, b: counts}, writes: {out: out}}
    outputs: [out]
"""


def _transfers(plan, resource: str) -> list[tuple[str, str, int]]:
    return [(b.ownership, b.queue, b.level) for b in plan.barriers
            if b.resource == resource and b.ownership != "none"]


def test_an_image_both_queues_read_in_one_level_is_concurrent():
    plan = compile_yaml(SHARED_IN_ONE_LEVEL, async_compute=True)
    queue = {p.name: (p.queue, p.level) for p in plan.passes}
    assert queue == {
        "make": ("graphics", 0), "lit": ("graphics", 1), "blur": ("async_compute", 1),
        "join": ("graphics", 2),
    }
    assert plan.resource("x").sharing == "concurrent"
    assert _transfers(plan, "x") == []
    # One layout transition serves both readers: it runs on graphics before lit, and the
    # async segment waits for the whole graphics run that holds it.
    to_read = [(b.queue, b.before, b.old_layout, b.new_layout) for b in plan.barriers
               if b.resource == "x" and b.level == 1]
    assert to_read == [("graphics", "lit", "GENERAL", "SHADER_READ_ONLY_OPTIMAL")]
    blur_segment = next(s for s in plan.segments if "blur" in s.passes)
    lit_segment = next(s for s in plan.segments if "lit" in s.passes)
    assert blur_segment.queue == "async_compute"
    assert [w.segment for w in blur_segment.waits] == [lit_segment.index]


def test_what_one_queue_makes_and_the_other_reads_later_changes_hands():
    plan = compile_yaml(SHARED_IN_ONE_LEVEL, async_compute=True)
    blurred = plan.resource("blurred")
    assert blurred.sharing == "exclusive"
    assert _transfers(plan, "blurred") == [
        ("release", "async_compute", 1), ("acquire", "graphics", 2)]
    # hdr and out never leave the graphics queue
    for name in ("hdr", "out"):
        assert plan.resource(name).sharing == "exclusive"
        assert _transfers(plan, name) == []


def test_a_buffer_both_queues_read_in_one_level_is_concurrent():
    plan = compile_yaml(SHARED_BUFFER, async_compute=True)
    assert plan.pass_("stats").queue == "async_compute"
    assert plan.pass_("draw").queue == "graphics"
    assert plan.pass_("stats").level == plan.pass_("draw").level
    assert plan.resource("draws").sharing == "concurrent"
    assert _transfers(plan, "draws") == []
    assert plan.resource("counts").sharing == "exclusive"
    assert [o for o, _, _ in _transfers(plan, "counts")] == ["release", "acquire"]


def test_one_queue_family_shares_nothing():
    for text in (SHARED_IN_ONE_LEVEL, SHARED_BUFFER):
        plan = compile_yaml(text)
        assert {p.queue for p in plan.passes} == {"graphics"}
        assert {r.sharing for r in plan.resources} == {"exclusive"}
        assert not [b for b in plan.barriers if b.ownership != "none"]


def test_async_refused_by_setting_shares_nothing():
    plan = compile_yaml(SHARED_IN_ONE_LEVEL, async_compute=True,
                        settings={"async_compute": False})
    assert plan.pass_("blur").queue == "graphics"
    assert plan.resource("x").sharing == "exclusive"
