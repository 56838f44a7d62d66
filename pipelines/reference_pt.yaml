# The path-traced reference: the ground truth every other path is measured against.
# One path per pixel per frame accumulates while nothing changes; render N frames for
# N samples per pixel. The PNG is tonemapped like the raster path's.
pipeline: reference_pt
description: Unbiased path tracing on Vulkan ray tracing, with AOVs for denoising.
passes:
  trace:
    type: reference_pt
    params: {max_bounces: 8, rr_start: 3}
    reads: {radiance_history: radiance.history, albedo_history: albedo.history,
            normal_history: normal.history}
    writes: {radiance: radiance, albedo: albedo, normal: normal}
  tonemap:
    type: tonemap
    params: {exposure: 1.0, operator: aces}
    reads: {color: radiance}
    writes: {ldr: ldr}
outputs: [ldr]
