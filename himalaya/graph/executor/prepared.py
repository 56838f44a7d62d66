"""Everything one compiled plan needs at record time, built once per plan and parity:
push-descriptor writers, dynamic-rendering scopes and barrier batches."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from himalaya.graph.executor.physical import PhysicalResources
from himalaya.graph.plan import PARAMS_SLOT, Barrier, Plan, PlannedPass, PlannedSlot
from himalaya.graph.slots import Slot, Usage
from himalaya.graph.subresources import Subrange
from himalaya.rhi import vk
from himalaya.rhi.barriers import BarrierBatch, BufferBarrier, ImageBarrier
from himalaya.rhi.context import Context
from himalaya.rhi.pass_descriptors import PassDescriptorSet
from himalaya.rhi.rendering import ColorAttachment, DepthAttachment, RenderingScope
from himalaya.rhi.resources import Buffer, Image

QUEUE_ROLE = {"graphics": "graphics", "async_compute": "compute"}


@dataclass
class PreparedPass:
    planned: PlannedPass
    slots: dict[str, Slot]
    writer: PassDescriptorSet
    scope: RenderingScope | None
    resources: dict[str, Image | Buffer]  # wired slot -> the object bound this parity
    # wired image slot -> its subresources (mip, mips, layer, layers)
    subresources: dict[str, Subrange]


@dataclass(frozen=True)
class _Target:
    view: Any
    extent: tuple[int, int]
    layers: int


def slot_subrange(ps: PlannedSlot, image: Image) -> Subrange:
    d = image.desc
    mips = ps.mips or (0, d.mips)
    layers = ps.layers or (0, d.layers)
    return Subrange(mips[0], mips[1], layers[0], layers[1])


def slot_view(image: Image, sub: Subrange, usage: Usage, view: str = "auto") -> Any:
    """The view a slot binds: all of its range when sampled; its first mip for storage
    images and attachments, which take one mip (``rec.view`` reaches the others)."""
    whole = sub == Subrange(0, image.desc.mips, 0, image.desc.layers)
    if usage is Usage.SAMPLED:
        if view == "array" and sub.layers > 1:
            return image.subview(sub.mip, sub.mips, sub.layer, sub.layers,
                                 view_type=vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY)
        return image.view if whole else image.subview(sub.mip, sub.mips, sub.layer, sub.layers)
    if whole and sub.mips == 1 and not image.desc.cube:
        return image.view
    return image.mip_array_view(sub.mip, sub.layer, sub.layers)


def push_kinds(planned: PlannedPass) -> tuple[str, ...]:
    return tuple(s.descriptor for s in planned.slots if s.descriptor)


def prepare_pass(
    ctx: Context,
    planned: PlannedPass,
    slots: dict[str, Slot],
    phys: PhysicalResources,
    parity: int,
    default_image: Image,
    default_buffer: Buffer,
    *,
    manual_rendering: bool = False,
    params_buffer: Buffer | None = None,
) -> PreparedPass:
    writer = PassDescriptorSet(ctx, push_kinds(planned))
    wired: dict[str, Image | Buffer] = {}
    subs: dict[str, Subrange] = {}
    views: dict[str, _Target] = {}
    for ps in planned.slots:
        if ps.slot == PARAMS_SLOT and ps.resource is None:
            assert params_buffer is not None and ps.binding is not None
            writer.update(ps.binding, params_buffer)
            continue
        slot = slots[ps.slot]
        # an optional slot left unwired reads a black 1x1 image or a zeroed buffer
        obj: Any = default_buffer if slot.resource_type == "buffer" else default_image
        view = None
        if ps.resource is not None:
            obj = ctx.resources.get(phys[ps.resource].handle(parity, ps.history))
            wired[ps.slot] = obj
            if isinstance(obj, Image):
                sub = subs[ps.slot] = slot_subrange(ps, obj)
                view = slot_view(obj, sub, slot.usage, slot.view)
                w, h, _ = obj.desc.mip_size(sub.mip)
                views[ps.slot] = _Target(view, (w, h), sub.layers)
        if ps.binding is not None:
            writer.update(ps.binding, obj, sampler=ctx.resources.sampler(slot.sampler),
                          view=view)
    scope = None
    if planned.kind == "graphics" and not manual_rendering:
        scope = _scope(planned, slots, views)
    return PreparedPass(planned, slots, writer, scope, wired, subs)


def _scope(
    planned: PlannedPass, slots: dict[str, Slot], views: dict[str, _Target]
) -> RenderingScope:
    resolves = {
        slots[s.slot].resolve_of: views[s.slot]
        for s in planned.slots
        if s.slot in views and slots[s.slot].usage is Usage.RESOLVE
    }
    colors, depth, extent, layers = [], None, None, 1
    for ps in planned.slots:
        img = views.get(ps.slot)
        if img is None:
            continue
        slot = slots[ps.slot]
        if slot.usage not in (Usage.COLOR_ATTACHMENT, Usage.DEPTH_ATTACHMENT, Usage.DEPTH_READ):
            continue
        extent = extent or img.extent
        layers = img.layers
        if slot.usage is Usage.COLOR_ATTACHMENT:
            target = resolves.get(slot.name)
            colors.append(ColorAttachment(
                img.view, load=slot.load, clear=slot.clear,
                resolve_view=target.view if target is not None else None))
        elif slot.usage is Usage.DEPTH_ATTACHMENT:
            depth = DepthAttachment(img.view, load=slot.load, clear=slot.clear[0])
        else:
            depth = DepthAttachment(img.view, load="load", store="store",
                                    layout="DEPTH_READ_ONLY_OPTIMAL")
    if extent is None:
        raise ValueError(f"graphics pass '{planned.name}' has no attachment wired")
    return RenderingScope(extent[0], extent[1], colors, depth, layers=layers)


def attachment_formats(
    planned: PlannedPass, slots: dict[str, Slot], plan: Plan
) -> tuple[tuple[str, ...], str | None, int]:
    colors, depth, samples = [], None, 1
    for ps in planned.slots:
        if ps.resource is None:
            continue
        slot = slots[ps.slot]
        r = plan.resource(ps.resource)
        if slot.usage is Usage.COLOR_ATTACHMENT:
            assert r.format is not None
            colors.append(r.format)
            samples = r.samples
        elif slot.usage in (Usage.DEPTH_ATTACHMENT, Usage.DEPTH_READ):
            depth = r.format
            samples = r.samples
    return tuple(colors), depth, samples


def barrier_batch(
    ctx: Context, barriers: list[Barrier], phys: PhysicalResources, parity: int
) -> BarrierBatch:
    images, buffers = [], []
    for b in barriers:
        src_q = dst_q = None
        if b.ownership != "none":
            src_q = ctx.queues[QUEUE_ROLE[b.src_queue or "graphics"]].family
            dst_q = ctx.queues[QUEUE_ROLE[b.dst_queue or "graphics"]].family
        obj = ctx.resources.get(phys[b.resource].handle(parity, b.history))
        queues = {} if src_q is None else {"src_queue": src_q, "dst_queue": dst_q}
        stages = (b.src_stage.split("|"), b.src_access.split("|"),
                  b.dst_stage.split("|"), b.dst_access.split("|"))
        if isinstance(obj, Image):
            assert b.old_layout is not None and b.new_layout is not None
            sub: dict[str, int] = {}
            if b.mips is not None:
                sub.update(base_mip=b.mips[0], mip_count=b.mips[1])
            if b.layers is not None:
                sub.update(base_layer=b.layers[0], layer_count=b.layers[1])
            images.append(ImageBarrier(obj.vk, obj.aspect, *stages, b.old_layout, b.new_layout,
                                       **queues, **sub))
        else:
            buffers.append(BufferBarrier(obj.vk, *stages, **queues))
    return BarrierBatch(images, buffers)
