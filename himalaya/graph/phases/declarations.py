"""Phase 1, the resources: each graph resource's description, from the pass that creates
it (or the store, for an import) and the file's overrides, and each use of it checked
against that description (its type, format and usage; a host-written buffer's rules)."""

from __future__ import annotations

from dataclasses import replace

from himalaya.graph.errors import GraphError
from himalaya.graph.schema import PipelineDoc, RelativeSize, ResourceSpec
from himalaya.graph.slots import FULL_MIPS, ImageSpec, Size, Usage
from himalaya.graph.state import CompileOptions, Node, ResourceDecl, Use
from himalaya.rhi.formats import FORMATS, UnknownFormatError, format_info


def _apply_overrides(desc: ImageSpec, o: ResourceSpec) -> ImageSpec:
    size = desc.size
    if o.size is not None:
        if isinstance(o.size, RelativeSize):
            size = Size.of_resource(o.size.of, o.size.scale)
        elif o.size == "viewport":
            size = Size.relative(1.0)
        elif o.size == "half":
            size = Size.relative(0.5)
        elif o.size == "quarter":
            size = Size.relative(0.25)
        elif isinstance(o.size, tuple):
            size = Size.absolute(*o.size)
        else:
            size = Size.relative(float(o.size))
    return replace(
        desc,
        format=o.format or desc.format,
        size=size,
        samples=o.samples or desc.samples,
        layers=o.layers or desc.layers,
        mips=FULL_MIPS if o.mips == "full" else o.mips or desc.mips,
        cube=desc.cube if o.cube is None else o.cube,
    )


def declare_resources(
    doc: PipelineDoc, nodes: list[Node], errors: list[GraphError], options: CompileOptions,
    absent: set[str] = frozenset(),  # type: ignore[assignment]
) -> dict[str, ResourceDecl]:
    """``absent``: imports the store lacks and nothing that runs needs (left undeclared)."""
    by_resource: dict[str, list[Use]] = {}
    for n in nodes:
        for u in n.uses:
            by_resource.setdefault(u.resource, []).append(u)
    for rname in doc.spec.resources:
        if rname not in by_resource:
            errors.append(doc.error(("resources", rname), f"no pass uses resource '{rname}'"))

    decls: dict[str, ResourceDecl] = {}
    for i, rname in enumerate(doc.spec.imports):
        loc: tuple[str | int, ...] = ("imports", i)
        if rname in absent:
            continue
        stored = options.stored.get(rname)
        uses = by_resource.get(rname, [])
        if stored is None:
            have = ", ".join(sorted(options.stored)) or "nothing yet"
            errors.append(doc.error(loc, f"imports '{rname}', which no pipeline has made yet "
                                    f"(the persistent store holds {have}): run the pipeline "
                                    f"that makes it first"))
            continue
        for u in uses:
            if u.writes:
                errors.append(doc.error(u.loc, f"'{rname}' is imported: pass "
                                        f"'{u.pass_name}' may read it, not write it"))
        decls[rname] = ResourceDecl(rname, "image", stored.image, None, "", "stored", stored.key)
        for u in uses:
            _check_use(doc, decls[rname], u, uses, errors)
    for rname, uses in by_resource.items():
        if rname in decls or rname in doc.spec.imports:
            continue
        writers = [u for u in uses if u.writes]
        if not writers:
            u = uses[0]
            what = "its history is read" if u.history else "it is read"
            errors.append(doc.error(
                u.loc, f"resource '{rname}' is never written: {what} by pass '{u.pass_name}' "
                "but no pass writes it"))
            continue
        described = [u for u in writers if u.slot.image or u.slot.buffer]
        creators = [u for u in described if u.creates] or described
        if not creators:
            errors.append(doc.error(
                writers[0].loc, f"no pass describes resource '{rname}' (format, size): its "
                "writers only update it"))
            continue
        creator = creators[0]
        image = creator.slot.image
        buffer = creator.slot.buffer
        override = doc.spec.resources.get(rname)
        if image is not None and override is not None:
            image = _apply_overrides(image, override)
        if image is not None:
            try:
                format_info(image.format)
            except UnknownFormatError as exc:
                loc = creator.loc
                if override is not None and override.format:
                    loc = ("resources", rname, "format")
                errors.append(doc.error(loc, str(exc.args[0])))
                continue
        host = creator.slot.usage is Usage.HOST_WRITE
        decl = ResourceDecl(rname, "image" if image else "buffer", image, buffer,
                            creator.pass_name, host=host)
        decls[rname] = decl
        if host or any(u.slot.usage is Usage.HOST_WRITE for u in uses):
            _check_host_written(doc, decl, uses, errors)
            continue
        for u in uses:
            _check_use(doc, decl, u, uses, errors)
    return decls


