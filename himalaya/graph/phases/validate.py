"""Phase 1: load and validate. Every error names the file, the line and the field."""

from __future__ import annotations

import difflib
import hashlib
import json
from dataclasses import replace
from typing import Any

from pydantic import ValidationError

from himalaya.graph.errors import GraphError, GraphErrors
from himalaya.graph.expr import ExpressionError, parse_when
from himalaya.graph.phases.condition import switched_off
from himalaya.graph.phases.declarations import declare_resources
from himalaya.graph.registry import REGISTRY, PassRegistry
from himalaya.graph.repeat import expand
from himalaya.graph.schema import (
    MAX_IMAGE_SIZE,
    KnownSettings,
    PipelineDoc,
    split_wiring,
)
from himalaya.graph.slots import ImageSpec, Usage, mip_count
from himalaya.graph.state import CompileOptions, Extent, GraphState, Node, ResourceDecl, Use
from himalaya.graph.subresources import Selection, resolve


def _suggest(name: str, options: list[str]) -> str:
    close = difflib.get_close_matches(name, options, n=1)
    hint = f" Did you mean '{close[0]}'?" if close else ""
    return f"{hint} (known: {', '.join(options) or 'none'})"


def validate(
    doc: PipelineDoc, options: CompileOptions, registry: PassRegistry = REGISTRY
) -> GraphState:
    # `--set settings.NAME=VALUE` arrives as overrides of a pass called "settings"
    from_cli = (options.overrides.get("settings", {})
                if "settings" not in doc.spec.passes else {})
    settings = {**doc.spec.settings, **options.settings, **from_cli}
    errors: list[GraphError] = []
    nodes: list[Node] = []
    _check_settings(doc, settings, errors)
    if errors:
        raise GraphErrors(errors)
    doc = expand(doc, settings)  # repeated passes, one per index (himalaya.graph.repeat)
    spec = doc.spec

    for name in options.overrides:
        if name not in spec.passes and not (name == "settings" and from_cli):
            errors.append(doc.error(("passes",), f"parameter override for unknown pass '{name}'"))

    for index, (name, p) in enumerate(spec.passes.items()):
        base = ("passes", name)
        cls = registry.get(p.type)
        if cls is None:
            errors.append(
                doc.error((*base, "type"), f"unknown pass type '{p.type}'."
                          + _suggest(p.type, registry.names()))
            )
            continue
        merged = {**p.params, **options.overrides.get(name, {})}
        try:
            params = cls.Params.model_validate(merged)
        except ValidationError as exc:
            for err in exc.errors():
                loc = (*base, "params", *(str(x) for x in err["loc"]))
                msg = err["msg"].removeprefix("Value error, ")
                if err["type"] == "extra_forbidden":
                    fields = ", ".join(cls.Params.model_fields) or "none"
                    msg = f"unknown parameter '{err['loc'][-1]}' (parameters: {fields})"
                errors.append(doc.error(loc, f"{msg} (pass type {p.type})"))
            continue
        slots = {s.name: s for s in cls.declare(params, settings)}
        if cls.uniform_params and "params" in slots:
            errors.append(doc.error(base, f"pass type '{p.type}' declares a slot 'params', "
                                    "the name of its uniform Params block"))
            continue
        uses: list[Use] = []
        for section, wiring in (("reads", p.reads), ("writes", p.writes)):
            for slot_name, wired in wiring.items():
                loc = (*base, section, slot_name)
                slot = slots.get(slot_name)
                if slot is None:
                    errors.append(doc.error(
                        loc, f"pass type '{p.type}' has no slot '{slot_name}'."
                        + _suggest(slot_name, [s for s in slots if not slots[s].internal])))
                    continue
                if slot.internal:
                    errors.append(doc.error(
                        loc, f"slot '{slot_name}' is internal to pass type '{p.type}' (its "
                        "own scratch): the graph creates it; leave it out of the file"))
                    continue
                try:
                    resource, history, selection = split_wiring(wired)
                except ValueError as exc:
                    errors.append(doc.error(loc, str(exc)))
                    continue
                history = history or slot.history
                selection = selection.within(Selection(slot.mips, slot.layers))
                if section == "reads" and slot.writes:
                    errors.append(doc.error(
                        loc,
                        f"slot '{slot_name}' ({slot.usage.value}) writes; wire it under writes:"))
                    continue
                if section == "writes" and not slot.writes:
                    errors.append(doc.error(
                        loc, f"slot '{slot_name}' ({slot.usage.value}) only reads; "
                        "wire it under reads:"))
                    continue
                if section == "writes" and history:
                    errors.append(doc.error(loc, "a history (previous frame) cannot be written"))
                    continue
                uses.append(Use(name, slot, resource, history, loc, selection))
        for slot in slots.values():
            if slot.internal:
                if not slot.writes or (slot.image is None and slot.buffer is None):
                    errors.append(doc.error(base, f"internal slot '{slot.name}' of pass type "
                                            f"'{p.type}' must write and describe its image "
                                            "or buffer"))
                    continue
                uses.append(Use(name, slot, internal_resource(name, slot.name), False, base))
        wired = set(p.reads) | set(p.writes)
        for slot in slots.values():
            if slot.name not in wired and not slot.optional and not slot.internal:
                direction = "output" if slot.writes else "input"
                errors.append(doc.error(
                    base, f"required {direction} slot '{slot.name}' ({slot.usage.value}) of "
                    f"pass '{name}' (type {p.type}) is not wired"))
        when = None
        if p.when is not None:
            try:
                when = parse_when(p.when, settings)
            except ExpressionError as exc:
                errors.append(doc.error((*base, "when"), str(exc)))
        nodes.append(Node(
            name, p.type, cls, params, tuple(uses), tuple(slots.values()), index, when, p.queue
        ))

    if errors:
        raise GraphErrors(errors)
    absent = unneeded_absent_imports(doc, nodes, options.features, settings,
                                     set(options.stored))
    if absent:  # nothing that runs needs them: the uses go, the passes lose those slots
        nodes = [replace(n, uses=tuple(u for u in n.uses if u.resource not in absent))
                 for n in nodes]
    decls = declare_resources(doc, nodes, errors, options, absent)
    _declare_persistent(doc, nodes, decls, settings, options, errors)
    extents = _extents(doc, decls, options.viewport, errors)
    nodes = [_with_subranges(doc, n, decls, extents, errors) for n in nodes]
    # an image whose extent was refused has no subresources to tell its pieces apart: its
    # one error stands for it
    unsized = {name for name, d in decls.items() if d.image is not None and name not in extents}
    for n in nodes:
        _check_same_resource_twice(doc, n.name, tuple(u for u in n.uses
                                                      if u.resource not in unsized), errors)
    _check_resolves(doc, nodes, decls, errors)
    for i, out in enumerate(spec.outputs):
        if out not in decls:
            errors.append(doc.error(("outputs", i), f"output '{out}' is not written by any pass"))
    if errors:
        raise GraphErrors(errors)
    return GraphState(doc, options, settings, nodes=tuple(nodes), decls=decls, extents=extents)


