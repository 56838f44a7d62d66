from __future__ import annotations

import textwrap

from himalaya.graph.compiler import compile_state
from himalaya.graph.phases.plan import plan
from himalaya.graph.plan import Plan
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.state import CompileOptions

from .fakes import REG


def compile_yaml(text: str, file: str = "test.yaml", **options) -> Plan:
    options.setdefault("viewport", (64, 32))
    doc = parse_pipeline(textwrap.dedent(text), file)
    return plan(compile_state(doc, CompileOptions(**options), REG))


def brief(plan: Plan, level: int | None = None) -> list[tuple]:
    """Barriers as (before, resource, src_stage, dst_stage, src_access, dst_access, old, new)."""
    return [
        (b.before, b.resource + (".history" if b.history else ""), b.src_stage, b.dst_stage,
         b.src_access, b.dst_access, b.old_layout, b.new_layout)
        for b in plan.barriers
        if level is None or b.level == level
    ]
