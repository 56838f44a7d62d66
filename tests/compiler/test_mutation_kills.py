"""Behaviour that mutation testing (tools/mutate_python.sh) found unchecked in the compiler:
the plan cache's key, what the plan phase writes into each planned slot, resource
overrides, persistent content keys, barrier stage unions and the reasons in errors.
Expected values are written out by hand from the documented behaviour."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import pytest

from himalaya.graph.compiler import PlanCache, compile_state
from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.phases.barriers import _union
from himalaya.graph.phases.validate import persistent_key
from himalaya.graph.plan import PARAMS_SLOT, PlannedSlot
from himalaya.graph.registry import PassRegistry
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write
from himalaya.graph.state import CompileOptions

from .fakes import REG
from .helpers import compile_yaml
from .test_errors import error_of

# ---- the plan cache's key


CACHED = textwrap.dedent("""
    pipeline: c
    passes:
      draw: {type: raster, writes: {color: hdr, depth: depth}}
      tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
    outputs: [ldr]
""")


def _key(doc: Any, **options: Any) -> tuple:
    options.setdefault("viewport", (64, 64))
    return PlanCache(REG).key(doc, CompileOptions(**options))


def test_every_hit_is_counted():
    cache = PlanCache(REG)
    doc = parse_pipeline(CACHED)
    for _ in range(3):
        cache.get(doc, CompileOptions(viewport=(64, 64)))
    assert (cache.hits, cache.misses) == (2, 1)


def test_settings_enter_the_key_and_lists_by_value():
    doc = parse_pipeline(CACHED)
    base = _key(doc)
    assert _key(doc, settings={"msaa": 4}) != base
    assert _key(doc, settings={"levels": [1, 2]}) != _key(doc, settings={"levels": [1, 3]})
    assert _key(doc, settings={"levels": [1, 2]}) == _key(doc, settings={"levels": [1, 2]})


def test_settings_given_as_overrides_enter_the_key_unless_a_pass_is_called_settings():
    doc = parse_pipeline(CACHED)
    assert _key(doc, overrides={"settings": {"msaa": 4}}) != _key(doc)
    # with a pass called "settings", its overrides are a pass's: non-structural ones
    # do not change the graph
    named = parse_pipeline(textwrap.dedent("""
        pipeline: c
        passes:
          settings: {type: raster, writes: {color: hdr, depth: depth}}
          tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
        outputs: [ldr]
    """))
    assert _key(named, overrides={"settings": {"strength": 2.0}}) == _key(named)


REPEATED = textwrap.dedent("""
    pipeline: r
    passes:
      top: {type: gen, writes: {out: c0}}
      my_step:
        type: filter
        repeat: {i: [1, 2]}
        reads: {src: "c{i - 1}"}
        writes: {out: "c{i}"}
      last: {type: filter, reads: {src: c2}, writes: {out: y}}
    outputs: [y]
""")


def test_structural_overrides_of_a_repeated_copy_enter_the_key():
    doc = parse_pipeline(REPEATED)
    # the copy of "my_step" is "my_step_1": its template is found by the last "_"
    assert _key(doc, overrides={"my_step_1": {"samples": 2}}) != _key(doc)
    assert _key(doc, overrides={"my_step_1": {"strength": 2.0}}) == _key(doc)


def test_overrides_of_passes_that_are_not_copies_do_not_enter_the_key():
    doc = parse_pipeline(CACHED)
    # "draw" is not repeated: "draw_1" names nothing, and "nosuch_1" has no template
    assert _key(doc, overrides={"draw_1": {"samples": 4}}) == _key(doc)
    assert _key(doc, overrides={"nosuch_1": {"samples": 4}}) == _key(doc)


PERSISTENT = textwrap.dedent("""
    pipeline: p
    settings: {env: sky}
    persistent:
      kept: {key: [env]}
    passes:
      a: {type: gen, writes: {out: kept}}
      b: {type: filter, reads: {src: kept}, writes: {out: y}}
    outputs: [y]
