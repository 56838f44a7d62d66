# A raster triangle into an HDR target, tonemapped in a compute pass.
pipeline: triangle
description: The smallest frame that rasterizes and post-processes.
passes:
  draw:
    type: triangle
    params: {intensity: 1.0, background: [0.0, 0.0, 0.0]}
    writes: {color: hdr}
  tonemap:
    type: tonemap
    params: {exposure: 0.0, operator: clamp, metered: false}
    reads: {color: hdr}
    writes: {ldr: ldr}
outputs: [ldr]
