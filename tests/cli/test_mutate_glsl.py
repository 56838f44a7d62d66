"""tools/mutate_glsl.py on tiny GLSL: which tokens it mutates, that a run puts the file back
(also when interrupted) and that it counts killed, survived and invalid mutants right.
No GPU; the run test needs glslc and starts a few small pytest processes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from tools.mutate_glsl import (
    BACKUP_SUFFIX,
    Mutant,
    Runner,
    baseline_consumers,
    main,
    mapped_tests,
    mutants,
    mutate_file,
    mutated_constant,
    restore_stale_backup,
    sample,
)


def _changes(text: str) -> list[tuple[int, str, str, str]]:
    return [(m.line, m.original, m.replacement, m.kind) for m in mutants(text)]


def test_comments_and_preprocessor_lines_are_never_mutated():
    text = (
        "#version 460\n"
        '#include "brdf.glsl"\n'
        "#define K (1.0 + 2.0)\n"
        "#define M(a) \\\n"
        "    ((a) * 2.0 - 1.0)\n"
        "// return a + b * 0.5;\n"
        "/* a block: x < y && 1.0\n"
        "   still a comment - 2.0 */\n"
        "float f(float x) { return -x * 0.5 + 1.0; } // 3.0 - 4.0\n"
    )
    assert _changes(text) == [
        (9, "-", "", "unary_minus"),
        (9, "*", "/", "operator"),
        (9, "0.5", "0.25", "constant"),
        (9, "+", "-", "operator"),
        (9, "1.0", "0.0", "constant"),
    ]


def test_minus_after_an_operand_is_binary_and_after_anything_else_unary():
    text = "a - b; f(x) - c; v[0] - d; return -e; g(-h, i * -j); k = -l; m -= n;"
    assert [(m.original, m.replacement) for m in mutants(text)] == [
        ("-", "+"), ("-", "+"), ("-", "+"), ("-", ""), ("-", ""), ("*", "/"), ("-", ""),
        ("-", ""), ("-=", "+="),
    ]


def test_every_operator_pair_swaps_and_shifts_stay_whole():
    text = "a + b - c * d / e < f <= g > h >= i == j != k && l || m; n += o; p *= q; r /= s;"
    swapped = [(m.original, m.replacement) for m in mutants(text)]
    assert swapped == [
        ("+", "-"), ("-", "+"), ("*", "/"), ("/", "*"), ("<", "<="), ("<=", "<"),
        (">", ">="), (">=", ">"), ("==", "!="), ("!=", "=="), ("&&", "||"), ("||", "&&"),
        ("+=", "-="), ("*=", "/="), ("/=", "*="),
    ]
    assert mutants("u << 2u; w >> 1u; x <<= y; z >>= 3u;") == []


@pytest.mark.parametrize(("literal", "expected"), [
    ("0.0", "1.0"), ("1.0", "0.0"), ("2.0", "1.0"), ("0.5", "0.25"), ("1.", "0.0"),
    (".5", "0.25"), ("3.0f", "1.5f"), ("1e-4", "5e-05"), ("2.5e3", "1250.0"),
    ("1.0lf", "0.0lf"), ("1", None), ("0x1F", None), ("2u", None),
])
def test_float_constants_change_and_integers_do_not(literal, expected):
    assert mutated_constant(literal) == expected


def test_a_mutant_changes_its_token_and_nothing_else():
    text = "float f(float x) {\n    return x * 2.0 + y / 4.0;\n}\n"
    for m in mutants(text):
        changed = m.apply(text)
        assert changed[:m.offset] == text[:m.offset]
        assert changed[m.offset + len(m.replacement):] == text[m.offset + len(m.original):]
        assert text.splitlines()[m.line - 1][m.column - 1:].startswith(m.original)


def test_a_sample_is_seeded_ordered_and_no_larger_than_asked():
    every = mutants("a + b - c * d / e < f <= g > h >= i == j != k && l || m;")
    first, again = sample(every, 5, seed=3), sample(every, 5, seed=3)
    assert first == again and len(first) == 5
    assert [m.index for m in first] == sorted(m.index for m in first)
    assert sample(every, 100, seed=3) == every


def test_shader_files_map_to_their_tests():
    assert mapped_tests("shaders/common/brdf.glsl", None) == ["tests/numerics"]
    assert mapped_tests("shaders/pt/pt_lights.glsl", None)[0].startswith("tests/pt/")
    assert mapped_tests("shaders/common/hash.glsl", None) == ["tests/numerics"]
    assert mapped_tests("shaders/pt/pt.rgen", ["tests/x.py"]) == ["tests/x.py"]


TINY = """\
// scale is tested, apply only compiles, unused is never called.
float scale(float x) { return x * 2.0; }
vec3 apply(mat3 m, vec3 v) { return m * v; }
float unused(float x) { return x + 1.0; }
"""

CONSUMER = """\
#version 460
#include "tiny.glsl"
layout(local_size_x = 1) in;
layout(std430, binding = 0) buffer Data { vec4 data[]; };
void main() {
    data[0].xyz = apply(mat3(data[1].xyz, data[2].xyz, data[3].xyz), data[4].xyz);
    data[0].w = scale(data[5].w);
}
"""

# stands in for a numerics test: it fails unless scale() still doubles
TINY_TEST = """\
from pathlib import Path

