"""A plan as text for a person, JSON for tools, and Graphviz DOT for a picture."""

from __future__ import annotations

import json

from himalaya.graph.plan import Plan, PlannedSlot


def to_json(plan: Plan) -> str:
    return json.dumps(plan.to_dict(), indent=2)


def to_text(plan: Plan) -> str:
    w, h = plan.viewport
    lines = [f"pipeline {plan.pipeline}  ({plan.file}, viewport {w}x{h})"]
    lines.append(f"features: {', '.join(plan.features) or 'none'}")
    lines.append("")
    lines.append(f"passes ({len(plan.passes)} kept, {len(plan.culled)} culled):")
    for level, names in enumerate(plan.levels):
        batch = [b for b in plan.barriers if b.level == level]
        lines.append(f"  level {level}  ({len(batch)} barriers in this level's batch)")
        for name in names:
            p = plan.pass_(name)
            wiring = ", ".join(
                f"{s.slot}={s.resource}{'.history' if s.history else ''}{_range(s)}"
                for s in p.slots if s.resource
            )
            lines.append(f"    {p.name:<20} {p.type:<16} {p.queue:<14} {wiring}")
    if plan.culled:
        lines.append("")
        lines.append("culled:")
        lines.extend(f"  {c.name:<20} {c.type:<16} {c.reason}" for c in plan.culled)
    lines.append("")
    lines.append("resources:")
    for r in plan.resources:
        if r.type == "image":
            extra = f"{r.format} {r.width}x{r.height} ({r.size})"
            if r.samples > 1:
                extra += f" x{r.samples} samples"
            if r.layers > 1:
                extra += f" {r.layers} layers"
            if r.mips > 1:
                extra += f" {r.mips} mips"
            if r.alias_group is not None:
                extra += f" (memory shared: group {r.alias_group})"
        else:
            extra = f"buffer {r.bytes} B ({r.size})"
        lines.append(f"  {r.name:<20} {r.lifetime:<10} {extra}")
    m = plan.memory
    lines.append(f"image memory: {m.image_bytes / 2**20:.1f} MiB, "
                 f"{m.image_bytes_aliased / 2**20:.1f} MiB with aliasing"
                 + "".join(f"; group {i}: {', '.join(g)}" for i, g in enumerate(m.groups)))
    lines.append("")
    lines.append(f"barriers ({len(plan.barriers)}):")
    lines.extend(f"  L{b.level if b.level >= 0 else 'end'} {b.describe()}" for b in plan.barriers)
    if len({s.queue for s in plan.segments}) > 1:
        lines.append("")
        lines.append("submissions:")
        for s in plan.segments:
            waits = ", ".join(f"{w.queue}#{w.segment}" for w in s.waits) or "-"
            lines.append(f"  #{s.index} {s.queue:<14} levels {list(s.levels)} waits {waits}")
    return "\n".join(lines)


def _q(s: str) -> str:
    return '"' + s.replace('"', '\\"') + '"'


NL = "\\n"  # a line break inside a DOT label


def _range(s: PlannedSlot) -> str:
    """The ``@`` suffix a pipeline file would write for the slot's subresources."""
    parts = []
    for name, span in (("mip", s.mips), ("layer", s.layers)):
        if span is not None:
            base, count = span
            parts.append(f"{name}{base}" if count == 1 else f"{name}s{base}-{base + count - 1}")
    return "@" + ",".join(parts) if parts else ""


def to_dot(plan: Plan) -> str:
    out = [f"digraph {_q(plan.pipeline)} {{", "  rankdir=LR;", '  node [fontname="Helvetica"];']
    for p in plan.passes:
        color = "lightblue" if p.queue == "graphics" else "palegreen"
        out.append(
            f"  {_q('pass:' + p.name)} [shape=box, style=filled, fillcolor={color}, "
            f"label={_q(p.name + NL + f'{p.type} (L{p.level})')}];"
        )
    for c in plan.culled:
        out.append(
            f"  {_q('pass:' + c.name)} [shape=box, style=\"filled,dashed\", fillcolor=grey90, "
            f"fontcolor=grey50, label={_q(c.name + NL + c.type + NL + 'culled: ' + c.reason)}];"
        )
    for r in plan.resources:
        label = f"{r.name}{NL}{r.format or 'buffer'} ({r.lifetime})"
        out.append(f"  {_q('res:' + r.name)} [shape=ellipse, label={_q(label)}];")
    for p in plan.passes:
        for s in p.slots:
            if s.resource is None:
                continue
            res, pas = _q("res:" + s.resource), _q("pass:" + p.name)
            r = plan.resource(s.resource)
            if p.name in r.writers and not s.history:
                out.append(f"  {pas} -> {res} [label={_q(s.slot)}];")
            else:
                style = ", style=dashed" if s.history else ""
                out.append(f"  {res} -> {pas} [label={_q(s.slot)}{style}];")
    out.append("}")
    return "\n".join(out)
