"""Pipeline files that would make the loader do unbounded work, and values that are not
text, are refused with one message naming the file (and the line where there is one)."""

from __future__ import annotations

import time

import pytest

from himalaya.graph.errors import GraphError
from himalaya.graph.schema import load_pipeline, parse_pipeline
from himalaya.graph.yaml_source import MAX_FILE_BYTES

BOMB = """
a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]
b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]
g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]
pipeline: bomb
passes: {a: {type: gen, params: {x: *g}, writes: {out: x}}}
outputs: [x]
"""


def test_alias_expansion_is_refused_at_once():
    start = time.perf_counter()
    with pytest.raises(GraphError, match="aliases") as info:
        parse_pipeline(BOMB, "bomb.yaml")
    assert time.perf_counter() - start < 2.0
    # the line of the anchor whose value is shared
    assert info.value.file == "bomb.yaml" and info.value.line == 2


def test_merge_keys_are_refused():
    text = """
base: &base {type: gen}
pipeline: m
passes:
  a: {<<: *base, writes: {out: x}}
outputs: [x]
"""
    with pytest.raises(GraphError, match=r"aliases|merge keys"):
        parse_pipeline(text, "merge.yaml")


def test_oversized_and_binary_files(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("pipeline: x\n" + "#" * MAX_FILE_BYTES + "\n")
    with pytest.raises(GraphError, match="larger than 1 MiB"):
        load_pipeline(big)
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(b"pipeline: x\n# caf\xe9\n")
    with pytest.raises(GraphError, match="not UTF-8") as info:
        load_pipeline(latin)
    assert info.value.line == 2
    with pytest.raises(GraphError, match="NUL byte"):
        parse_pipeline("pipeline: x\x00\n", "nul.yaml")


def test_too_many_passes():
    passes = "\n".join(f"  p{i}: {{type: gen, writes: {{out: x{i}}}}}" for i in range(1100))
    with pytest.raises(GraphError, match="at most 1024"):
        parse_pipeline(f"pipeline: many\npasses:\n{passes}\noutputs: [x0]\n", "many.yaml")


def test_deep_nesting_is_an_error_not_a_crash():
    deep = "[" * 5000 + "]" * 5000  # inside settings: {x: ...}, one level more
    with pytest.raises(GraphError, match="nested 5001 levels deep"):
        parse_pipeline(f"pipeline: deep\nsettings: {{x: {deep}}}\n", "deep.yaml")


def test_a_huge_when_expression_is_refused():
    when = "not " * 20000 + "alpha_mask"
    with pytest.raises(GraphError, match="at most 1000 characters"):
        parse_pipeline_and_compile(when)


def parse_pipeline_and_compile(when: str) -> None:
    from himalaya.graph.compiler import compile_plan
    from himalaya.graph.state import CompileOptions

    text = f'pipeline: w\npasses: {{p: {{type: pattern, when: "{when}", writes: {{out: o}}}}}}\n' \
           "outputs: [o]\n"
    compile_plan(parse_pipeline(text, "w.yaml"), CompileOptions())
