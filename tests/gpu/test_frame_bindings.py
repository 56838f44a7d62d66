"""Set 0 has one owner: its numbers live in one table mirrored by one GLSL header, its
GlobalUBO belongs to the context, and executors that take turns do not disturb each
other's frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.rhi.frame_bindings import HEADER, SET0, header_text

ROOT = Path(__file__).resolve().parents[2]


def test_the_glsl_header_is_the_table():
    assert (ROOT / "shaders" / HEADER).read_text() == header_text(), (
        "shaders/common/set0.glsl is out of date: write header_text() to it")
    assert sorted(b for b, _ in SET0.values()) == list(range(len(SET0)))


def test_no_shader_spells_a_set0_binding_as_a_number():
    import re

    literal = re.compile(r"set\s*=\s*0\s*,\s*binding\s*=\s*\d")
    offenders = [str(p.relative_to(ROOT)) for p in (ROOT / "shaders").rglob("*")
                 if p.is_file() and p.parent.name != "tests" and literal.search(p.read_text())]
    assert offenders == []


@pytest.mark.gpu
def test_executors_taking_turns_keep_their_own_frame_data(vk_ctx):
    from himalaya.graph.executor import Executor
    from himalaya.graph.state import CompileOptions

    examples = ROOT / "pipelines" / "examples"

    def alone(name: str) -> np.ndarray:
        with Executor(vk_ctx, examples / f"{name}.yaml", CompileOptions(viewport=(32, 24))) as ex:
            ex.render(4)
            return ex.readback()

    expected = {n: alone(n) for n in ("temporal", "fan_in")}
    with Executor(vk_ctx, examples / "temporal.yaml", CompileOptions(viewport=(32, 24))) as a, \
            Executor(vk_ctx, examples / "fan_in.yaml", CompileOptions(viewport=(32, 24))) as b:
        for _ in range(4):
            a.render_frame()
            b.render_frame()
        np.testing.assert_array_equal(a.readback(), expected["temporal"])
        np.testing.assert_array_equal(b.readback(), expected["fan_in"])