def test_scale_doubles():
    text = (Path(__file__).parents[1] / "shaders/common/tiny.glsl").read_text()
    assert "return x * 2.0;" in text
"""


def _tiny_tree(root: Path) -> Path:
    shader = root / "shaders" / "common" / "tiny.glsl"
    shader.parent.mkdir(parents=True)
    shader.write_text(TINY)
    (root / "shaders" / "tests").mkdir()
    (root / "shaders" / "tests" / "tiny.comp").write_text(CONSUMER)
    (root / "tests").mkdir()
    (root / "tests" / "test_tiny.py").write_text(TINY_TEST)
    return shader


@pytest.mark.skipif(shutil.which("glslc") is None, reason="needs glslc")
def test_a_run_counts_every_verdict_and_restores_the_file(tmp_path, capsys):
    shader = _tiny_tree(tmp_path)
    out = tmp_path / "results.json"
    code = main(["--root", str(tmp_path), "--file", "shaders/common/tiny.glsl",
                 "--tests", "tests", "--timeout", "60", "--out", str(out)])
    assert code == 0
    assert shader.read_text() == TINY
    assert not shader.with_name(shader.name + BACKUP_SUFFIX).exists()
    (report,) = json.loads(out.read_text())["files"]
    verdicts = {(r["line"], r["original"]): (r["status"], r["spirv_identical"])
                for r in report["results"]}
    assert verdicts == {
        (2, "*"): ("killed", False),
        (2, "2.0"): ("killed", False),
        (3, "*"): ("invalid", None),  # mat3 / vec3 does not compile
        (4, "+"): ("survived", True),  # never called: the SPIR-V does not change
        (4, "1.0"): ("survived", True),
    }
    assert report["counts"] == {"killed": 2, "timeout": 0, "survived": 2, "invalid": 1,
                                "error": 0}
    assert "2/4 killed (50%)" in capsys.readouterr().out


class _InterruptedRunner(Runner):
    """Passes the unmutated run, then is interrupted (Ctrl-C) during the first mutant."""

    def run(self, tests, timeout_s):
        if getattr(self, "started", False):
            raise KeyboardInterrupt
        self.started = True
        return "passed", 0.1, ""


def test_an_interrupted_run_puts_the_original_back(tmp_path):
    shader = _tiny_tree(tmp_path)
    chosen = mutants(TINY)[:1]
    runner = _InterruptedRunner(tmp_path, "python", timeout_s=10)
    with pytest.raises(KeyboardInterrupt):
        mutate_file(tmp_path, "shaders/common/tiny.glsl", chosen, len(chosen), ["tests"],
                    runner, glslc=None, progress=False)
    assert shader.read_text() == TINY
    assert not shader.with_name(shader.name + BACKUP_SUFFIX).exists()


def test_a_backup_left_by_a_killed_run_is_restored(tmp_path):
    shader = _tiny_tree(tmp_path)
    m: Mutant = mutants(TINY)[0]
    shader.with_name(shader.name + BACKUP_SUFFIX).write_text(TINY)
    shader.write_text(m.apply(TINY))
    assert restore_stale_backup(shader)
    assert shader.read_text() == TINY
    assert not restore_stale_backup(shader)


def test_list_prints_the_mutants_and_runs_nothing(tmp_path, capsys):
    shader = _tiny_tree(tmp_path)
    assert main(["--root", str(tmp_path), "--file", "shaders/common/*.glsl", "--list"]) == 0
    out = capsys.readouterr().out
    assert "shaders/common/tiny.glsl: 5 of 5 mutants" in out
    assert "4:34 operator: + -> -" in out
    assert shader.read_text() == TINY


@pytest.mark.skipif(shutil.which("glslc") is None, reason="needs glslc")
def test_consumers_that_need_a_run_time_macro_are_compiled_with_it(tmp_path):
    _tiny_tree(tmp_path)
    # like pt/pt.rgen, whose PARAMS_BINDING the renderer passes as a define
    (tmp_path / "shaders" / "tests" / "bound.comp").write_text(CONSUMER.replace(
        "binding = 0", "binding = DATA_BINDING"))
    found = {c.path.name: c.defines for c in baseline_consumers(
        shutil.which("glslc"), tmp_path / "shaders/common/tiny.glsl", tmp_path / "shaders")}
    assert found == {"tiny.comp": (), "bound.comp": ("DATA_BINDING",)}