def unneeded_absent_imports(doc: PipelineDoc, nodes: list[Node], features: frozenset[str],
                            settings: dict[str, Any], stored: set[str]) -> set[str]:
    """The imports the store lacks that no pass needs: each use of one is an optional
    slot, or belongs to a pass its ``requires`` or ``when:`` turns off (a raster pipeline
    that reads a bake when the scene has one). Any other missing import is an error."""
    by_name = {n.name: n for n in nodes}
    absent = set()
    for rname in doc.spec.imports:
        if rname in stored:
            continue
        uses = [u for n in nodes for u in n.uses if u.resource == rname]
        if all(u.slot.optional or switched_off(by_name[u.pass_name], features, settings)
               for u in uses):
            absent.add(rname)
    return absent


def _check_settings(doc: PipelineDoc, settings: dict[str, Any], errors: list[GraphError]) -> None:
    """The settings passes read have types and ranges (msaa 1, 2, 4 or 8, ...): a wrong
    one is refused here, naming its line, rather than truncated or crashing a pass."""
    try:
        KnownSettings.model_validate(settings)
    except ValidationError as exc:
        for err in exc.errors():
            name = str(err["loc"][0]) if err["loc"] else "settings"
            where = "" if name in doc.spec.settings else " (given on the command line)"
            errors.append(doc.error(("settings", name),
                                    f"{err['msg']}, not {err.get('input')!r}{where}"))


