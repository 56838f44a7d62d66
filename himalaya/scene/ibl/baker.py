"""IBLBaker: an equirect radiance map in, the four images of an image-based light out."""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from himalaya.rhi import vk
from himalaya.rhi.commands import upload_image
from himalaya.rhi.desc import ImageDesc
from himalaya.scene.ibl import cache
from himalaya.scene.ibl.images import IBL, IMAGE_NAMES, create_images, register
from himalaya.scene.ibl.params import BakeParams
from himalaya.scene.ibl.transfer import read_image, write_image

if TYPE_CHECKING:
    from himalaya.rhi.context import Context

log = logging.getLogger("himalaya.ibl")

# The largest finite float16: every baked image is rgba16f/rg16f.
FP16_MAX = 65504.0
# Shared GLSL the bake shaders include; part of the cache key with the shaders themselves.
_INCLUDES = ("common/brdf.glsl", "common/sampling.glsl", "ibl/cube.glsl", "ibl/vndf.glsl",
             "common/params/ibl_to_cube.glsl", "common/params/ibl_prefilter.glsl",
             "common/params/ibl_brdf_lut.glsl")
_SHADERS = ("ibl/equirect_to_cube.comp", "ibl/downsample.comp", "ibl/irradiance.comp",
            "ibl/prefilter.comp", "ibl/brdf_lut.comp")
# the bake, as a graph (its passes are himalaya.passes.ibl)
BAKE_PIPELINE = Path(__file__).resolve().parents[3] / "pipelines" / "ibl_bake.yaml"


def bake_settings(params: BakeParams, subsamples: int) -> dict[str, int]:
    """pipelines/ibl_bake.yaml's settings for ``params``."""
    return {"cube_size": params.cube_size, "env_mips": params.environment_mips,
            "specular_mips": params.specular_mips, "irradiance_size": params.irradiance_size,
            "irradiance_source_mip": params.irradiance_source_mip, "samples": params.samples,
            "lut_size": params.lut_size, "lut_samples": params.lut_samples,
            "subsamples": subsamples}
_MAX_SUBSAMPLES = 8


def sanitize_equirect(equirect: np.ndarray) -> np.ndarray:
    """(H, W, 3|4) radiance as contiguous float32 RGBA (alpha 1, input alpha ignored)
    with NaN -> 0, -inf and negative values -> 0, and +inf or anything above the float16
    range -> 65504: the bake's only clamps, since its images are float16. Every later
    step (filtering, averaging, convolution) is a weighted mean and cannot overflow."""
    data = np.asarray(equirect)
    if data.ndim != 3 or data.shape[2] not in (3, 4):
        raise ValueError(f"equirect must be (H, W, 3) or (H, W, 4), got shape {data.shape}")
    h, w = data.shape[:2]
    if h < 2 or w < 4 or w % 2:
        raise ValueError(f"equirect too small or of odd width: {w}x{h}")
    if not np.issubdtype(data.dtype, np.number) or np.issubdtype(data.dtype, np.complexfloating):
        raise ValueError(f"equirect must hold real numbers, got dtype {data.dtype}")
    # clamped in the input's own precision, so float64 beyond float32's range is no inf
    rgb = np.nan_to_num(data[..., :3], nan=0.0, posinf=FP16_MAX, neginf=0.0)
    rgba = np.ones((h, w, 4), np.float32)
    rgba[..., :3] = np.clip(rgb, 0.0, FP16_MAX)
    return rgba


def _subsamples(equirect_width: int, cube_size: int) -> int:
    """Taps per cube texel and axis so each covers about one equirect texel (a cube face
    spans a quarter of the equirect's width)."""
    return max(1, min(_MAX_SUBSAMPLES, math.ceil(equirect_width / (4 * cube_size))))


