"""The raster path's passes: GPU culling, depth prepass, cascaded shadows, forward
lighting, resolves, skybox."""

from himalaya.passes.raster import (
    csm_shadow,
    depth_prepass,
    forward,
    gpu_cull,
    light_cull,
    resolve,
    skybox,
)

__all__ = ["csm_shadow", "depth_prepass", "forward", "gpu_cull", "light_cull", "resolve", "skybox"]
