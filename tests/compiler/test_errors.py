"""Every kind of bad pipeline file gives an error naming the file, the line and the field."""

from __future__ import annotations

import pytest

from himalaya.graph.errors import GraphError

from .helpers import compile_yaml


def error_of(text: str, **options) -> GraphError:
    with pytest.raises(GraphError) as info:
        compile_yaml(text, file="bad.yaml", **options)
    return info.value


def assert_error(err: GraphError, line: int, field: str, *phrases: str) -> None:
    text = str(err)
    assert err.file == "bad.yaml", text
    assert err.line == line, text
    assert err.field == field, text
    assert text.startswith(f"bad.yaml:{line}: {field}:"), text
    for p in phrases:
        assert p in text, text


def test_yaml_syntax_error_names_line():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}
        outputs: [x]
    """)
    assert err.file == "bad.yaml"
    assert err.line is not None and err.line >= 4
    assert "YAML syntax error" in str(err)


def test_unknown_pass_type_suggests():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}}
          b:
            type: filtr
            reads: {src: x}
            writes: {out: y}
        outputs: [y]
    """)
    assert_error(err, 6, "passes.b.type", "unknown pass type 'filtr'", "Did you mean 'filter'")


def test_unknown_slot():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}}
          b:
            type: filter
            reads:
              source: x
            writes: {out: y}
        outputs: [y]
    """)
    assert_error(err, 8, "passes.b.reads.source", "has no slot 'source'", "Did you mean 'src'")


def test_unwired_required_input():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: combine, reads: {a: x}, writes: {out: y}}
        outputs: [y]
    """)
    assert_error(err, 5, "passes.b", "required input slot 'b'", "is not wired")


def test_format_mismatch():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen8, writes: {out: x}}
          t:
            type: tonemap
            reads:
              color: x
            writes: {ldr: y}
        outputs: [y]
    """)
    assert_error(err, 8, "passes.t.reads.color", "format mismatch", "accepts rgba16f, rgba32f",
                 "'x' is rgba8")


def test_format_override_mismatch_points_at_the_read():
    err = error_of("""
        pipeline: x
        resources:
          x: {format: r32f}
        passes:
          a: {type: gen, writes: {out: x}}
          t: {type: tonemap, reads: {color: x}, writes: {ldr: y}}
        outputs: [y]
    """)
    assert_error(err, 7, "passes.t.reads.color", "format mismatch", "'x' is r32f")


def test_cycle():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: combine, reads: {a: seed, b: y}, writes: {out: x}}
          b: {type: filter, reads: {src: x}, writes: {out: y}}
          s: {type: gen, writes: {out: seed}}
        outputs: [x]
    """)
    assert_error(err, 4, "passes.a", "dependency cycle", "'b' reads 'x' from 'a'",
                 "'a' reads 'y' from 'b'", ".history")


def test_read_of_never_written_resource():
    err = error_of("""
        pipeline: x
        passes:
          t:
            type: tonemap
            reads: {color: nothing}
            writes: {ldr: y}
        outputs: [y]
    """)
    assert_error(err, 6, "passes.t.reads.color", "'nothing' is never written")


def test_history_of_never_written_resource():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}}
          f: {type: filter, reads: {src: ghost.history}, writes: {out: y}}
        outputs: [y]
    """)
    assert_error(err, 5, "passes.f.reads.src", "'ghost' is never written", "history")


def test_schema_error_unknown_field():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}, wirtes: {}}
        outputs: [x]
    """)
    assert_error(err, 4, "passes.a.wirtes", "unknown field 'wirtes'")


