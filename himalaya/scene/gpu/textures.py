"""Material textures into the bindless set: prepared (mips, compression, cache) once per
(image, usage) pair and sampled with the glTF sampler of each texture."""

from __future__ import annotations

from himalaya.rhi.context import Context
from himalaya.rhi.desc import SamplerDesc
from himalaya.rhi.handles import ImageHandle
from himalaya.scene.scene_data import SRGB_SLOTS, SamplerInfo, SceneData


def slot_usage(slot: str) -> tuple[str, bool]:
    """(usage, srgb) of a material texture slot."""
    if slot == "normal":
        return ("normal", False)
    return ("color" if slot in SRGB_SLOTS else "data", slot in SRGB_SLOTS)


def sampler_desc(info: SamplerInfo) -> SamplerDesc:
    wrap = {"repeat": "repeat", "clamp": "clamp", "mirror": "mirror"}
    return SamplerDesc(
        min_filter=info.min_filter,
        mag_filter=info.mag_filter,
        mip_filter="nearest" if info.mip_filter == "none" else info.mip_filter,
        wrap_u=wrap[info.wrap_s],  # type: ignore[arg-type]
        wrap_v=wrap[info.wrap_t],  # type: ignore[arg-type]
        anisotropy=8.0 if info.min_filter == "linear" else 0.0,
        max_lod=0.0 if info.mip_filter == "none" else 1000.0,
    )


class SceneTextures:
    """Owns the device images and bindless entries of one scene's textures."""

    def __init__(self, *, compress: bool = True) -> None:
        self.compress = compress
        self.images: list[ImageHandle] = []
        self.bindless: list[int] = []
        self.ctx: Context | None = None

    def __call__(
        self, ctx: Context, scene: SceneData, material_textures: list[dict[str, int]]
    ) -> dict[tuple[int, str], int]:
        self.ctx = ctx
        wanted: dict[tuple[int, str, bool], list[tuple[int, str]]] = {}
        for slots in material_textures:
            for slot, tex in slots.items():
                usage, srgb = slot_usage(slot)
                wanted.setdefault((scene.textures[tex].image, usage, srgb), []).append((tex, slot))
        if not wanted:
            return {}
        from himalaya.scene.textures import prepare_textures, upload_texture

        keys = list(wanted)
        prepared = prepare_textures(
            [(scene.images[img], usage, srgb) for img, usage, srgb in keys],
            compress=self.compress,
        )
        out: dict[tuple[int, str], int] = {}
        for key, prep in zip(keys, prepared, strict=True):
            img, usage, _ = key
            handle = upload_texture(ctx, prep, scene.images[img].name or f"image{img}")
            self.images.append(handle)
            for tex, slot in wanted[key]:
                sampler = ctx.resources.sampler(sampler_desc(scene.textures[tex].sampler))
                index = ctx.descriptors.register_texture(ctx.resources.image(handle), sampler)
                self.bindless.append(index)
                out[(tex, slot)] = index
        return out

    def destroy(self) -> None:
        if self.ctx is None:
            return
        for index in self.bindless:
            self.ctx.descriptors.release_texture(index)
        for handle in self.images:
            self.ctx.resources.destroy(handle)
        self.bindless.clear()
        self.images.clear()
