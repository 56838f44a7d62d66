"""The scheduler's choices that mutation testing (tools/mutate_python.sh) found unchecked:
the queue of a pass writing the presented image, the reproducibility of a seeded random
order, and a reader between two in-place updates. Expected values are written out by
hand from the documented behaviour."""

from __future__ import annotations

from .helpers import compile_yaml

# ---- schedule: queues, seeded orders, readers between updates

QUEUES = """
    pipeline: q
    passes:
      g: {type: gen, writes: {out: src}}
      draw: {type: raster, writes: {color: hdr, depth: depth}}
      tone: {type: tonemap, reads: {color: src}, writes: {ldr: shown}}
      post: {type: filter, reads: {src: hdr}, writes: {out: other}}
      late: {type: lit, reads: {shadow: src}, writes: {color: hdr3}}
    outputs: [shown, other, hdr3]
"""


def test_the_presented_image_is_written_on_the_graphics_queue():
    presented = {p.name: p.queue for p in compile_yaml(QUEUES, async_compute=True,
                                                       present=True).passes}
    headless = {p.name: p.queue for p in compile_yaml(QUEUES, async_compute=True).passes}
    # compute beside graphics work goes async, unless it writes the swapchain's image
    assert presented["tone"] == "graphics" and presented["post"] == "async_compute"
    assert headless["tone"] == headless["post"] == "async_compute"


def test_a_random_order_seed_gives_the_same_order_every_time():
    orders = {tuple(p.name for p in compile_yaml(QUEUES, random_order_seed=3).passes)
              for _ in range(6)}
    assert len(orders) == 1


def test_a_reader_between_two_updates_runs_between_them():
    p = compile_yaml("""
        pipeline: updates
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: update, writes: {target: x}}
          r: {type: filter, reads: {src: x}, writes: {out: y}}
          c: {type: update, writes: {target: x}}
          t: {type: combine, reads: {a: x, b: y}, writes: {out: z}}
        outputs: [z]
    """)
    level = {pp.name: pp.level for pp in p.passes}
    assert level["a"] < level["b"] < level["r"] < level["c"] < level["t"]
