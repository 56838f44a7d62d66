# A 6-level mip chain in one image: a pattern is filtered down level by level and back
# up, each level adding the blurred level below it (the shape of a bloom). `chain` is one
# resource; each pass names the mip it reads or writes (chain@mip2), and the graph orders
# the passes and puts a barrier on each mip as it changes hands, never on the whole image.
# `repeat:` writes one entry per chain: down_1 ... down_5, then up_4 ... up_0.
# `himalaya graph pipelines/examples/mip_chain.yaml --format json` shows the ranges.
pipeline: mip_chain
description: Downsample and upsample through the six mips of one image.
resources:
  chain: {size: {of: source, scale: 0.5}, mips: 6}
passes:
  pattern:
    type: pattern
    params: {kind: checker, cell: 8, color_a: [0, 0, 0, 1], color_b: [4, 2, 1, 1]}
    writes: {out: source}
  down_0:
    type: downsample
    params: {karis: true}     # the first level guards against fireflies
    reads: {src: source}
    writes: {dst: chain@mip0}
  down:
    type: downsample
    repeat: {m: [1, 5]}
    reads: {src: "chain@mip{m - 1}"}
    writes: {dst: "chain@mip{m}"}
  up:
    type: upsample
    repeat: {m: [4, 0]}       # back up: mip 4 first
    reads: {src: "chain@mip{m + 1}"}
    writes: {dst: "chain@mip{m}"}
  composite:
    type: blend
    params: {weight_a: 1.0, weight_b: 0.05}
    reads: {a: source, b: chain@mip0}
    writes: {out: hdr}
  tonemap:
    type: tonemap
    params: {operator: aces, metered: false}
    reads: {color: hdr}
    writes: {ldr: ldr}
outputs: [ldr]
