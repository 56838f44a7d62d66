# A temporal image: each frame blends new noise into its own history, so the result
# converges to the noise's mean while the history stays valid.
pipeline: temporal
passes:
  noise:
    type: pattern
    params: {kind: noise, color_a: [0, 0, 0, 1], color_b: [1, 1, 1, 1]}
    writes: {out: noisy}
  accumulate:
    type: temporal_blend
    params: {cumulative: true}
    reads: {current: noisy, history: accum}
    writes: {out: accum}
  tonemap:
    type: tonemap
    params: {operator: clamp, metered: false}
    reads: {color: accum}
    writes: {ldr: ldr}
outputs: [ldr]
