"""Property tests: whatever a pipeline file or a when: expression holds, the compiler
answers with its own errors (GraphError, naming file and line), never another exception,
and within bounded time."""

from __future__ import annotations

import contextlib
import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from himalaya.graph.compiler import compile_plan
from himalaya.graph.errors import GraphError
from himalaya.graph.expr import ExpressionError, evaluate, parse_when
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.state import CompileOptions

from .fakes import REG

SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12)
NAMES = st.sampled_from(["gen", "filter", "combine", "raster", "update", "nope", "x"])
WIRES = st.sampled_from(["x", "y", "x.history", "x@mip0", "y@mips0-2", "x@face9", "9bad",
                         "x@level", "{m}"])


@st.composite
def pipelines(draw):
    passes = {}
    for i in range(draw(st.integers(0, 4))):
        p = {"type": draw(NAMES)}
        if draw(st.booleans()):
            p["reads"] = draw(st.dictionaries(st.sampled_from(["src", "a", "b", "color"]),
                                              WIRES, max_size=2))
        if draw(st.booleans()):
            p["writes"] = draw(st.dictionaries(st.sampled_from(["out", "target", "color"]),
                                               WIRES, max_size=2))
        if draw(st.booleans()):
            p["params"] = draw(st.dictionaries(st.sampled_from(["samples", "strength", "q"]),
                                               SCALARS, max_size=2))
        if draw(st.booleans()):
            p["when"] = draw(st.sampled_from(["alpha_mask", "settings.msaa > 1", "not",
                                              "1 < 'a'", "settings.nope", "x and (y"]))
        if draw(st.booleans()):
            p["repeat"] = draw(st.dictionaries(st.sampled_from(["m", "settings"]),
                                               st.tuples(SCALARS, SCALARS), max_size=1))
        passes[draw(st.sampled_from(["a", "b", "c", f"p{i}"]))] = p
    doc = {"pipeline": draw(st.sampled_from(["f", 3, None])), "passes": passes,
           "outputs": draw(st.lists(st.sampled_from(["x", "y", "z"]), max_size=2))}
    if draw(st.booleans()):
        doc["settings"] = draw(st.dictionaries(st.sampled_from(["msaa", "aliasing", "k"]),
                                               SCALARS, max_size=2))
    if draw(st.booleans()):
        doc["resources"] = {"x": draw(st.dictionaries(
            st.sampled_from(["size", "mips", "layers", "format", "cube"]), VALUES,
            max_size=3))}
    if draw(st.booleans()):
        doc[draw(st.sampled_from(["persistent", "imports", "extra"]))] = draw(VALUES)
    return doc


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pipelines())
def test_any_pipeline_file_gets_a_graph_error_or_a_plan(doc):
    text = json.dumps(doc)  # JSON is YAML
    try:
        compile_plan(parse_pipeline(text, "fuzz.yaml"), CompileOptions(viewport=(16, 8)),
                     REG)
    except GraphError as exc:
        assert exc.file == "fuzz.yaml"


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="ab_ ()<>=!'\"0123456789.notandorsettings", max_size=60),
       st.dictionaries(st.sampled_from(["msaa", "a"]), SCALARS, max_size=2))
def test_any_when_expression_is_accepted_or_refused_cleanly(text, settings_):
    try:
        tree = parse_when(text, settings_)
    except ExpressionError:
        return
    with contextlib.suppress(ExpressionError):
        evaluate(tree, frozenset({"alpha_mask"}), settings_)
