"""One error, one line, at the line of what is wrong: union fields answer once (with
what they accept, or with the one member the value has the shape of), a bad pass name
points at its key, and YAML booleans are not numbers."""

from __future__ import annotations

import pytest

from himalaya.graph.errors import GraphErrors

from .test_errors import assert_error, error_of

BASE = """
    pipeline: bad
    resources:
      x: {RESOURCE}
    passes:
      a: {type: gen, writes: {out: x}}
    outputs: [x]
"""


def resource_error(spec: str):
    return error_of(BASE.replace("{RESOURCE}", spec))


def single(err) -> None:
    if isinstance(err, GraphErrors):
        assert len(err.errors) == 1, str(err)


def test_a_union_field_answers_once_with_what_it_accepts():
    err = resource_error("{size: [1, 2, 3]}")
    single(err)
    assert_error(err, 4, "resources.x.size", "[1, 2, 3] is not an accepted value",
                 "'viewport'", "[width, height]", "{of: RESOURCE, scale: S}")
    assert "tuple[int" not in str(err) and "RelativeSize" not in str(err)


@pytest.mark.parametrize(("spec", "field", "phrase"), [
    ("{size: [1, oops]}", "resources.x.size[1]", "valid integer"),
    ("{size: {of: y, scale: -1}}", "resources.x.size.scale", "greater than 0"),
])
def test_the_member_with_the_values_shape_explains(spec, field, phrase):
    err = resource_error(spec)
    single(err)
    assert_error(err, 4, field, phrase)


@pytest.mark.parametrize(("spec", "field", "phrase"), [
    ("{size: true}", "resources.x.size", "size cannot be true"),
    ("{layers: true}", "resources.x.layers", "layers cannot be true"),
    ("{cube: 1}", "resources.x.cube", "cube must be true or false, not 1"),
])
def test_booleans_are_not_numbers(spec, field, phrase):
    assert_error(resource_error(spec), 4, field, phrase)


def test_a_setting_of_no_accepted_type():
    err = error_of("""
        pipeline: bad
        settings: {knob: [1, 2]}
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x]
    """)
    single(err)
    assert_error(err, 3, "settings.knob", "expected a boolean, a number or a string")


def test_a_bad_pass_name_points_at_its_key():
    err = error_of("""
        pipeline: bad
        passes:
          ok: {type: gen, writes: {out: x}}
          "not ok!": {type: gen, writes: {out: y}}
        outputs: [x]
    """)
    assert_error(err, 5, "passes.not ok!", "'not ok!' is not a valid pass name")


def test_an_image_refused_its_size_gets_one_error_not_one_per_piece():
    from pathlib import Path

    from himalaya.graph.compiler import compile_plan
    from himalaya.graph.errors import GraphError
    from himalaya.graph.state import CompileOptions

    chain = Path(__file__).resolve().parents[2] / "pipelines" / "examples" / "mip_chain.yaml"
    with pytest.raises(GraphError) as info:
        compile_plan(chain, CompileOptions(viewport=(32, 32)))  # too small for 6 mips
    text = str(info.value)
    assert "asks for 6 mips" in text and "both reads and writes" not in text, text
