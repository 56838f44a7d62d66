"""The four images of an image-based light, their formats and their bindless entries."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from himalaya.rhi import vk
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.handles import ImageHandle
from himalaya.scene.ibl.params import BakeParams

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

IMAGE_NAMES = ("environment", "irradiance", "prefiltered", "brdf_lut")

_USAGE = (
    vk.VK_IMAGE_USAGE_STORAGE_BIT
    | vk.VK_IMAGE_USAGE_SAMPLED_BIT
    | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
    | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
)


def image_descs(params: BakeParams) -> dict[str, ImageDesc]:
    n = params.cube_size
    return {
        "environment": ImageDesc(
            "rgba16f", n, n, mips=params.environment_mips, layers=6, cube=True, usage=_USAGE
        ),
        "irradiance": ImageDesc(
            "rgba16f", params.irradiance_size, params.irradiance_size, layers=6, cube=True,
            usage=_USAGE,
        ),
        "prefiltered": ImageDesc(
            "rgba16f", n, n, mips=params.specular_mips, layers=6, cube=True, usage=_USAGE
        ),
        "brdf_lut": ImageDesc("rg16f", params.lut_size, params.lut_size, usage=_USAGE),
    }


def create_images(ctx: Context, params: BakeParams, label: str) -> dict[str, ImageHandle]:
    handles: dict[str, ImageHandle] = {}
    try:
        for name, desc in image_descs(params).items():
            handles[name] = ctx.resources.create_image(f"ibl.{label}.{name}", desc)
    except Exception:
        for handle in handles.values():
            ctx.resources.destroy(handle)
        raise
    return handles


@dataclass
class IBL:
    """A baked image-based light; every image is in SHADER_READ_ONLY_OPTIMAL.

    - ``environment``: rgba16f cube with the full mip chain (the skybox; radiance).
    - ``irradiance``: rgba16f cube of irradiance / pi, i.e. the radiance a white
      Lambertian surface with that normal reflects: multiply by the diffuse albedo.
    - ``prefiltered``: rgba16f cube, ``prefiltered_mips`` mips; mip m is the GGX lobe of
      perceptual roughness m / (prefiltered_mips - 1) with N = V = R, mip 0 the mirror
      (the environment itself): sample at lod = roughness * (prefiltered_mips - 1).
    - ``brdf_lut``: rg16f, u = N.V, v = perceptual roughness (texel centres at
      (i + 0.5) / size, sample with linear clamp); specular = f0 * A + f90 * B with
      (A, B) = lut.rg, and A + B the directional albedo for energy compensation.

    The ``*_index`` fields are the bindless indices (set 1: cubemaps for the cubes,
    textures for the LUT), registered with the linear-clamp sampler.
    """

    environment: ImageHandle
    irradiance: ImageHandle
    prefiltered: ImageHandle
    brdf_lut: ImageHandle
    environment_index: int
    irradiance_index: int
    prefiltered_index: int
    brdf_lut_index: int
    prefiltered_mips: int
    params: BakeParams
    from_cache: bool = False

    def handles(self) -> dict[str, ImageHandle]:
        return {name: getattr(self, name) for name in IMAGE_NAMES}

    def destroy(self, ctx: Context) -> None:
        """Release the bindless entries and the images (the GPU must be done with them)."""
        ctx.descriptors.release_cubemap(self.environment_index)
        ctx.descriptors.release_cubemap(self.irradiance_index)
        ctx.descriptors.release_cubemap(self.prefiltered_index)
        ctx.descriptors.release_texture(self.brdf_lut_index)
        for handle in self.handles().values():
            ctx.resources.destroy(handle)


def register(
    ctx: Context, handles: dict[str, ImageHandle], params: BakeParams, *, from_cache: bool
) -> IBL:
    """Bindless entries for images already in SHADER_READ_ONLY_OPTIMAL."""
    d = ctx.descriptors
    return IBL(
        **handles,
        environment_index=d.register_cubemap(handles["environment"], "linear_clamp"),
        irradiance_index=d.register_cubemap(handles["irradiance"], "linear_clamp"),
        prefiltered_index=d.register_cubemap(handles["prefiltered"], "linear_clamp"),
        brdf_lut_index=d.register_texture(handles["brdf_lut"], "linear_clamp"),
        prefiltered_mips=params.specular_mips,
        params=params,
        from_cache=from_cache,
    )
