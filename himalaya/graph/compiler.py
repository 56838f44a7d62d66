"""The compiler: the phases in order, and a cache of compiled plans."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from himalaya.graph.phases.aliasing import aliasing
from himalaya.graph.phases.barriers import barriers
from himalaya.graph.phases.condition import condition
from himalaya.graph.phases.cull import cull
from himalaya.graph.phases.plan import plan
from himalaya.graph.phases.resources import resources
from himalaya.graph.phases.schedule import schedule
from himalaya.graph.phases.validate import validate
from himalaya.graph.plan import Plan
from himalaya.graph.registry import REGISTRY, PassRegistry
from himalaya.graph.schema import PipelineDoc, load_pipeline
from himalaya.graph.state import CompileOptions, GraphState

PHASES = (condition, cull, schedule, resources, aliasing, barriers)


def compile_state(
    doc: PipelineDoc, options: CompileOptions, registry: PassRegistry = REGISTRY
) -> GraphState:
    state = validate(doc, options, registry)
    for phase in PHASES:
        state = phase(state)
    return state


def compile_plan(
    doc: PipelineDoc | str | Path,
    options: CompileOptions | None = None,
    registry: PassRegistry = REGISTRY,
) -> Plan:
    if not isinstance(doc, PipelineDoc):
        doc = load_pipeline(doc)
    return plan(compile_state(doc, options or CompileOptions(), registry))


def _freeze(value: Any) -> Any:
    if isinstance(value, dict):
        return tuple(sorted((k, _freeze(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    return value


@dataclass
class PlanCache:
    """Compiled plans by (pipeline content, features, viewport, structural params, device).

    Non-structural parameter changes do not enter the key: they update uniforms only.
    """

    registry: PassRegistry = REGISTRY
    _plans: dict[tuple, tuple[GraphState, Plan]] = field(default_factory=dict)
    hits: int = 0
    misses: int = 0
    # least recently used plans go first: a viewer compiles one for every window size it
    # is dragged through and every saved edit, and a session must not keep them all
    capacity: int = 8

    def key(self, doc: PipelineDoc, options: CompileOptions) -> tuple:
        structural = []
        for name, overrides in options.overrides.items():
            p = doc.spec.passes.get(name)
            if p is None and "_" in name:  # a copy of a repeated pass: NAME_INDEX
                template = doc.spec.passes.get(name.rsplit("_", 1)[0])
                p = template if template is not None and template.repeat else None
            cls = self.registry.get(p.type) if p else None
            fields = cls.Params.structural_fields() if cls else ()
            chosen = {k: v for k, v in overrides.items() if k in fields}
            if chosen:
                structural.append((name, _freeze(chosen)))
        return (
            doc.content_hash,
            options.features,
            options.viewport,
            options.async_compute,
            options.present,
            tuple(sorted(structural)),
            _freeze(dict(options.settings)),
            # `--set settings.NAME=VALUE` arrives as overrides of a pass called "settings"
            _freeze(dict(options.overrides.get("settings", {})))
            if "settings" not in doc.spec.passes else (),
            options.random_order_seed,
            tuple(sorted((n, s.key) for n, s in options.stored.items())),
            # every parameter of every pass enters a persistent image's content key
            _freeze({k: dict(v) for k, v in options.overrides.items()})
            if doc.spec.persistent else (),
        )

    def get(self, doc: PipelineDoc, options: CompileOptions) -> Plan:
        key = self.key(doc, options)
        hit = self._plans.pop(key, None)
        if hit is not None:
            self.hits += 1
            self._plans[key] = hit  # insertion order is use order
            return hit[1]
        self.misses += 1
        state = compile_state(doc, options, self.registry)
        result = plan(state)
        self._plans[key] = (state, result)
        while len(self._plans) > max(1, self.capacity):
            del self._plans[next(iter(self._plans))]
        return result

    def state_for(self, doc: PipelineDoc, options: CompileOptions) -> GraphState:
        self.get(doc, options)
        return self._plans[self.key(doc, options)][0]

    def clear(self) -> None:
        self._plans.clear()
