"""The images and buffers a plan describes, created on the device.

A temporal resource has two images that swap roles every frame: on a frame of parity p
the current image is ``images[p]`` and the history is ``images[1 - p]``. A per-frame
buffer (written on the host) has one mapped copy per frame in flight.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from himalaya.graph.plan import Plan, Resource
from himalaya.graph.slots import Usage
from himalaya.rhi import vk
from himalaya.rhi.barriers import BarrierBatch, ImageBarrier
from himalaya.rhi.context import Context
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.handles import BufferHandle, ImageHandle

if TYPE_CHECKING:
    from himalaya.graph.executor.store import PersistentStore


def usage_flags(prefix: str, names: tuple[str, ...]) -> int:
    """The OR of ``PREFIX + name + _BIT`` for the plan's usage names."""
    out = 0
    for n in names:
        out |= getattr(vk, f"{prefix}{n}_BIT")
    return out


@dataclass
class PhysicalResource:
    plan: Resource
    handles: tuple[ImageHandle | BufferHandle, ...]

    def handle(self, parity: int, history: bool) -> ImageHandle | BufferHandle:
        """The object of frame slot ``parity`` (the executor's frames in flight and the
        temporal parity coincide): a temporal image's current or history image, a
        per-frame buffer's copy of that slot."""
        if len(self.handles) == 1:
            return self.handles[0]
        return self.handles[1 - parity if history else parity]


class PhysicalResources:
    def __init__(self, ctx: Context, plan: Plan, store: PersistentStore | None = None) -> None:
        self.ctx = ctx
        self.by_name: dict[str, PhysicalResource] = {}
        self._borrowed: set[str] = set()  # the store's images: it keeps them
        for r in plan.resources:
            if r.store:
                if store is None:
                    raise ValueError(f"'{r.name}' is persistent: the executor needs a store")
                self.by_name[r.name] = PhysicalResource(r, (store.image(r),))
                self._borrowed.add(r.name)
        for group in plan.memory.groups:
            members = [plan.resource(n) for n in group]
            handles = ctx.resources.create_aliased_images(
                [(r.name, self._image_desc(r, ())) for r in members])
            for r, h in zip(members, handles, strict=True):
                self.by_name[r.name] = PhysicalResource(r, (h,))
        for r in plan.resources:
            if (r.lifetime == "imported" and not r.store) or r.name in self.by_name:
                continue
            count = {"temporal": 2, "per_frame": ctx.frames_in_flight}.get(r.lifetime, 1)
            families: tuple[int, ...] = ()
            if r.sharing == "concurrent":
                families = tuple(sorted({q.family for q in ctx.queues.values()}))
            handles: list[ImageHandle | BufferHandle] = []
            for i in range(count):
                name = f"{r.name}[{i}]" if count > 1 else r.name
                if r.type == "image":
                    handles.append(ctx.resources.create_image(name, self._image_desc(r, families)))
                else:
                    # any buffer can be read back (Executor.readback), as any image can
                    usage = (usage_flags("VK_BUFFER_USAGE_", r.usage)
                             | vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT)
                    memory = "upload" if r.lifetime == "per_frame" else "device"
                    handles.append(ctx.resources.create_buffer(
                        name, r.bytes, usage, memory, queue_families=families))
            self.by_name[r.name] = PhysicalResource(r, tuple(handles))
        self._prime(plan)

    @staticmethod
    def _image_desc(r: Resource, families: tuple[int, ...]) -> ImageDesc:
        assert r.format is not None
        return ImageDesc(
            r.format, r.width, r.height, mips=r.mips, layers=r.layers, samples=r.samples,
            usage=usage_flags("VK_IMAGE_USAGE_", r.usage), queue_families=families, cube=r.cube,
        )

    def __getitem__(self, name: str) -> PhysicalResource:
        return self.by_name[name]

    def bind_import(self, resource: Resource, handle: ImageHandle) -> None:
        """The image an imported resource (the swapchain's) is this frame; its owner
        keeps it, so ``destroy`` leaves it alone."""
        self.by_name[resource.name] = PhysicalResource(resource, (handle,))

    def _prime(self, plan: Plan) -> None:
        """Put every image where frame 0 expects it, clearing temporal ones.

        The plan's barriers describe a frame in steady state: each image enters a frame in
        the layout its role had at the end of the previous one (``entry_layouts``).
        Before the first frame the images are UNDEFINED, and a history must read as zero.
        """
        jobs = []
        for phys in self.by_name.values():
            r = phys.plan
            if r.type != "image" or r.store:
                continue  # the store made its images ready
            temporal = r.lifetime == "temporal"
            # an image used in pieces enters the frame with a layout per piece
            pieces = [(p.entry_layouts, {"base_mip": p.mips[0], "mip_count": p.mips[1],
                                         "base_layer": p.layers[0], "layer_count": p.layers[1]})
                      for p in r.pieces] or [(r.entry_layouts, {})]
            for history in ((False, True) if temporal else (False,)):
                img = self.ctx.resources.get(phys.handle(0, history))  # frame 0: parity 0
                for entry, sub in pieces:
                    layout = entry[1 if history else 0]
                    if temporal or layout not in (None, "UNDEFINED"):
                        jobs.append((img, temporal, layout, sub))
        if not jobs:
            return

        def record(cmd) -> None:
            to_dst = [ImageBarrier(img.vk, img.aspect, "NONE", "NONE", "CLEAR", "TRANSFER_WRITE",
                                   "UNDEFINED", "TRANSFER_DST_OPTIMAL", **sub)
                      for img, clear, _, sub in jobs if clear]
            BarrierBatch(to_dst).record(cmd)
            for img, clear, _, sub in jobs:
                if clear:
                    _clear(cmd, img, sub)
            after = []
            for img, clear, layout, sub in jobs:
                old = "TRANSFER_DST_OPTIMAL" if clear else "UNDEFINED"
                new = layout if layout not in (None, "UNDEFINED") else old
                if new != old:
                    after.append(ImageBarrier(img.vk, img.aspect, "CLEAR" if clear else "NONE",
                                              "TRANSFER_WRITE" if clear else "NONE",
                                              "ALL_COMMANDS", ["MEMORY_READ", "MEMORY_WRITE"],
                                              old, new, **sub))
            BarrierBatch(after).record(cmd)

        self.ctx.commands.immediate(record)

    def destroy(self) -> None:
        for name, phys in self.by_name.items():
            if phys.plan.lifetime == "imported" or name in self._borrowed:
                continue  # its owner (the swapchain, the store) destroys it
            for h in phys.handles:
                self.ctx.resources.destroy(h)
        self.by_name.clear()


