"""Images that outlive plans and executors: a pipeline's ``persistent:`` resources.

Each is kept by name with the content key it was made for (see
``himalaya.graph.phases.validate.persistent_key``). While its key matches, the writers
are culled and every pipeline that reads it, or ``imports:`` it by name, binds the same
image. Between frames it rests in ``STORE_LAYOUT``. One store per context by default
(``PersistentStore.of``), so switching pipelines or rebuilding keeps the images.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from himalaya.graph.errors import GraphError
from himalaya.graph.executor.physical import usage_flags
from himalaya.graph.phases.barriers import STORE_LAYOUT
from himalaya.graph.plan import Resource
from himalaya.graph.slots import ImageSpec, Size
from himalaya.graph.state import StoredImage
from himalaya.rhi.barriers import BarrierBatch, ImageBarrier
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.handles import ImageHandle

# what every store image can do besides what its first plan asked: be sampled by any
# later reader, read back and copied into
_ALWAYS = ("SAMPLED", "TRANSFER_SRC", "TRANSFER_DST")


@dataclass
class _Entry:
    handle: ImageHandle
    desc: ImageDesc
    key: str
    valid: bool = False


def _usage(names: tuple[str, ...]) -> int:
    return usage_flags("VK_IMAGE_USAGE_", tuple(set(names) | set(_ALWAYS)))


class PersistentStore:
    def __init__(self, ctx: Any) -> None:
        self.ctx = ctx
        self._entries: dict[str, _Entry] = {}

    @classmethod
    def of(cls, ctx: Any) -> PersistentStore:
        """The context's own store (created on first use)."""
        store = getattr(ctx, "_himalaya_persistent_store", None)
        if store is None:
            store = cls(ctx)
            ctx._himalaya_persistent_store = store
        return store

    def stored(self) -> dict[str, StoredImage]:
        """The images whose contents are made, as the compiler sees them."""
        out = {}
        for name, e in self._entries.items():
            if e.valid:
                d = e.desc
                image = ImageSpec(d.format, Size.absolute(d.width, d.height), d.samples,
                                       d.layers, d.mips, d.cube)
                out[name] = StoredImage(image, e.key)
        return out

    def names(self) -> list[str]:
        return sorted(self._entries)

    def image(self, r: Resource) -> ImageHandle:
        """The store's image for plan resource ``r`` (persistent or imported): kept where
        it fits the description, made anew (resting in STORE_LAYOUT) where not."""
        assert r.format is not None
        entry = self._entries.get(r.name)
        if r.store == "stored":
            if entry is None or not entry.valid:
                raise GraphError(f"'{r.name}' is not in the persistent store any more")
            # what the plan's passes do with it (a read back after the frame is optional)
            needed = usage_flags("VK_IMAGE_USAGE_",
                                 tuple(u for u in r.usage if u != "TRANSFER_SRC"))
            missing = needed & ~entry.desc.usage
            if missing:
                raise GraphError(f"'{r.name}' was made without the usages this pipeline "
                                 f"needs ({', '.join(r.usage)}); make it again here")
            return entry.handle
        desc = ImageDesc(r.format, r.width, r.height, mips=r.mips, layers=r.layers,
                         samples=r.samples, usage=_usage(r.usage), cube=r.cube)
        if entry is not None and entry.desc == desc:
            if entry.key != r.key:
                entry.key, entry.valid = r.key, False
            return entry.handle
        if entry is not None:
            self.ctx.wait_idle()
            self.ctx.resources.destroy(entry.handle)
        handle = self.ctx.resources.create_image(f"persistent:{r.name}", desc)
        image = self.ctx.resources.image(handle)
        rest = ImageBarrier(image.vk, image.aspect, "NONE", "NONE", "ALL_COMMANDS",
                            "SHADER_SAMPLED_READ", "UNDEFINED", STORE_LAYOUT)
        self.ctx.commands.immediate(BarrierBatch([rest]).record)
        self._entries[r.name] = _Entry(handle, desc, r.key)
        return handle

    def adopt(self, name: str, handle: ImageHandle, key: str) -> None:
        """Keep an image made outside the graph (an uploaded texture, in STORE_LAYOUT) as
        persistent ``name`` for content ``key``: pipelines can then import it. The store
        owns it from now on."""
        old = self._entries.get(name)
        if old is not None and old.handle != handle:
            self.ctx.wait_idle()
            self.ctx.resources.destroy(old.handle)
        desc = self.ctx.resources.image(handle).desc
        self._entries[name] = _Entry(handle, desc, key, valid=True)

    def take(self, name: str) -> ImageHandle:
        """Hand image ``name`` over to the caller, who destroys it; the store forgets it."""
        entry = self._entries.pop(name)
        return entry.handle

    def mark_valid(self, name: str, key: str) -> None:
        """The image's contents are made for ``key`` (its producing frame has completed)."""
        entry = self._entries[name]
        entry.key, entry.valid = key, True

    def invalidate(self, name: str | None = None) -> None:
        """Make ``name`` (None: every image) again on its next use."""
        for n, e in self._entries.items():
            if name is None or n == name:
                e.valid = False

    def destroy(self) -> None:
        self.ctx.wait_idle()
        for e in self._entries.values():
            self.ctx.resources.destroy(e.handle)
        self._entries.clear()