class IBLBaker:
    """Bakes on ``ctx``'s graphics queue; each bake waits for the GPU before it returns."""

    def __init__(self, ctx: Context) -> None:
        self.ctx = ctx

    def bake(
        self,
        equirect: np.ndarray,
        *,
        cube_size: int = 256,
        irradiance_size: int = 32,
        specular_mips: int = 6,
        samples: int = 256,
        lut_size: int = 128,
        lut_samples: int = 1024,
    ) -> IBL:
        """Bake ``equirect`` (H, W, 3|4 linear radiance, see himalaya.scene.environment for
        the convention) into an IBL whose images are ready to sample."""
        params = BakeParams(
            cube_size, irradiance_size, specular_mips, samples, lut_size, lut_samples
        )
        return self._bake(sanitize_equirect(equirect), params)

    def _bake(self, rgba: np.ndarray, params: BakeParams) -> IBL:
        """Run pipelines/ibl_bake.yaml once on the uploaded map: every barrier is the
        graph's; the four images it keeps (persistent) are then handed over to the IBL."""
        from himalaya.graph.executor import Executor, Job
        from himalaya.graph.executor.store import PersistentStore
        from himalaya.graph.state import CompileOptions

        ctx = self.ctx
        h, w = rgba.shape[:2]
        usage = vk.VK_IMAGE_USAGE_SAMPLED_BIT | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
        store = PersistentStore(ctx)  # this bake's own: its images go to the IBL
        source = ctx.resources.create_image("ibl.equirect", ImageDesc("rgba32f", w, h, usage=usage))
        targets: dict[str, Any] = {}
        try:
            upload_image(ctx, source, rgba, "SHADER_READ_ONLY_OPTIMAL")
            store.adopt("equirect", source, "upload")
            settings = bake_settings(params, _subsamples(w, params.cube_size))
            options = CompileOptions(viewport=(1, 1), settings=settings)
            with Executor(ctx, BAKE_PIPELINE, options, store=store) as ex:
                ex.run(Job(1, name="ibl bake"), progress=False)
            for name in IMAGE_NAMES:
                targets[name] = store.take(name)
        except Exception:
            for handle in targets.values():
                ctx.resources.destroy(handle)
            raise
        finally:
            store.destroy()
        return register(ctx, targets, params, from_cache=False)

    def bake_cached(
        self, equirect: np.ndarray, cache_dir: str | Path | None = None, **params: int
    ) -> IBL:
        """``bake`` through a disk cache keyed by the map's content, the parameters and
        the bake shaders' sources: ``cache_dir`` (default
        ``$XDG_CACHE_HOME/himalaya/ibl``) holds one file per key, written atomically and
        checked by hash on read. A hit uploads the stored images without baking; a
        missing or corrupt entry is baked and rewritten."""
        bake_params = BakeParams(**params)
        rgba = sanitize_equirect(equirect)
        store = cache.IBLCache(cache_dir)
        key = cache.cache_key(rgba, bake_params, self._shader_sources())
        images = store.load(key, bake_params)
        if images is not None:
            return self._upload(images, bake_params)
        ibl = self.bake(rgba, **bake_params.as_dict())
        try:
            baked = {
                name: read_image(self.ctx, handle, "SHADER_READ_ONLY_OPTIMAL")
                for name, handle in ibl.handles().items()
            }
            store.store(key, bake_params, baked)
        except OSError as exc:  # an unwritable cache costs the next run a bake, nothing more
            log.warning("IBL cache: could not store %s: %s", key, exc)
        return ibl

    def _upload(self, images: dict[str, list[np.ndarray]], params: BakeParams) -> IBL:
        ctx = self.ctx
        targets = create_images(ctx, params, "cached")
        try:
            for name in IMAGE_NAMES:
                write_image(ctx, targets[name], images[name], "SHADER_READ_ONLY_OPTIMAL")
        except Exception:
            for handle in targets.values():
                ctx.resources.destroy(handle)
            raise
        return register(ctx, targets, params, from_cache=True)

    def _shader_sources(self) -> list[bytes]:
        root = self.ctx.shaders.root
        # the pipeline file is part of the bake too
        return [(root / rel).read_bytes() for rel in (*_SHADERS, *_INCLUDES)] + [
            BAKE_PIPELINE.read_bytes()]