HOST_READS = (Usage.UNIFORM, Usage.STORAGE_BUFFER_READ)


def _check_host_written(
    doc: PipelineDoc, decl: ResourceDecl, uses: list[Use], errors: list[GraphError]
) -> None:
    """A buffer the host writes (``host_uniform``) has that one writer, and the device
    only reads it, this frame's copy: the host's write is all that orders it."""
    name = decl.name
    writer = next(u for u in uses if u.slot.usage is Usage.HOST_WRITE)
    for u in uses:
        if u is writer:
            continue
        if u.slot.usage is Usage.HOST_WRITE or u.writes:
            errors.append(doc.error(
                u.loc, f"'{name}' is written on the host by pass '{writer.pass_name}' (slot "
                f"'{writer.slot.name}'); pass '{u.pass_name}' may only read it"))
        elif u.history:
            errors.append(doc.error(
                u.loc, f"'{name}' is written on the host every frame: it has no .history "
                "(keep last frame's value in a buffer of its own)"))
        elif u.slot.usage not in HOST_READS:
            errors.append(doc.error(
                u.loc, f"slot '{u.slot.name}' ({u.slot.usage.value}) of pass '{u.pass_name}' "
                f"cannot read '{name}', a uniform block written on the host: read it as a "
                "uniform or storage buffer"))
    if name in doc.spec.outputs:
        errors.append(doc.error(("outputs", doc.spec.outputs.index(name)),
                                f"'{name}' is written on the host; it cannot be an output"))


def _check_use(
    doc: PipelineDoc, decl: ResourceDecl, u: Use, uses: list[Use], errors: list[GraphError]
) -> None:
    slot = u.slot
    rtype = slot.resource_type
    if rtype != "any" and rtype != decl.type:
        errors.append(doc.error(
            u.loc, f"slot '{slot.name}' of pass '{u.pass_name}' takes a {rtype} but "
            f"'{decl.name}' is a {decl.type} (created by '{decl.creator}')"))
        return
    if decl.image is None:
        return
    fmt = FORMATS[decl.image.format]
    where = f"'{decl.name}' is {fmt.name} (created by '{decl.creator}')"
    if slot.formats is not None and fmt.name not in slot.formats:
        errors.append(doc.error(
            u.loc, f"format mismatch: slot '{slot.name}' of pass '{u.pass_name}' accepts "
            f"{', '.join(slot.formats)} but {where}"))
    if slot.image is not None and u.pass_name != decl.creator and slot.image.format != fmt.name:
        errors.append(doc.error(
            u.loc, f"format mismatch: pass '{u.pass_name}' writes slot '{slot.name}' as "
            f"{slot.image.format} but {where}"))
    if fmt.compressed and slot.usage is not Usage.SAMPLED:
        errors.append(doc.error(
            u.loc, f"{fmt.name} is block-compressed: it can only be sampled, not used as "
            f"{slot.usage.value} (slot '{slot.name}')"))
    storage = slot.usage in (Usage.STORAGE_READ, Usage.STORAGE_WRITE, Usage.STORAGE_READ_WRITE)
    if storage and (fmt.srgb or fmt.depth):
        errors.append(doc.error(
            u.loc, f"{fmt.name} cannot be a storage image (slot '{slot.name}'); use a "
            "linear format such as rgba8 and encode in the shader"))
    if slot.usage is Usage.COLOR_ATTACHMENT and fmt.depth:
        errors.append(doc.error(u.loc, f"slot '{slot.name}' is a color attachment but {where}"))
    if slot.usage in (Usage.DEPTH_ATTACHMENT, Usage.DEPTH_READ) and not fmt.depth:
        errors.append(doc.error(u.loc, f"slot '{slot.name}' is a depth attachment but {where}"))
    if slot.usage is Usage.RESOLVE and decl.image.samples != 1:
        errors.append(doc.error(
            u.loc, f"resolve target '{decl.name}' must be single-sampled, "
            f"not {decl.image.samples} samples"))