""")


def test_with_persistent_images_every_parameter_enters_the_key():
    doc = parse_pipeline(PERSISTENT)
    assert _key(doc, overrides={"b": {"strength": 2.0}}) != _key(doc)
    assert _key(doc, overrides={"b": {"strength": 2.0}}) != \
        _key(doc, overrides={"b": {"strength": 3.0}})


# ---- persistent content keys


def _nodes(text: str) -> Any:
    doc = parse_pipeline(textwrap.dedent(text))
    return compile_state(doc, CompileOptions(viewport=(8, 8)), REG).nodes


def test_a_persistent_key_depends_on_the_image_and_its_writers_only():
    nodes = _nodes(PERSISTENT)
    key = persistent_key("kept", ImageSpec("rgba16f"), {"env": "sky"}, ["env"], nodes)
    assert len(key) == 24  # 12 bytes of blake2b, as hex
    assert key != persistent_key("kept", ImageSpec("rgba32f"), {"env": "sky"}, ["env"], nodes)
    reader_changed = _nodes(PERSISTENT.replace(
        "b: {type: filter,", "b: {type: filter, params: {strength: 5.0},"))
    assert persistent_key("kept", ImageSpec("rgba16f"), {"env": "sky"}, ["env"],
                          reader_changed) == key
    writer_changed = _nodes(PERSISTENT.replace(
        "a: {type: gen,", "a: {type: gen, params: {strength: 5.0},"))
    assert persistent_key("kept", ImageSpec("rgba16f"), {"env": "sky"}, ["env"],
                          writer_changed) != key


# ---- what the plan phase writes


class _WithParams(Pass):
    """A pass whose knobs reach its shader as a uniform block after its slots."""

    class Params(PassParams):
        gain: float = knob(1.0, "gain")
        samples: int = structural(1, "samples", ge=1, le=8)

    uniform_params = True

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [sampled("src"), sampled("previous", history=True),
                storage_write("out", ImageSpec("rgba16f"))]


PLANNED = PassRegistry()
for _name in ("gen", "filter", "raster", "tonemap"):
    PLANNED.register(_name, REG.get(_name))  # type: ignore[arg-type]
PLANNED.register("with_params", _WithParams)


def _plan(text: str, **options: Any) -> Any:
    from himalaya.graph.phases.plan import plan

    options.setdefault("viewport", (16, 16))
    doc = parse_pipeline(textwrap.dedent(text), "kills.yaml")
    return plan(compile_state(doc, CompileOptions(**options), PLANNED))


def test_planned_slots_carry_history_bindings_and_the_params_block():
    p = _plan("""
        pipeline: planned
        passes:
          a: {type: gen, writes: {out: x}}
          t: {type: with_params, reads: {src: x, previous: y}, writes: {out: y}}
          unused: {type: filter, reads: {src: x}, writes: {out: z}}
        outputs: [y]
    """)
    t = p.pass_("t")
    assert t.slots == (
        PlannedSlot("src", "x", "sampled", False, "sampled", 0),
        PlannedSlot("previous", "y", "sampled", True, "sampled", 1),
        PlannedSlot("out", "y", "storage_write", False, "storage_image", 2),
        PlannedSlot(PARAMS_SLOT, None, "uniform", False, "uniform_buffer", 3),
    )
    assert (t.type, t.kind) == ("with_params", "compute")
    assert [(c.name, c.type) for c in p.culled] == [("unused", "filter")]
    assert (p.pipeline, p.file, p.present) == ("planned", "kills.yaml", False)
    drawn = _plan("""
        pipeline: planned
        passes:
          draw: {type: raster, writes: {color: hdr, depth: depth}}
          tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
        outputs: [ldr]
    """, present=True)
    assert drawn.present
    # attachments are no descriptors: no binding, and the descriptors after them count on
    assert [(s.descriptor, s.binding) for s in drawn.pass_("draw").slots] == [
        (None, None), (None, None)]
    assert drawn.pass_("draw").kind == "graphics"


def test_a_planned_slot_names_the_layers_it_reads():
    p = compile_yaml("""
        pipeline: faces
        resources:
          cube: {size: [16, 16], layers: 6, cube: true}
        passes:
          a: {type: gen, writes: {out: cube}}
          t: {type: filter, reads: {src: cube@layers2-3}, writes: {out: y}}
          u: {type: filter, reads: {src: cube}, writes: {out: z}}
          w: {type: combine, reads: {a: y, b: z}, writes: {out: v}}
        outputs: [v]
    """)
    slots = {(pp.name, s.slot): (s.mips, s.layers) for pp in p.passes for s in pp.slots}
    assert slots[("t", "src")] == (None, (2, 2))
    assert slots[("u", "src")] == (None, None)


# ---- resource overrides


def test_resource_size_classes_samples_and_cube_overrides():
    p = compile_yaml("""
        pipeline: sizes
        resources:
          v: {size: viewport}
          q: {size: quarter}
          h: {size: half}
          m: {samples: 4}
          flat: {size: [16, 16], layers: 6, cube: false}
        passes:
          a: {type: gen, writes: {out: v}}
          b: {type: filter, reads: {src: v}, writes: {out: q}}
          c: {type: filter, reads: {src: q}, writes: {out: h}}
          d: {type: raster, writes: {color: m, depth: depth}}
          e: {type: gen, writes: {out: flat}}
          f: {type: combine, reads: {a: h, b: flat}, writes: {out: w}}
          g: {type: combine, reads: {a: w, b: m}, writes: {out: y}}
        outputs: [y]
    """, viewport=(64, 32))
    sizes = {n: (p.resource(n).width, p.resource(n).height) for n in ("v", "q", "h")}
    assert sizes == {"v": (64, 32), "q": (16, 8), "h": (32, 16)}
    assert p.resource("v").size == "viewport" and p.resource("q").size == "viewport*0.25"
    assert p.resource("m").samples == 4
    assert not p.resource("flat").cube


# ---- barriers: the stages and accesses a barrier waits on


def test_a_union_of_stage_names_is_sorted_and_drops_none():
    assert _union("NONE", frozenset({"COMPUTE"})) == "COMPUTE"
    assert _union("B|D", frozenset({"C"})) == "B|C|D"
    assert _union("A", frozenset()) == "A"


# ---- reasons in errors


def test_a_pass_culled_for_a_missing_input_names_every_culled_writer_of_it():
    p = compile_yaml("""
        pipeline: why
        passes:
          s1: {type: gen, when: "False", writes: {out: x}}
          s2: {type: gen, when: "False", writes: {out: x2}}
          s3: {type: load_filter, when: "False", reads: {src: x2}, writes: {out: x}}
          use: {type: needs_shadow, reads: {shadow: x}, writes: {out: y}}
          ok: {type: gen, writes: {out: z}}
        outputs: [z]
    """)
    reasons = {c.name: c.reason for c in p.culled}
    # s2 writes only x2: it is no reason for x's absence
    assert reasons["use"] == (
        "input 'shadow' (x) is not produced: pass 's1' was culled (when: False is false); "
        "pass 's3' was culled (when: False is false)")


@pytest.mark.parametrize(("reads", "hint"), [
    ("{block: fit.history}", "(keep last frame's value in a buffer of its own)"),
    ("{src: fit}", "read it as a uniform or storage buffer"),
])
def test_host_written_blocks_name_the_fix(reads, hint):
    reader = "uniform_reader" if "block" in reads else "filter"
    err = error_of(f"""
        pipeline: host
        passes:
          fit: {{type: host_gen, writes: {{block: fit, out: b}}}}
          t: {{type: {reader}, reads: {reads}, writes: {{out: y}}}}
          both: {{type: combine, reads: {{a: b, b: y}}, writes: {{out: c}}}}
        outputs: [c]
    """)
    assert hint in str(err)
