# Graphics and compute work with no dependency between them: on a device with an async
# compute queue the pattern pass runs there, overlapping the triangle, and its result
# crosses back to the graphics queue (release/acquire) for the blend.
pipeline: async_overlap
passes:
  draw:
    type: triangle
    writes: {color: tri}
  noise:
    type: pattern
    params: {kind: checker, cell: 8, color_a: [0, 0, 0, 1], color_b: [0, 0, 0.5, 1]}
    writes: {out: checks}
  blend:
    type: blend
    params: {weight_a: 1.0, weight_b: 1.0}
    reads: {a: tri, b: checks}
    writes: {out: hdr}
  tonemap:
    type: tonemap
    params: {operator: clamp, metered: false}
    reads: {color: hdr}
    writes: {ldr: ldr}
outputs: [ldr]