def test_schema_missing_outputs():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}}
    """)
    assert_error(err, 2, "outputs", "missing required field 'outputs'")


def test_bad_param_value_names_param():
    err = error_of("""
        pipeline: x
        passes:
          a:
            type: gen
            params:
              strength: 50
            writes: {out: x}
        outputs: [x]
    """)
    assert_error(err, 7, "passes.a.params.strength", "less than or equal to 10")


def test_unknown_param():
    err = error_of("""
        pipeline: x
        passes:
          a:
            type: gen
            params: {strenght: 1}
            writes: {out: x}
        outputs: [x]
    """)
    assert_error(err, 6, "passes.a.params.strenght", "unknown parameter", "strength")


def test_write_slot_wired_as_read():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, reads: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 4, "passes.a.reads.out", "wire it under writes")


def test_bad_when_expression():
    err = error_of("""
        pipeline: x
        passes:
          a:
            type: gen
            when: sun_light and settings.msaa > 1
            writes: {out: x}
        outputs: [x]
    """)
    assert_error(err, 6, "passes.a.when", "unknown feature 'sun_light'")


def test_unknown_output():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x, nope]
    """)
    assert_error(err, 5, "outputs[1]", "'nope' is not written by any pass")


def test_two_creators():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: gen, writes: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 5, "passes.b.writes.out", "written from scratch by both 'a' and 'b'")


def test_storage_write_of_srgb_is_refused():
    err = error_of("""
        pipeline: x
        resources:
          x: {format: rgba8_srgb}
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 6, "passes.a.writes.out", "rgba8_srgb cannot be a storage image")


def test_unknown_format():
    err = error_of("""
        pipeline: x
        resources:
          x: {format: rgba9}
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 4, "resources.x.format", "unknown image format 'rgba9'")


def test_image_wired_to_buffer_slot():
    err = error_of("""
        pipeline: x
        passes:
          a: {type: gen, writes: {out: x}}
          r: {type: buf_reader, reads: {data: x}, writes: {out: y}}
        outputs: [y]
    """)
    assert_error(err, 5, "passes.r.reads.data", "takes a buffer but 'x' is a image")


def test_several_errors_reported_together():
    with pytest.raises(GraphError) as info:
        compile_yaml("""
            pipeline: x
            passes:
              a: {type: nope1, writes: {out: x}}
              b: {type: nope2, writes: {out: y}}
            outputs: [x]
        """, file="bad.yaml")
    text = str(info.value)
    assert "bad.yaml:4: passes.a.type" in text and "bad.yaml:5: passes.b.type" in text


def test_known_settings_are_checked_where_the_file_gives_them():
    err = error_of("""
        pipeline: s
        settings: {msaa: 2.5, shadow_cascades: 9}
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x]
    """)
    text = str(err)
    assert "bad.yaml:3: settings.msaa: Input should be 1, 2, 4 or 8, not 2.5" in text
    assert "settings.shadow_cascades" in text and "not 9" in text


def test_a_when_comparison_of_unlike_types_names_its_line():
    err = error_of("""
        pipeline: w
        settings: {level: 2}
        passes:
          a: {type: gen, when: "settings.level > 'high'", writes: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 5, "passes.a.when", "cannot compare 2 with 'high'")


def test_float_params_are_finite_float32():
    for bad in (".nan", ".inf", "1e39"):
        err = error_of(f"""
            pipeline: f
            passes:
              a: {{type: gen, params: {{strength: {bad}}}, writes: {{out: x}}}}
            outputs: [x]
        """)
        assert "strength" in str(err), str(err)


def test_image_sizes_and_layers_are_bounded():
    err = error_of("""
        pipeline: r
        resources: {x: {size: [0, 8]}}
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 3, "resources.x.size", "1 to 16384 texels")
    err = error_of("""
        pipeline: r
        resources: {x: {size: 16}}
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x]
    """, viewport=(4096, 2048))
    assert_error(err, 3, "resources.x.size", "would be 65536x32768")


def test_a_when_expression_python_only_warns_about_is_an_error():
    err = error_of("""
        pipeline: w
        passes:
          a: {type: gen, when: "1and alpha_mask", writes: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 4, "passes.a.when", "invalid decimal literal")