def internal_resource(pass_name: str, slot: str) -> str:
    """The graph's name of a pass's internal slot: no file can name it (':' is not allowed
    in resource names there)."""
    return f"{pass_name}:{slot}"


def _check_same_resource_twice(
    doc: PipelineDoc, name: str, uses: tuple[Use, ...], errors: list[GraphError]
) -> None:
    """Two slots of one pass may share an image only where at most one of them writes or
    their subresources do not overlap (a downsample reads mip i and writes mip i+1)."""
    for i, u in enumerate(uses):
        for other in uses[:i]:
            if other.resource != u.resource or other.history != u.history:
                continue
            if not (u.writes or other.writes):
                continue
            if u.sub is not None and other.sub is not None and not u.sub.overlaps(other.sub):
                continue
            where = f" ({u.sub.describe()})" if u.sub is not None else ""
            errors.append(doc.error(
                u.loc, f"pass '{name}' both reads and writes '{u.resource}'{where} through "
                f"slots '{other.slot.name}' and '{u.slot.name}'; write a new resource, "
                "another subresource, or use one read-write slot"))
            break


def persistent_key(
    name: str, image: ImageSpec, settings: dict[str, Any], key: list[str], nodes: list[Node]
) -> str:
    """What a persistent image's content depends on: its description, the settings the
    file names and every parameter of the passes that write it."""
    h = hashlib.blake2b(digest_size=12)
    parts: list[Any] = [name, repr(image), [(k, settings.get(k)) for k in key]]
    for n in nodes:
        if any(u.resource == name and u.writes for u in n.uses):
            parts.append((n.name, n.type_name, n.params.model_dump(mode="json")))
    h.update(json.dumps(parts, sort_keys=True, default=str).encode())
    return h.hexdigest()


def _declare_persistent(
    doc: PipelineDoc, nodes: list[Node], decls: dict[str, ResourceDecl],
    settings: dict[str, Any], options: CompileOptions, errors: list[GraphError],
) -> None:
    for rname, spec in doc.spec.persistent.items():
        loc: tuple[str | int, ...] = ("persistent", rname)
        decl = decls.get(rname)
        if rname in doc.spec.imports:
            errors.append(doc.error(loc, f"'{rname}' is both imported and made here"))
            continue
        if decl is None:
            errors.append(doc.error(loc, f"persistent '{rname}' is not written by any pass; "
                                    "to read one another pipeline made, list it under "
                                    "imports:"))
            continue
        if decl.image is None:
            errors.append(doc.error(loc, f"persistent '{rname}' is a buffer: persistent "
                                    "resources are images"))
            continue
        unknown = [k for k in spec.key if k not in settings]
        if unknown:
            errors.append(doc.error((*loc, "key"), f"unknown setting '{unknown[0]}' in the "
                                    f"key (settings: {', '.join(settings) or 'none'})"))
            continue
        key = persistent_key(rname, decl.image, settings, spec.key, nodes)
        # what the file imports is content too: another equirect makes another bake
        inputs = sorted((n, options.stored[n].key) for n in doc.spec.imports
                        if n in options.stored)
        if inputs:
            key = hashlib.blake2b(f"{key}{inputs}".encode(), digest_size=12).hexdigest()
        stored = options.stored.get(rname)
        up_to_date = stored is not None and stored.key == key
        decls[rname] = replace(decl, store="stored" if up_to_date else "persistent", key=key)


