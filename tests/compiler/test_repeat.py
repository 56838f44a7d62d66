"""repeat: one YAML entry for every step of a chain, expanded before anything else."""

from __future__ import annotations

from himalaya.graph.compiler import PlanCache
from himalaya.graph.repeat import evaluate
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.state import CompileOptions

from .fakes import REG
from .helpers import compile_yaml
from .test_errors import assert_error, error_of

CHAIN = """
    pipeline: chain
    settings: {levels: 4}
    resources:
      c: {mips: 4}
    passes:
      top: {type: gen, writes: {out: c@mip0}}
      down:
        type: filter
        repeat: {m: [1, "settings.levels - 1"]}
        reads: {src: "c@mip{m - 1}"}
        writes: {out: "c@mip{m}"}
      up:
        type: upmix
        repeat: {m: [2, 0]}
        reads: {src: "c@mip{m + 1}"}
        writes: {dst: "c@mip{m}"}
      last: {type: filter, reads: {src: c@mip0}, writes: {out: y}}
    outputs: [y]
"""


def test_expansion_order_and_wiring():
    plan = compile_yaml(CHAIN)
    assert [p.name for p in plan.passes] == [
        "top", "down_1", "down_2", "down_3", "up_2", "up_1", "up_0", "last"]
    slots = {s.slot: s.mips for s in plan.pass_("up_1").slots}
    assert slots == {"src": (2, 1), "dst": (1, 1)}


def test_bounds_follow_settings():
    plan = compile_yaml(CHAIN.replace("levels: 4", "levels: 3").replace("mips: 4", "mips: 3")
                        .replace("[2, 0]", "[1, 0]"))
    assert [p.name for p in plan.passes if p.name.startswith("down")] == ["down_1", "down_2"]


def test_a_whole_param_value_takes_the_number():
    plan_text = """
        pipeline: p
        passes:
          a: {type: gen, writes: {out: x}}
          s:
            type: filter
            repeat: {i: [1, 2]}
            params: {samples: "{i * 2}"}
            reads: {src: x}
            writes: {out: "y{i}"}
          c: {type: combine, reads: {a: y1, b: y2}, writes: {out: z}}
        outputs: [z]
    """
    import textwrap

    from himalaya.graph.compiler import compile_state
    from himalaya.graph.schema import parse_pipeline as parse

    state = compile_state(parse(textwrap.dedent(plan_text)), CompileOptions(), REG)
    assert state.node_map["s_1"].params.samples == 2
    assert state.node_map["s_2"].params.samples == 4


def test_evaluate():
    assert evaluate("m * 2 - 1", {"m": 3}, {}) == 5
    assert evaluate("settings.n // 2", {}, {"n": 9}) == 4
    for bad in ("m ** 2", "open('x')", "settings.f", "q"):
        try:
            evaluate(bad, {"m": 1}, {"f": 1.5})
        except ValueError:
            continue
        raise AssertionError(bad)


def test_errors_point_at_the_template():
    err = error_of("""
        pipeline: bad
        passes:
          a: {type: gen, writes: {out: x}}
          s:
            type: filter
            repeat: {i: [1, 2]}
            reads: {nope: x}
            writes: {out: "y{i}"}
        outputs: [y1]
    """)
    assert_error(err, 8, "passes.s_1.reads.nope", "has no slot 'nope'")
    err = error_of("""
        pipeline: bad
        passes:
          a: {type: gen, writes: {out: x}}
          s: {type: filter, repeat: {i: [1, 9999]}, reads: {src: x}, writes: {out: "y{i}"}}
        outputs: [y1]
    """)
    assert_error(err, 5, "passes.s.repeat", "at most 256")
    err = error_of("""
        pipeline: bad
        passes:
          a: {type: gen, writes: {out: x}}
          s: {type: filter, repeat: {i: [1, 2]}, reads: {src: x}, writes: {out: "y{j}"}}
        outputs: [y1]
    """)
    assert "unknown name 'j'" in str(err)
    err = error_of("""
        pipeline: bad
        passes:
          s_1: {type: gen, writes: {out: x}}
          s: {type: filter, repeat: {i: [1, 2]}, reads: {src: x}, writes: {out: "y{i}"}}
        outputs: [y1]
    """)
    assert "has the name of another pass" in str(err)


def test_overrides_of_a_copy_enter_the_cache_key():
    doc = parse_pipeline(CHAIN.replace("\n    ", "\n"))
    cache = PlanCache(REG)
    one = cache.key(doc, CompileOptions(overrides={"down_2": {"samples": 2}}))
    two = cache.key(doc, CompileOptions(overrides={"down_2": {"samples": 4}}))
    assert one != two
