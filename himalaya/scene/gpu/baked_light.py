"""A bake's images in the persistent store, where the raster path imports them.

The lightmap pages become 2D arrays (a layer a page) named ``baked_irradiance``,
``baked_sh_r``, ``baked_sh_g`` and ``baked_sh_b``; the kept reflection probes one cube
array with their prefiltered mips, ``baked_probes``. RGBA16F on the GPU (a BC6H file is
decoded when the bake is read). The content key is the manifest's, so a new bake of the
scene replaces the images and nothing else does.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

from himalaya.graph.executor.store import PersistentStore
from himalaya.graph.phases.barriers import STORE_LAYOUT
from himalaya.rhi import vk
from himalaya.rhi.desc import ImageDesc
from himalaya.scene.bake_store import HALF_MAX, LIGHT_IMAGES, LoadedBake
from himalaya.scene.ibl.transfer import write_image

# the bake's light image -> its name in the store (pipelines/raster.yaml imports these)
STORE_NAMES = {name: f"baked_{name}" for name in LIGHT_IMAGES}
PROBES = "baked_probes"
_USAGE = vk.VK_IMAGE_USAGE_SAMPLED_BIT | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT


def bake_key(bake: LoadedBake) -> str:
    return hashlib.sha256(bake.manifest.model_dump_json().encode()).hexdigest()[:24]


class BakedLight:
    """Uploads ``bake`` into ``store`` (the executor's) and takes it out again on
    ``release``."""

    def __init__(self, ctx: Any, bake: LoadedBake, store: PersistentStore) -> None:
        self.ctx = ctx
        self.store = store
        self.names: list[str] = []
        key = bake_key(bake)
        size = bake.manifest.settings.page_size
        try:
            for name, stored in STORE_NAMES.items():
                pages = np.stack([page[name] for page in bake.pages])
                self._adopt(stored, ImageDesc("rgba16f", size, size, layers=len(pages),
                                              usage=_USAGE), [pages], key)
            if bake.probes:
                mips = [np.concatenate([probe[m] for probe in bake.probes])
                        for m in range(len(bake.probes[0]))]
                n = mips[0].shape[1]
                self._adopt(PROBES, ImageDesc("rgba16f", n, n, mips=len(mips),
                                              layers=mips[0].shape[0], usage=_USAGE,
                                              cube=True), mips, key)
        except BaseException:
            self.release()
            raise

    def _adopt(self, name: str, desc: ImageDesc, levels: list[np.ndarray], key: str) -> None:
        handle = self.ctx.resources.create_image(f"bake:{name}", desc)
        try:
            # past the half range a texel would become infinite: the largest half
            # instead; a damaged file's NaN becomes no light rather than a black hole
            # that bilinear filtering spreads
            write_image(self.ctx, handle, [np.nan_to_num(np.clip(level, -HALF_MAX, HALF_MAX))
                                           for level in levels], STORE_LAYOUT)
        except BaseException:
            self.ctx.resources.destroy(handle)
            raise
        self.store.adopt(name, handle, key)  # the store owns it from here on
        self.names.append(name)

    @property
    def has_probes(self) -> bool:
        return PROBES in self.names

    def release(self) -> None:
        """Take the images out of the store and free them (the GPU must be idle)."""
        for name in self.names:
            if name in self.store.names():
                self.ctx.resources.destroy(self.store.take(name))
        self.names.clear()