def _extents(
    doc: PipelineDoc, decls: dict[str, ResourceDecl], viewport: tuple[int, int],
    errors: list[GraphError],
) -> dict[str, Extent]:
    """Every image's size, mips and layers at ``viewport``, following sizes relative to
    other images (``{of: hdr}``) in dependency order."""
    out: dict[str, Extent] = {}
    visiting: list[str] = []

    def loc(name: str) -> tuple[str | int, ...]:
        spec = doc.spec.resources.get(name)
        if spec is not None and spec.size is not None:
            return ("resources", name, "size")
        return ("resources", name) if spec is not None else ("passes", decls[name].creator)

    def extent(name: str) -> Extent | None:
        if name in out:
            return out[name]
        img = decls[name].image
        assert img is not None
        base: tuple[int, int] | None = None
        follows = img.size.is_relative
        if img.size.of is not None:
            of = img.size.of
            if of in visiting:
                chain = " -> ".join([*visiting[visiting.index(of):], of])
                errors.append(doc.error(loc(name), f"image sizes refer to each other: {chain}"))
                return None
            ref = decls.get(of)
            if ref is None or ref.image is None:
                what = "a buffer" if ref is not None else "not a resource of this pipeline"
                errors.append(doc.error(
                    loc(name), f"the size of '{name}' is relative to '{of}', which is {what}"))
                return None
            visiting.append(name)
            base_extent = extent(of)
            visiting.pop()
            if base_extent is None:
                return None
            base = (base_extent.width, base_extent.height)
            follows = base_extent.viewport_relative
        w, h = img.size.resolve(viewport, base)
        if max(w, h) > MAX_IMAGE_SIZE:
            errors.append(doc.error(loc(name), f"'{name}' would be {w}x{h} at this viewport; "
                                    f"images are at most {MAX_IMAGE_SIZE} on a side"))
            return None
        mips = mip_count(img.mips, w, h)
        if mips > max(w, h).bit_length():
            errors.append(doc.error(loc(name), f"'{name}' asks for {mips} mips but is {w}x{h}, "
                                    f"which has {max(w, h).bit_length()}"))
            return None
        if img.cube and (img.layers % 6 or (w, h) != (w, w)):
            errors.append(doc.error(loc(name), f"cube image '{name}' needs square faces and "
                                    f"a multiple of 6 layers, not {w}x{h} with {img.layers}"))
            return None
        out[name] = Extent(w, h, mips, img.layers, follows)
        return out[name]

    for name, decl in decls.items():
        if decl.image is not None:
            extent(name)
    return out


def _with_subranges(
    doc: PipelineDoc, node: Node, decls: dict[str, ResourceDecl], extents: dict[str, Extent],
    errors: list[GraphError],
) -> Node:
    uses = []
    for u in node.uses:
        ext = extents.get(u.resource)
        if ext is None:
            decl = decls.get(u.resource)
            if decl is not None and decl.type == "buffer" and not u.selection.whole:
                errors.append(doc.error(
                    u.loc, f"'{u.resource}' is a buffer: it has no mips or layers to select"))
            uses.append(u)
            continue
        if u.selection.whole:
            sub = ext.whole  # the shared object: State.atoms knows it at a glance
        else:
            try:
                sub = resolve(u.selection, ext.mips, ext.layers)
            except ValueError as exc:
                errors.append(doc.error(u.loc, f"'{u.resource}': {exc}"))
                uses.append(u)
                continue
            if sub == ext.whole:
                sub = ext.whole
        # the constructor, not dataclasses.replace: this runs for every use of every compile
        uses.append(Use(u.pass_name, u.slot, u.resource, u.history, u.loc, u.selection, sub))
    return Node(node.name, node.type_name, node.cls, node.params, tuple(uses), node.slots,
                node.index, node.when, node.queue_pref)


def _check_resolves(
    doc: PipelineDoc, nodes: list[Node], decls: dict[str, ResourceDecl], errors: list[GraphError]
) -> None:
    for n in nodes:
        by_slot = {u.slot.name: u for u in n.uses}
        for u in n.uses:
            if u.slot.usage is not Usage.RESOLVE or u.slot.resolve_of is None:
                continue
            src = by_slot.get(u.slot.resolve_of)
            target, source = decls.get(u.resource), decls.get(src.resource) if src else None
            if src is None or target is None or source is None:
                continue
            assert target.image is not None and source.image is not None
            if source.image.samples == 1:
                errors.append(doc.error(
                    u.loc, f"slot '{u.slot.name}' resolves '{source.name}', which is not "
                    "multisampled; drop the resolve or raise the samples"))
            elif source.image.format != target.image.format:
                errors.append(doc.error(
                    u.loc, f"format mismatch: resolve of {source.image.format} "
                    f"'{source.name}' into {target.image.format} '{target.name}'"))
