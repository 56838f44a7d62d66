"""The raster path's passes: GPU culling, depth prepass, cascaded shadows, forward
lighting, resolves, skybox, and the surface ids that compare it with the path tracer."""

from himalaya.passes.raster import (
    csm_shadow,
    depth_prepass,
    forward,
    forward_baked,
    gpu_cull,
    light_cull,
    resolve,
    skybox,
    surface_ids,
)

__all__ = ["csm_shadow", "depth_prepass", "forward", "forward_baked", "gpu_cull", "light_cull",
           "resolve", "skybox", "surface_ids"]
