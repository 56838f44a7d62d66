"""Denoising a baked lightmap page with OIDN (himalaya.scene.denoise), on the CPU.

The irradiance is light arriving at a surface, before the surface's colour: no texture
detail of the albedo is in it, so the albedo guide OIDN gets is the chart mask (1 where a
texel lies on a surface, 0 in the gutters) rather than the texels' albedo, which would
make it keep texture edges that are not there. The normal guide is the texels' shading
normal. Both give OIDN the charts' edges, so it does not blur one chart into the next
across a gutter. The gutters arrive filled by the GPU dilation, so the filter never sees
a black border, and keep those values: OIDN darkens what its guides call empty, and a
gutter must hold its chart's edge for bilinear lookups. Only texels with samples of their
own (alpha > 0) take the denoised value; the alpha channel is kept as it was.
"""

from __future__ import annotations

import numpy as np

from himalaya.scene.denoise import denoise


def denoise_page(irradiance: np.ndarray, normal: np.ndarray,
                 covered: np.ndarray) -> np.ndarray:
    """``irradiance`` (H, W, 4) dilated; ``normal`` (H, W, 3|4) shading normals;
    ``covered`` (H, W) bool, texels on a surface. Returns the denoised (H, W, 4)."""
    mask = covered.astype(np.float32)[..., None]
    albedo = np.repeat(mask, 3, axis=2)
    guide = np.asarray(normal[..., :3], np.float32) * mask
    rgb = denoise(np.ascontiguousarray(irradiance[..., :3], np.float32), albedo=albedo,
                  normal=guide, hdr=True)
    out = np.array(irradiance, np.float32, copy=True)
    own = irradiance[..., 3] > 0
    out[own, :3] = rgb[own]
    return out