def _clear(cmd, image, sub: dict[str, int]) -> None:
    rng = vk.VkImageSubresourceRange(
        aspectMask=image.aspect, baseMipLevel=sub.get("base_mip", 0),
        levelCount=sub.get("mip_count", vk.VK_REMAINING_MIP_LEVELS),
        baseArrayLayer=sub.get("base_layer", 0),
        layerCount=sub.get("layer_count", vk.VK_REMAINING_ARRAY_LAYERS),
    )
    if image.aspect & vk.VK_IMAGE_ASPECT_DEPTH_BIT:
        value = vk.VkClearDepthStencilValue(depth=0.0, stencil=0)
        vk.vkCmdClearDepthStencilImage(cmd, image.vk, vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                                       value, 1, [rng])
    else:
        value = vk.VkClearColorValue(float32=[0.0, 0.0, 0.0, 0.0])
        vk.vkCmdClearColorImage(cmd, image.vk, vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                                value, 1, [rng])


def host_buffers(
    ctx: Context, plan: Plan, nodes: Mapping[str, Any], phys: PhysicalResources, frames: int
) -> dict[str, list[dict[str, Any]]]:
    """pass -> frame slot -> host_uniform slot -> the mapped bytes of that slot's copy."""
    out: dict[str, list[dict[str, Any]]] = {}
    for planned in plan.passes:
        slots = {s.name: s for s in nodes[planned.name].slots}
        host = [ps for ps in planned.slots
                if ps.resource is not None and ps.slot in slots
                and slots[ps.slot].usage is Usage.HOST_WRITE]
        if not host:
            continue
        out[planned.name] = [
            {ps.slot: _mapped(ctx, phys[ps.resource].handle(i, False)) for ps in host}
            for i in range(frames)]
    return out


def _mapped(ctx: Context, handle: Any) -> Any:
    buf = ctx.resources.buffer(handle)
    assert buf.mapped is not None, "a per-frame buffer lives in host-visible memory"
    return buf.mapped
