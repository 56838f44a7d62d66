"""Image-based lighting: an equirect radiance map baked on the GPU into an environment
cube, an irradiance cube, a GGX-prefiltered cube and the split-sum BRDF LUT.

Cube convention: the Vulkan one. Layers are +X, -X, +Y, -Y, +Z, -Z in glTF world space
(right-handed, +Y up), and texel (column i, row j) of a size-N face is at
s = (i + 0.5) / N, t = (j + 0.5) / N, with (sc, tc) = (2s - 1, 2t - 1) seen from the
direction (+X: (1, -tc, -sc); -X: (-1, -tc, sc); +Y: (sc, 1, tc); -Y: (sc, -1, -tc);
+Z: (sc, -tc, 1); -Z: (-sc, -tc, -1)), which is exactly what ``texture(samplerCube, d)``
looks up: sample with the world direction, no flips. The equirect convention is in
``himalaya.scene.environment``.
"""

from himalaya.scene.ibl.baker import FP16_MAX, IBLBaker, sanitize_equirect
from himalaya.scene.ibl.cache import IBLCache, default_cache_dir
from himalaya.scene.ibl.images import IBL
from himalaya.scene.ibl.params import BakeParams

__all__ = [
    "FP16_MAX",
    "IBL",
    "BakeParams",
    "IBLBaker",
    "IBLCache",
    "default_cache_dir",
    "sanitize_equirect",
]
