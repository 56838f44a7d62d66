# The path-traced reference of ambient occlusion: the ground truth screen-space AO
# (GTAO) is measured against. Per pixel and frame, one camera ray and one
# cosine-weighted occlusion ray of `radius` metres from its first hit accumulate while
# nothing changes; render N frames for N samples per pixel. `ao` holds r: the mean
# visibility (1 where the camera ray misses), g: the fraction of camera rays that hit
# geometry, a: the sample count (himalaya/passes/reference_ao.py). The PNG is its r
# channel as grey, linear visibility sRGB-encoded and not exposed. It is an image_view
# rather than a tonemap pass because tonemap shows rgb, which would colour the hit mask
# in g; so an .exr needs `--resource ao`.
pipeline: reference_ao
description: Ray-traced ambient occlusion within a radius, accumulated per pixel.
passes:
  trace:
    type: reference_ao
    params: {radius: 0.5}
    reads: {ao_history: ao.history}
    writes: {ao: ao}
  show:
    type: image_view
    params: {mode: r, exposure: 0.0, metered: false}
    reads: {source: ao}
    writes: {out: ldr}
outputs: [ldr]
