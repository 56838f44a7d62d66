# Two independent compute passes feed a third: the first two share one concurrency
# level and one barrier batch.
pipeline: fan_in
passes:
  gradient:
    type: pattern
    params: {kind: gradient, color_a: [0, 0, 0, 1], color_b: [1, 0, 0, 1]}
    writes: {out: ramp}
  checker:
    type: pattern
    params: {kind: checker, cell: 4, color_a: [0, 0, 0, 1], color_b: [0, 0, 1, 1]}
    writes: {out: checks}
  blend:
    type: blend
    params: {weight_a: 1.0, weight_b: 1.0}
    reads: {a: ramp, b: checks}
    writes: {out: hdr}
  tonemap:
    type: tonemap
    params: {operator: clamp, metered: false}
    reads: {color: hdr}
    writes: {ldr: ldr}
outputs: [ldr]
